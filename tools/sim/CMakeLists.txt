# headtrack_sim: the phantom-bench simulator (renderer, head model, rigs, motions); headtrack-sim:
# its CLI. Assets (the head scan) are found through HEADTRACK_ASSET_DIR.
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3 REQUIRED)
endif()

headtrack_library(headtrack_sim
  SOURCES mesh.cpp raster.cpp head_model.cpp scene.cpp camera_view.cpp rig.cpp motion.cpp
          simulator.cpp
  DEPS headtrack_core headtrack_io headtrack_eval nlohmann_json::nlohmann_json yaml-cpp
       Threads::Threads ${OpenCV_LIBS})
target_include_directories(headtrack_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(headtrack_sim PRIVATE HEADTRACK_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

headtrack_executable(headtrack-sim
  SOURCES main.cpp
  DEPS headtrack_sim CLI11::CLI11)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/head DESTINATION share/headtrack/assets)
