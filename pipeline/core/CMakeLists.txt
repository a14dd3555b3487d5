# Core types shared by every layer: errors-as-values, camera model, rigid transforms.
headtrack_library(headtrack_core
  SOURCES camera.cpp rigid.cpp
  DEPS Eigen3::Eigen)
