# headtrack_sim tests: renderer geometry, motions, head model, and small end-to-end datasets.
headtrack_test(test_sim
  SOURCES test_render.cpp test_motion.cpp test_head.cpp test_dataset.cpp
  DEPS headtrack_sim headtrack_io)
add_dependencies(test_sim headtrack-sim)  # SimCli runs the binary
