# OpenIGTLink v2 server (TRANSFORM, TDATA, STATUS) on Debian's libopenigtlink 1.11.
find_package(OpenIGTLink REQUIRED)

headtrack_library(headtrack_igtl
  SOURCES igtl_wire.cpp igtl_output.cpp
  DEPS headtrack_outputs Threads::Threads ${OpenIGTLink_LIBRARIES})
target_include_directories(headtrack_igtl SYSTEM PUBLIC ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(headtrack_igtl PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
