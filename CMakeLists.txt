# headtrack: markerless head-motion tracker for PET/SPECT/CT/MRI brain imaging.
cmake_minimum_required(VERSION 3.25)
project(headtrack VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(HEADTRACK_BUILD_TESTS "Build the GoogleTest suite" ON)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(HeadtrackTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Shared source path used by tests and tools to find ../shared/data (CI places it beside the repo).
set(HEADTRACK_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Third-party test data")

add_subdirectory(pipeline)
add_subdirectory(config)
add_subdirectory(io)
add_subdirectory(tools)
foreach(part drivers daemon systemd)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()

if(HEADTRACK_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

message(STATUS "headtrack ${PROJECT_VERSION}: build type ${CMAKE_BUILD_TYPE}, tests ${HEADTRACK_BUILD_TESTS}")
