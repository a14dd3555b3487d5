headtrack_test(test_engine
  SOURCES test_config_schema.cpp test_landmark_db.cpp test_cross_view.cpp test_static_scene.cpp
          test_patch_refine.cpp test_nonrigid.cpp test_frame_cap.cpp test_features.cpp test_detection_interval.cpp
          test_surface_fallback.cpp test_map_refiner.cpp test_guided_stereo.cpp
  DEPS headtrack_engine headtrack_config)
# Renders short sequences with headtrack-sim and tracks them end to end (Kyme 2018 metric).
headtrack_test(test_engine_integration
  SOURCES test_tracking_integration.cpp
  DEPS headtrack_process_lib headtrack_eval
  TIMEOUT 400 LABELS integration)
add_dependencies(test_engine_integration headtrack-sim)
