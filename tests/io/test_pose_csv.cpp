// Pose CSV: round trip precision, columns by name, malformed rows.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "io/pose_csv.hpp"
#include "pipeline/core/pose_flags.hpp"
#include "pipeline/core/rigid.hpp"
#include "tests/io/io_test_util.hpp"

namespace headtrack {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

class PoseCsv : public ::testing::Test {
 protected:
  void SetUp() override { file_ = test::temp_dir("pose-csv") / "poses.csv"; }
  void TearDown() override { std::filesystem::remove_all(file_.parent_path()); }

  std::string error_for(const std::string& text) {
    test::write_file(file_, text);
    auto r = load_pose_csv(file_);
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : r.error().message;
  }

  std::filesystem::path file_;
};

const std::string kHeader = std::string(kPoseCsvHeader) + "\n";
// Files written before the flags column was added.
const std::string kHeaderWithoutFlags =
    "frame,timestamp_ns,status,qw,qx,qy,qz,tx_mm,ty_mm,tz_mm,landmarks,inliers,rms_px\n";
const std::string kRow1 = "0,1000,ok,1,0,0,0,0,0,0,50,40,0.5,\n";

TEST_F(PoseCsv, RoundTrip) {
  std::vector<PoseRecord> recs;
  for (int i = 0; i < 4; ++i) {
    PoseRecord r;
    r.frame = i;
    r.t_ns = 1403715273262142976 + i * 50'000'000;
    r.status = i == 3 ? PoseStatus::lost : (i == 2 ? PoseStatus::suspect : PoseStatus::ok);
    if (r.status != PoseStatus::lost) {
      r.q = Eigen::Quaterniond(
          Eigen::AngleAxisd(0.01 * i + 1e-7, Eigen::Vector3d(1, -2, 3).normalized()));
      r.t_mm = Eigen::Vector3d(1.0 / 3 * i, -12.345678901, 1e-4);
      r.landmarks = 100 + i;
      r.inliers = 90 + i;
      r.rms_px = 0.4321;
    }
    r.flags = i == 0 ? kFlagReferenceSet : i == 2 ? (kFlagHighResidual | kFlagRelocalized) : 0;
    if (i == 3) r.flags = kFlagInsufficientPoints | kFlagJumpRejected;
    recs.push_back(r);
  }
  {
    auto w = PoseCsvWriter::open(file_);
    ASSERT_TRUE(w.ok()) << w.error().message;
    for (const auto& r : recs) ASSERT_TRUE(w->write(r).ok());
  }
  EXPECT_EQ(test::read_file(file_).substr(0, kHeader.size()), kHeader);
  auto back = load_pose_csv(file_);
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->size(), recs.size());
  for (size_t i = 0; i < recs.size(); ++i) {
    const PoseRecord& a = recs[i];
    const PoseRecord& b = (*back)[i];
    EXPECT_EQ(b.frame, a.frame);
    EXPECT_EQ(b.t_ns, a.t_ns);
    EXPECT_EQ(b.status, a.status);
    EXPECT_LT((b.q.coeffs() - a.q.coeffs()).norm(), 1e-9);
    EXPECT_LT((b.t_mm - a.t_mm).norm(), 1e-6);
    EXPECT_EQ(b.landmarks, a.landmarks);
    EXPECT_EQ(b.inliers, a.inliers);
    EXPECT_NEAR(b.rms_px, a.rms_px, 1e-4);
    EXPECT_EQ(b.flags, a.flags) << i;
  }
  EXPECT_THAT(test::read_file(file_), HasSubstr(",0.4321,relocalized|high_residual\n"));
  const Eigen::Isometry3d M = (*back)[1].motion_m();
  EXPECT_LT((M.translation() - recs[1].t_mm * 1e-3).norm(), 1e-9);
}

TEST_F(PoseCsv, ColumnsMatchedByNameExtraColumnsIgnored) {
  test::write_file(file_,
                   "status,frame,timestamp_ns,qx,qy,qz,qw,tx_mm,ty_mm,tz_mm,landmarks,inliers,"
                   "rms_px,extra\r\n"
                   "ok, 7, 2000, 0, 0, 0, 1, 1.5, 2.5, -3.5, 10, 9, 0.25, whatever\r\n");
  auto r = load_pose_csv(file_);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].frame, 7);
  EXPECT_EQ((*r)[0].q.w(), 1.0);
  EXPECT_EQ((*r)[0].t_mm, Eigen::Vector3d(1.5, 2.5, -3.5));
}

