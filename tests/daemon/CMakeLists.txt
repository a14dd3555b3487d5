# headtrackd end to end: the real binary on a rendered replay (issue 4 "Done when").
headtrack_test(test_daemon
  SOURCES test_daemon.cpp test_daemon_load.cpp
  DEPS headtrack_udp headtrack_shm headtrack_eval headtrack_io nlohmann_json::nlohmann_json
  TIMEOUT 300 LABELS "daemon;integration")
add_dependencies(test_daemon headtrackd headtrackctl headtrack-sim)

# The shipped config/headtrackd.yaml and config/README.md are generated from the schema.
add_test(NAME shipped_config_matches_schema
         COMMAND ${PROJECT_SOURCE_DIR}/tools/gen-config.sh --check ${PROJECT_BINARY_DIR}/bin)
set_tests_properties(shipped_config_matches_schema PROPERTIES LABELS daemon)
