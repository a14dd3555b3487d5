# Tests of the pipeline libraries, one line per suite.
headtrack_test(test_estimation
  SOURCES test_robust.cpp test_epipolar.cpp test_triangulation.cpp test_pose_solver.cpp
          test_ransac.cpp test_pose_gate.cpp test_surface_icp.cpp test_bundle_adjustment.cpp
  DEPS headtrack_estimation)

# Micro-benchmark, not a test and not installed: prints the median solve_pose time.
add_executable(bench_pose_solver bench_pose_solver.cpp)
target_link_libraries(bench_pose_solver PRIVATE headtrack_estimation)
set_target_properties(bench_pose_solver PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
headtrack_warnings(bench_pose_solver)
