# headtrack-process: offline processing of a dataset with the pose engine.
headtrack_library(headtrack_process_lib
  SOURCES offline_runner.cpp
  DEPS headtrack_engine headtrack_io headtrack_config)
headtrack_executable(headtrack-process
  SOURCES main.cpp
  DEPS headtrack_process_lib headtrack_daemon_config CLI11::CLI11)
