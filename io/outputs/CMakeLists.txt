# Scanner outputs: the published-pose seam, configuration, factory.
headtrack_library(headtrack_outputs
  SOURCES outputs_config.cpp scanner_frame.cpp
  DEPS headtrack_io headtrack_config)
