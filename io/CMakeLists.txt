# Dataset (ASL/EuRoC) reading and writing, pose CSV, YAML helpers.
headtrack_library(headtrack_io
  SOURCES csv.cpp dataset.cpp image.cpp pose_csv.cpp sensor_yaml.cpp
  DEPS headtrack_core yaml-cpp ${OpenCV_LIBS})
target_include_directories(headtrack_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
