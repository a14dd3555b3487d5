# Shared-memory pose ring: C reader header (headtrack_shm.h), C++ writer, C example reader.
enable_language(C)

headtrack_library(headtrack_shm
  SOURCES shm_output.cpp
  DEPS headtrack_outputs Threads::Threads)

# The example is plain C99 so that it proves the header needs nothing from C++ or from us.
add_executable(headtrack-shm-example examples/read_poses.c)
target_include_directories(headtrack-shm-example PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(headtrack-shm-example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(headtrack-shm-example PRIVATE -Wall -Wextra -Wpedantic -Werror)
install(TARGETS headtrack-shm-example RUNTIME DESTINATION bin)
