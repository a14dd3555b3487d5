# Scanner outputs: native UDP codec and output, RTMOCO, pose log, scanner frame, headtrack-listen.
headtrack_test(test_outputs
  SOURCES test_udp_datagram.cpp test_udp_output.cpp test_rtmoco.cpp test_pose_log.cpp
          test_scanner_frame.cpp test_listen.cpp
  DEPS headtrack_udp headtrack_rtmoco headtrack_pose_log headtrack_listen_lib
  TIMEOUT 60
  LABELS outputs)
# The end-to-end tests run the binary.
add_dependencies(test_outputs headtrack-listen)
