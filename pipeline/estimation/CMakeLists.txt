# Geometry and pose estimation: robust statistics, epipolar filter, triangulation, Gauss-Newton
# pose solver, RANSAC (re)initialisation, pose-jump gate and predictor.
headtrack_library(headtrack_estimation
  SOURCES pinhole.cpp se3.cpp robust.cpp epipolar.cpp triangulation.cpp pose_solver.cpp
          ransac.cpp pose_gate.cpp surface_icp.cpp bundle_adjustment.cpp
  DEPS headtrack_core Eigen3::Eigen opencv_core opencv_calib3d)
target_include_directories(headtrack_estimation SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
