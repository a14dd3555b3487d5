# Camera drivers: frame pool, replay driver, registry.
headtrack_test(test_drivers
  SOURCES test_frame_pool.cpp test_replay.cpp
  DEPS headtrack_drivers
  TIMEOUT 60 LABELS drivers)
