add_subdirectory(core)
add_subdirectory(estimation)
add_subdirectory(engine)
