# libFuzzer targets for the wire decoders. Built only with -DHEADTRACK_FUZZ=ON and clang++
# (tests/fuzz/run.sh does both); otherwise this folder adds nothing.
#
# To add a fuzz target for another parser, one line:
#   headtrack_fuzz(fuzz_my_parser SOURCES fuzz_my_parser.cpp DEPS headtrack_my_lib)
# and, optionally, seeds in <corpus>/fuzz_my_parser/ (make_seeds.cpp writes ours).
option(HEADTRACK_FUZZ "Build the libFuzzer targets (needs clang++)" OFF)
option(HEADTRACK_FUZZ_WERROR "Keep -Werror on the libraries the fuzz targets link (clang warnings)" ON)
if(NOT HEADTRACK_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(WARNING "HEADTRACK_FUZZ needs CMAKE_CXX_COMPILER=clang++ (got ${CMAKE_CXX_COMPILER_ID}); no fuzz targets")
  return()
endif()

add_custom_target(fuzz_all)

# Strips -Werror from a target and the headtrack libraries it links, for HEADTRACK_FUZZ_WERROR=OFF
# (clang 14 warns where GCC 12 does not; those belong to the code's owners, not to the fuzz build).
function(headtrack_fuzz_relax target)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    return()
  endif()
  get_target_property(opts ${target} COMPILE_OPTIONS)
  if(opts)
    list(REMOVE_ITEM opts -Werror)
    set_target_properties(${target} PROPERTIES COMPILE_OPTIONS "${opts}")
  endif()
  get_target_property(deps ${target} LINK_LIBRARIES)
  foreach(dep IN LISTS deps)
    if(TARGET ${dep} AND dep MATCHES "^headtrack_")
      headtrack_fuzz_relax(${dep})
    endif()
  endforeach()
endfunction()

function(headtrack_fuzz name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  headtrack_warnings(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  if(NOT HEADTRACK_FUZZ_WERROR)
    headtrack_fuzz_relax(${name})
  endif()
  add_dependencies(fuzz_all ${name})
endfunction()

headtrack_fuzz(fuzz_udp_pose SOURCES fuzz_udp_pose.cpp DEPS headtrack_udp)
headtrack_fuzz(fuzz_udp_event SOURCES fuzz_udp_event.cpp DEPS headtrack_udp)
headtrack_fuzz(fuzz_rtmoco SOURCES fuzz_rtmoco.cpp DEPS headtrack_rtmoco)
headtrack_fuzz(fuzz_igtl_reader SOURCES fuzz_igtl_reader.cpp DEPS headtrack_igtl)
headtrack_fuzz(fuzz_shm_header SOURCES fuzz_shm_header.cpp DEPS headtrack_shm)
headtrack_fuzz(fuzz_control_command SOURCES fuzz_control_command.cpp DEPS headtrack_control)
headtrack_fuzz(fuzz_config SOURCES fuzz_config.cpp DEPS headtrack_config)
headtrack_fuzz(fuzz_dataset_files SOURCES fuzz_dataset_files.cpp DEPS headtrack_io)

# Seed corpus writer (a plain program, no fuzzer runtime).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE headtrack_udp headtrack_rtmoco)
headtrack_warnings(fuzz_make_seeds)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
add_dependencies(fuzz_all fuzz_make_seeds)
