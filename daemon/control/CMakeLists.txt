# headtrack_control: the daemon's local control socket (one-line text commands, one-line JSON
# replies), served on its own poll() thread.
find_package(nlohmann_json 3.10 REQUIRED)
headtrack_library(headtrack_control
  SOURCES control_command.cpp control_server.cpp
  DEPS headtrack_core nlohmann_json::nlohmann_json Threads::Threads)
