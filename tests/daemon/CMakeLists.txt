# headtrackd end to end: the real binary on a rendered replay (issue 4 "Done when").
headtrack_test(test_daemon
  SOURCES test_daemon.cpp
  DEPS headtrack_udp headtrack_eval headtrack_io nlohmann_json::nlohmann_json
  TIMEOUT 300 LABELS "daemon;integration")
add_dependencies(test_daemon headtrackd headtrackctl headtrack-sim)
