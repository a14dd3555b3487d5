# The pose engine: detection, cross-view matching, landmark database, tracking, map update.
headtrack_library(headtrack_engine
  SOURCES config.cpp features.cpp cross_view.cpp guided_stereo.cpp landmark_db.cpp static_scene.cpp patch_refine.cpp map_refiner.cpp tracker.cpp
  DEPS headtrack_estimation headtrack_config headtrack_io ${OpenCV_LIBS} Threads::Threads)
target_include_directories(headtrack_engine SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
