# Rotating pose CSV log output (docs/protocol.md section 7).
headtrack_library(headtrack_pose_log
  SOURCES pose_log_output.cpp
  DEPS headtrack_outputs Threads::Threads)
