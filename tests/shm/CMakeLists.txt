# Shared-memory ring: writer/reader agreement, seqlock under contention, overrun, dead writer.
enable_language(C)
# The C header is also compiled as strict C99 (its own target so C++-only warnings stay out).
add_library(headtrack_shm_c_check STATIC c_header_check.c)
target_include_directories(headtrack_shm_c_check PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(headtrack_shm_c_check PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(headtrack_shm_c_check PRIVATE -Wall -Wextra -Wpedantic -Werror)

headtrack_test(test_shm
  SOURCES test_shm.cpp doc_reader.cpp
  DEPS headtrack_shm headtrack_shm_c_check
  TIMEOUT 60 LABELS outputs)
