# Native UDP pose/event datagrams (docs/protocol.md sections 1-2): codec, endpoints, output.
headtrack_library(headtrack_udp
  SOURCES crc32.cpp datagram.cpp endpoint.cpp udp_output.cpp
  DEPS headtrack_outputs)
