# systemd integration files: unit verification and security score, udev/unit static checks.
get_property(unit_file GLOBAL PROPERTY HEADTRACK_UNIT_FILE)
if(unit_file)
  set(built_daemon "")
  if(TARGET headtrackd)
    set(built_daemon "$<TARGET_FILE:headtrackd>")
  endif()
  # 2.5: the reviewed unit scores 2.0 ("OK"); the margin absorbs systemd's weighting changes,
  # a real regression (dropping ProtectSystem=, adding capabilities) pushes it well past.
  add_test(NAME systemd_unit_verify
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/verify_unit.sh ${unit_file} "${built_daemon}" 2.5)
  set_tests_properties(systemd_unit_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60 LABELS systemd)
endif()

headtrack_test(test_systemd_files
  SOURCES test_systemd_files.cpp
  DEPS headtrack_core
  TIMEOUT 30 LABELS systemd)
target_compile_definitions(test_systemd_files PRIVATE HEADTRACK_UNIT_FILE="${unit_file}")
