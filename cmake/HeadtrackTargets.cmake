# Per-target warning policy: warnings are errors for our own targets only, never global flags,
# (-Wnull-dereference is left out: GCC 12 reports false positives inside libstdc++ at -O2)
# so third-party headers (OpenCV, Eigen, Ceres) are included as SYSTEM and do not break builds.
function(headtrack_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Woverloaded-virtual -Werror)
endfunction()

# headtrack_library(NAME SOURCES... [DEPS ...]): a static library whose headers are included as
# "<folder>/<file>.hpp" relative to the repository root.
function(headtrack_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  headtrack_warnings(${name})
endfunction()

function(headtrack_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  headtrack_warnings(${name})
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()
