// load_image: grayscale decoding and errors that name the file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "io/dataset.hpp"
#include "io/png_check.hpp"
#include "tests/io/io_test_util.hpp"

namespace headtrack {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class LoadImage : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::temp_dir("image"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(LoadImage, GrayPngLoadsExactly) {
  const auto file = dir_ / "a.png";
  ASSERT_TRUE(cv::imwrite(file.string(), test::test_image(3)));
  auto img = load_image(file, test::kW, test::kH);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->type(), CV_8UC1);
  EXPECT_EQ(cv::norm(*img, test::test_image(3), cv::NORM_INF), 0);
  EXPECT_TRUE(check_png_file(file, test::kW, test::kH).ok());
}

TEST_F(LoadImage, ColorPngIsConvertedToGray) {
  const auto file = dir_ / "color.png";
  cv::Mat bgr(test::kH, test::kW, CV_8UC3, cv::Scalar(10, 200, 30));
  ASSERT_TRUE(cv::imwrite(file.string(), bgr));
  auto img = load_image(file, test::kW, test::kH);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->type(), CV_8UC1);
  EXPECT_NEAR(img->at<unsigned char>(0, 0), 0.114 * 10 + 0.587 * 200 + 0.299 * 30, 1.0);
}

TEST_F(LoadImage, TruncatedPngNamesFile) {
  const auto file = dir_ / "trunc.png";
  ASSERT_TRUE(cv::imwrite(file.string(), test::test_image(1)));
  const auto size = std::filesystem::file_size(file);
  for (auto keep : {size - 1, size / 2, decltype(size){20}}) {
    std::filesystem::resize_file(file, keep);
    auto img = load_image(file, test::kW, test::kH);
    ASSERT_FALSE(img.ok()) << keep;
    EXPECT_THAT(img.error().message, AllOf(HasSubstr("trunc.png"), HasSubstr("truncated")));
    EXPECT_FALSE(check_png_file(file, 0, 0).ok());
  }
}

TEST_F(LoadImage, NonPngFileNamesFile) {
  const auto file = dir_ / "text.png";
  test::write_file(file, "this is not an image\n");
  auto img = load_image(file, 0, 0);
  ASSERT_FALSE(img.ok());
  EXPECT_THAT(img.error().message, AllOf(HasSubstr("text.png"), HasSubstr("cannot decode")));
  EXPECT_THAT(check_png_file(file, 0, 0).error().message, HasSubstr("not a PNG"));
}

TEST_F(LoadImage, EmptyAndMissingFile) {
  test::write_file(dir_ / "empty.png", "");
  EXPECT_THAT(load_image(dir_ / "empty.png", 0, 0).error().message,
              AllOf(HasSubstr("empty.png"), HasSubstr("empty")));
  EXPECT_THAT(load_image(dir_ / "missing.png", 0, 0).error().message,
              AllOf(HasSubstr("missing.png"), HasSubstr("not found")));
}

TEST_F(LoadImage, WrongSizeNamesFileAndSizes) {
  const auto file = dir_ / "small.png";
  ASSERT_TRUE(cv::imwrite(file.string(), test::test_image(0, 10, 8)));
  auto img = load_image(file, test::kW, test::kH);
  ASSERT_FALSE(img.ok());
  EXPECT_THAT(img.error().message,
              AllOf(HasSubstr("small.png"), HasSubstr("is 10x8"), HasSubstr("expected 16x12")));
  EXPECT_TRUE(load_image(file, 0, 0).ok());    // no check
  EXPECT_TRUE(load_image(file, 10, -1).ok());  // height not checked
  EXPECT_THAT(check_png_file(file, test::kW, test::kH).error().message, HasSubstr("is 10x8"));
}

}  // namespace
}  // namespace headtrack
