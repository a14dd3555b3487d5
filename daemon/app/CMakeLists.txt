# headtrackd: configuration aggregate (shared with headtrack-process), the composition root and
# the executable.
find_package(spdlog REQUIRED)

headtrack_library(headtrack_daemon_config
  SOURCES headtrack_config.cpp
  DEPS headtrack_engine headtrack_drivers headtrack_outputs headtrack_recording
       headtrack_daemon_pipeline)

headtrack_library(headtrack_daemon_app
  SOURCES daemon.cpp output_factory.cpp
  DEPS headtrack_daemon_config headtrack_daemon_pipeline headtrack_udp headtrack_shm headtrack_igtl
       headtrack_rtmoco headtrack_pose_log headtrack_control headtrack_notify spdlog::spdlog)

headtrack_executable(headtrackd SOURCES main.cpp DEPS headtrack_daemon_app)
