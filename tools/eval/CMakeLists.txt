# headtrack_eval: accuracy metrics (seed 000 §2.4), reports and plots; headtrack-eval: its CLI.
find_package(nlohmann_json 3 REQUIRED GLOBAL)

headtrack_library(headtrack_eval
  SOURCES brain_cloud.cpp metrics.cpp report.cpp plot.cpp inputs.cpp
  DEPS headtrack_core headtrack_io nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(headtrack_eval SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

headtrack_executable(headtrack-eval
  SOURCES main.cpp
  DEPS headtrack_eval CLI11::CLI11)
