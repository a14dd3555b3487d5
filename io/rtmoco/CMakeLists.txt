# Stanford RTMOCO UDP (docs/protocol.md section 5): packet codec and the output/receiver.
headtrack_library(headtrack_rtmoco
  SOURCES rtmoco_packet.cpp rtmoco_output.cpp
  DEPS headtrack_udp Threads::Threads)
