# headtrack-listen: prints, logs and summarises the poses an output publishes (docs/protocol.md).
# The shm and OpenIGTLink sources are written separately; until their files exist a fallback
# reports that this build lacks them.
find_package(nlohmann_json 3 REQUIRED GLOBAL)

set(listen_sources source_udp.cpp listen_report.cpp)
set(listen_deps headtrack_udp headtrack_pose_log nlohmann_json::nlohmann_json)
foreach(kind shm igtl)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/source_${kind}.cpp)
    list(APPEND listen_sources source_${kind}.cpp)
    if(TARGET headtrack_${kind})
      list(APPEND listen_deps headtrack_${kind})
    endif()
  else()
    list(APPEND listen_sources source_${kind}_fallback.cpp)
  endif()
endforeach()

headtrack_library(headtrack_listen_lib
  SOURCES ${listen_sources}
  DEPS ${listen_deps})

headtrack_executable(headtrack-listen
  SOURCES main.cpp
  DEPS headtrack_listen_lib CLI11::CLI11)
