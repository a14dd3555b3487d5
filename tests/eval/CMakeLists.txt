# headtrack_eval tests: metrics, brain cloud, report, plot (fast, synthetic) and the CLI inputs
# against real data files.
headtrack_test(test_eval
  SOURCES test_brain_cloud.cpp test_metrics.cpp test_report.cpp test_plot.cpp
  DEPS headtrack_eval)

# Pose files made from ground truth, perfect and perturbed (docs/evaluation.md, "Examples").
add_executable(make_eval_poses make_eval_poses.cpp)
target_link_libraries(make_eval_poses PRIVATE headtrack_eval)
set_target_properties(make_eval_poses PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
headtrack_warnings(make_eval_poses)

# Real files and the headtrack-eval binary (needs headtrack_io and ../shared/data).
headtrack_test(test_eval_cli SOURCES test_eval_cli.cpp DEPS headtrack_eval)
add_dependencies(test_eval_cli headtrack-eval)
