# Camera drivers (issue 4): the seam (camera_driver.hpp), the frame pool, the replay back end and
# the registry that maps camera.driver to a back end. Hardware back ends (aravis, v4l2) come later,
# each behind its own option.
find_package(Boost 1.74 REQUIRED)

headtrack_library(headtrack_drivers
  SOURCES frame_pool.cpp replay/replay_driver.cpp registry.cpp
  DEPS headtrack_core headtrack_io headtrack_config Boost::boost Threads::Threads ${OpenCV_LIBS})
target_include_directories(headtrack_drivers SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
