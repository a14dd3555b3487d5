# Recording: frames, poses and events into the dataset layout.
headtrack_test(test_recording
  SOURCES test_recorder.cpp
  DEPS headtrack_recording
  TIMEOUT 60 LABELS recording)
