# OpenIGTLink server: a libopenigtlink client checks transforms, TDATA, STATUS, robustness.
headtrack_test(test_igtl
  SOURCES test_igtl.cpp
  DEPS headtrack_igtl
  TIMEOUT 60 LABELS outputs)
