# Dataset layer: sensor.yaml, CSV files, images, frame-set grouping, writer, pose CSV, EuRoC.
headtrack_test(test_io
  SOURCES test_sensor_yaml.cpp test_dataset.cpp test_dataset_errors.cpp test_image.cpp
          test_pose_csv.cpp test_euroc.cpp
  DEPS headtrack_io GTest::gmock)
