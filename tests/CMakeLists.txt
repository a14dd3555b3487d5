# GoogleTest suites, one folder per library under test. Tests find third-party data through
# HEADTRACK_SHARED_DATA (defaults to ../shared/data beside the repository).
include(GoogleTest)

function(headtrack_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    HEADTRACK_SHARED_DATA_DIR="${HEADTRACK_SHARED_DATA_DIR}"
    HEADTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HEADTRACK_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  headtrack_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  set(props TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND props LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
endfunction()

# Every folder with a CMakeLists.txt is a suite (core, io, outputs, drivers, daemon, ...).
file(GLOB suite_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT suite_lists)
foreach(list_file ${suite_lists})
  get_filename_component(suite ${list_file} DIRECTORY)
  add_subdirectory(${suite})
endforeach()
