# headtrackctl: command-line client of headtrackd's control socket.
find_package(nlohmann_json 3.10 REQUIRED)
headtrack_library(headtrack_ctl_lib
  SOURCES control_client.cpp status_format.cpp
  DEPS headtrack_core nlohmann_json::nlohmann_json)
headtrack_executable(headtrackctl
  SOURCES main.cpp
  DEPS headtrack_ctl_lib headtrack_control CLI11::CLI11)
