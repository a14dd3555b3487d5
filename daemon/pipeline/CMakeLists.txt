# The staged real-time pipeline (rings, frame-set assembly, stage threads, statistics).
headtrack_library(headtrack_daemon_pipeline
  SOURCES pipeline_config.cpp realtime.cpp tracking_pipeline.cpp
  DEPS headtrack_engine headtrack_drivers headtrack_outputs Threads::Threads)
