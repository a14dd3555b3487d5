# Command-line tools; each folder holds a library (testable logic) and its binary.
foreach(tool eval sim process listen)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}/CMakeLists.txt)
    add_subdirectory(${tool})
  endif()
endforeach()
