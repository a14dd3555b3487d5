# Typed configuration schema shared by headtrack-process and headtrackd: one YAML file, every key
# documented with default and unit, unknown keys and out-of-range values are errors.
headtrack_library(headtrack_config
  SOURCES config_schema.cpp
  DEPS headtrack_core yaml-cpp)
