# Control socket, command parser, headtrackctl (spawned end to end) and sd_notify/watchdog tests.
headtrack_test(test_control
  SOURCES test_parse_command.cpp test_control_server.cpp test_status_format.cpp test_ctl_e2e.cpp
  DEPS headtrack_control headtrack_ctl_lib Threads::Threads
  TIMEOUT 60 LABELS control)
target_compile_definitions(test_control PRIVATE HEADTRACKCTL_PATH="$<TARGET_FILE:headtrackctl>")
add_dependencies(test_control headtrackctl)

headtrack_test(test_notify
  SOURCES test_notify.cpp
  DEPS headtrack_notify
  TIMEOUT 30 LABELS control)
