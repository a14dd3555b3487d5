headtrack_test(test_core SOURCES test_camera.cpp test_rigid.cpp DEPS headtrack_core)
