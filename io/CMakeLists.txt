# Dataset (ASL/EuRoC) reading and writing, pose CSV, YAML helpers.
headtrack_library(headtrack_io
  SOURCES csv.cpp dataset.cpp image.cpp pose_csv.cpp sensor_yaml.cpp
  DEPS headtrack_core yaml-cpp ${OpenCV_LIBS})
target_include_directories(headtrack_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# Scanner outputs and recording, one library per folder (outputs = the seam and the factory).
foreach(sub outputs udp rtmoco shm igtl pose_log recording)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
