# headtrackd and its parts, one library per folder: control (Unix socket + command protocol),
# notify (sd_notify), ctl (headtrackctl), pipeline (staged real-time pipeline), app (headtrackd).
foreach(part notify control ctl pipeline app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
