# headtrack_notify: sd_notify(3) readiness/status/watchdog for headtrackd (Type=notify unit).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
headtrack_library(headtrack_notify
  SOURCES service_notifier.cpp watchdog_keeper.cpp
  DEPS headtrack_core PkgConfig::LIBSYSTEMD Threads::Threads)