TEST_F(PoseCsv, FilesWithoutTheFlagsColumnLoadAndUnknownFlagsAreSkipped) {
  test::write_file(file_, kHeaderWithoutFlags + "0,1000,ok,1,0,0,0,0,0,0,50,40,0.5\n");
  auto r = load_pose_csv(file_);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].flags, 0u);
  // A later version's flag name is skipped, the known ones are read.
  test::write_file(file_, kHeader + "0,1000,suspect,1,0,0,0,0,0,0,50,40,0.5,high_residual|from_the_future\n");
  r = load_pose_csv(file_);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)[0].flags, uint32_t{kFlagHighResidual});
  std::string unknown;
  EXPECT_EQ(parse_flags("jump_rejected| insufficient_points |x", &unknown),
            uint32_t{kFlagJumpRejected | kFlagInsufficientPoints});
  EXPECT_EQ(unknown, "x");
}

TEST_F(PoseCsv, HeaderOnlyIsEmpty) {
  test::write_file(file_, kHeader);
  auto r = load_pose_csv(file_);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->empty());
}

TEST_F(PoseCsv, MalformedRows) {
  EXPECT_THAT(error_for(""), AllOf(HasSubstr("poses.csv"), HasSubstr("missing header")));
  EXPECT_THAT(error_for("frame,timestamp_ns,status\n"),
              AllOf(HasSubstr("poses.csv:1:"), HasSubstr("'qw'"), HasSubstr("column missing")));
  EXPECT_THAT(error_for(kHeader + kRow1 + "1,2000,maybe,1,0,0,0,0,0,0,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:3:"), HasSubstr("'status'"), HasSubstr("'maybe'")));
  EXPECT_THAT(error_for(kHeader + "0,1000,ok,1,0,0,0,0,abc,0,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:2:"), HasSubstr("'ty_mm'"), HasSubstr("not a number")));
  EXPECT_THAT(error_for(kHeader + "0,1000,ok,1,0,0,0,0,0,nan,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:2:"), HasSubstr("'tz_mm'"), HasSubstr("not finite")));
  EXPECT_THAT(
      error_for(kHeader + "0,1000,ok,1,0,0,0,0,0,0,50,40\n"),
      AllOf(HasSubstr("poses.csv:2:"), HasSubstr("expected 14 columns"), HasSubstr("found 12")));
  EXPECT_THAT(error_for(kHeader + kRow1 + "1,1000,ok,1,0,0,0,0,0,0,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:3:"), HasSubstr("'timestamp_ns'")));
  EXPECT_THAT(error_for(kHeader + kRow1 + "0,2000,ok,1,0,0,0,0,0,0,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:3:"), HasSubstr("'frame'")));
  EXPECT_THAT(error_for(kHeader + "0,1000,ok,0,0,0,0,0,0,0,50,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:2:"), HasSubstr("qw..qz"), HasSubstr("not 1")));
  EXPECT_THAT(error_for(kHeader + "0,1000,ok,1,0,0,0,0,0,0,-5,40,0.5,\n"),
              AllOf(HasSubstr("poses.csv:2:"), HasSubstr("'landmarks'")));
  EXPECT_THAT(error_for(kHeader + "0,1000,ok,1,0,0,0,0,0,0,5,4.5,0.5,\n"),
              AllOf(HasSubstr("poses.csv:2:"), HasSubstr("'inliers'")));
}

TEST_F(PoseCsv, WriterRefusesNonFinite) {
  auto w = PoseCsvWriter::open(file_);
  ASSERT_TRUE(w.ok());
  PoseRecord r;
  r.t_mm.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(w->write(r).error().message, HasSubstr("poses.csv"));
  EXPECT_FALSE(PoseCsvWriter::open(file_.parent_path() / "no" / "dir" / "p.csv").ok());
}

TEST_F(PoseCsv, StatusNames) {
  EXPECT_STREQ(to_string(PoseStatus::ok), "ok");
  EXPECT_STREQ(to_string(PoseStatus::suspect), "suspect");
  EXPECT_STREQ(to_string(PoseStatus::lost), "lost");
}

}  // namespace
}  // namespace headtrack
