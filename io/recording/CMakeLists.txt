# Recording of frames, poses and events into the dataset layout (docs/datasets.md, "Recordings").
find_package(Boost 1.74 REQUIRED)
headtrack_library(headtrack_recording
  SOURCES recorder.cpp
  DEPS headtrack_io headtrack_config Boost::boost Threads::Threads ${OpenCV_LIBS})
target_include_directories(headtrack_recording SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
