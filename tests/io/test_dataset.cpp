// Dataset round trip through DatasetWriter, frame-set grouping, CSV tolerance and head-model files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>
#include <opencv2/core.hpp>
#include <thread>

#include "io/csv.hpp"
#include "io/dataset.hpp"
#include "pipeline/core/rigid.hpp"
#include "tests/io/io_test_util.hpp"

namespace headtrack {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

Rig test_rig(int n) {
  Rig rig;
  for (int i = 0; i < n; ++i) {
    CameraModel cam;
    cam.width = test::kW;
    cam.height = test::kH;
    cam.fu = 20.1 + i;
    cam.fv = 20.3 + i / 7.0;
    cam.cu = 7.4;
    cam.cv = 5.6;
    cam.distortion = {-0.2, 0.05 / 3, 1e-4, -2e-5};
    cam.rate_hz = 30;
    cam.T_rig_cam = make_isometry_rotvec(Eigen::Vector3d(0.1 * i, -0.2, 0.3 / 7),
                                         Eigen::Vector3d(0.05 * i, 0.01, 0.3 + 1.0 / 3));
    rig.cameras.push_back(cam);
  }
  return rig;
}

TEST(DatasetRoundTrip, WriterOutputLoadsBackIdentically) {
  const auto dir = test::temp_dir("roundtrip");
  const Rig rig = test_rig(3);
  std::vector<PoseSample> gt;
  std::vector<Eigen::Vector3d> brain = {{0.01, 0.02, 0.03}, {-0.1 / 3, 0.2, 1e-9}};
  std::vector<NamedPoint> face = {{"forehead", {0, 0.05, 0.09}},
                                  {"orbit_left", {0.03, 0.02, 0.08}}};
  {
    auto w = DatasetWriter::create(dir / "out", rig);
    ASSERT_TRUE(w.ok()) << w.error().message;
    // Threads write different cameras at once, as the simulator does; rows arrive out of order.
    std::vector<std::thread> threads;
    std::vector<Result<void>> results(3);
    for (int c = 0; c < 3; ++c) {
      threads.emplace_back([&, c] {
        for (int f = 4; f >= 0; --f) {
          auto r = w->add_image(c, 1'000'000'000 + f * 33'333'333, test::test_image(f + 10 * c));
          if (!r) results[static_cast<size_t>(c)] = r;
        }
      });
    }
    for (int f = 0; f < 5; ++f) {
      PoseSample s;
      s.t_ns = 1'000'000'000 + f * 33'333'333;
      s.T_rig_head = make_isometry_rotvec(Eigen::Vector3d(0.01 * f, 0.2, -0.1),
                                          Eigen::Vector3d(0.001 * f, 0, 0.6));
      gt.push_back(s);
      ASSERT_TRUE(w->add_groundtruth(s).ok());
    }
    for (auto& t : threads) t.join();
    for (auto& r : results) ASSERT_TRUE(r.ok()) << r.error().message;
    w->set_brain_points(brain);
    w->set_face_landmarks(face);
    auto fin = w->finish();
    ASSERT_TRUE(fin.ok()) << fin.error().message;
  }

  auto ds =
      load_dataset(dir / "out", DatasetOptions{.sync_tolerance_ns = {}, .check_images = true});
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_TRUE(ds->warnings.empty());
  ASSERT_EQ(ds->cams.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    const CameraModel& a = rig.cameras[c];
    const CameraModel& b = ds->cams[c].model;
    EXPECT_EQ(b.name, "cam" + std::to_string(c));
    EXPECT_EQ(b.width, a.width);
    EXPECT_EQ(b.height, a.height);
    EXPECT_EQ(b.fu, a.fu);
    EXPECT_EQ(b.fv, a.fv);
    EXPECT_EQ(b.cu, a.cu);
    EXPECT_EQ(b.cv, a.cv);
    EXPECT_EQ(b.distortion, a.distortion);
    EXPECT_EQ(b.rate_hz, a.rate_hz);
    EXPECT_TRUE(b.T_rig_cam.matrix() == a.T_rig_cam.matrix());
    ASSERT_EQ(ds->cams[c].images.size(), 5u);
    for (int f = 0; f < 5; ++f) {
      const ImageRecord& rec = ds->cams[c].images[static_cast<size_t>(f)];
      EXPECT_EQ(rec.t_ns, 1'000'000'000 + f * 33'333'333);
      auto img = load_image(rec.path, b.width, b.height);
      ASSERT_TRUE(img.ok()) << img.error().message;
      EXPECT_EQ(cv::norm(*img, test::test_image(f + 10 * static_cast<int>(c)), cv::NORM_INF), 0);
    }
  }
  ASSERT_EQ(ds->frame_sets.size(), 5u);
  for (const FrameSet& s : ds->frame_sets) EXPECT_THAT(s.image, ::testing::Each(::testing::Ge(0)));
  ASSERT_EQ(ds->groundtruth.size(), gt.size());
  EXPECT_THAT(ds->groundtruth_source, HasSubstr("head_groundtruth"));
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_EQ(ds->groundtruth[i].t_ns, gt[i].t_ns);
    EXPECT_LT((ds->groundtruth[i].T_rig_head.matrix() - gt[i].T_rig_head.matrix()).norm(), 1e-15);
  }
  EXPECT_EQ(ds->brain_points_head, brain);
  ASSERT_EQ(ds->face_landmarks_head.size(), 2u);
  EXPECT_EQ(ds->face_landmarks_head[1].name, "orbit_left");
  EXPECT_EQ(ds->face_landmarks_head[1].p_head, face[1].p_head);
  EXPECT_EQ(ds->rig().cameras.size(), 3u);
  std::filesystem::remove_all(dir);
}

TEST(DatasetWriter, RefusesBadInput) {
  const auto dir = test::temp_dir("writer-bad");
  test::write_file(dir / "used" / "x.txt", "x");
  auto used = DatasetWriter::create(dir / "used", test_rig(1));
  ASSERT_FALSE(used.ok());
  EXPECT_THAT(used.error().message, HasSubstr("not empty"));
  EXPECT_FALSE(DatasetWriter::create(dir / "none", Rig{}).ok());

  auto w = DatasetWriter::create(dir / "out", test_rig(2));
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_THAT(w->add_image(2, 0, test::test_image(0)).error().message, HasSubstr("no camera 2"));
  EXPECT_THAT(w->add_image(0, 5, test::test_image(0, 8, 8)).error().message,
              HasSubstr("5.png: image is 8x8"));
  EXPECT_FALSE(w->add_image(0, 5, test::test_image(0), 12).ok());
  ASSERT_TRUE(w->add_image(0, 5, test::test_image(0)).ok());
  auto fin = w->finish();  // cam1 has no images
  ASSERT_FALSE(fin.ok());
  EXPECT_THAT(fin.error().message, HasSubstr("cam1"));
  ASSERT_TRUE(w->add_image(1, 5, test::test_image(0)).ok());
  ASSERT_TRUE(w->add_image(1, 5, test::test_image(1)).ok());
  EXPECT_THAT(w->finish().error().message, HasSubstr("added twice"));
  std::filesystem::remove_all(dir);
}

CameraStream stream(std::vector<int64_t> stamps) {
  CameraStream s;
  for (int64_t t : stamps) s.images.push_back(ImageRecord{t, {}, 0});
  return s;
}

TEST(DatasetGrouping, JitteredTimestampsAndDroppedFrame) {
  // 50 ms frames; cam1 jitters by up to +-2 ms and drops the third frame; cam2 starts late.
  const std::vector<CameraStream> cams = {stream({0, 50'000'000, 100'000'000, 150'000'000}),
                                          stream({1'500'000, 48'000'000, 152'000'000}),
                                          stream({50'000'000, 100'000'000, 150'000'000})};
  EXPECT_EQ(default_sync_tolerance_ns(cams), 25'000'000);
  const auto sets = group_frame_sets(cams, 25'000'000);
  ASSERT_EQ(sets.size(), 4u);
  EXPECT_EQ(sets[0].t_ns, 0);
  EXPECT_THAT(sets[0].image, ElementsAre(0, 0, -1));
  EXPECT_EQ(sets[1].t_ns, 48'000'000);  // the earliest member
  EXPECT_THAT(sets[1].image, ElementsAre(1, 1, 0));
  EXPECT_THAT(sets[2].image, ElementsAre(2, -1, 1));
  EXPECT_THAT(sets[3].image, ElementsAre(3, 2, 2));

  // A tolerance below the jitter splits the jittered pairs.
  const auto strict = group_frame_sets({cams[0], cams[1]}, 1'000'000);
  ASSERT_EQ(strict.size(), 7u);
  EXPECT_THAT(strict[0].image, ElementsAre(0, -1));
  EXPECT_THAT(strict[1].image, ElementsAre(-1, 0));
}

TEST(DatasetGrouping, DefaultToleranceWithoutPeriods) {
  EXPECT_EQ(default_sync_tolerance_ns({stream({5})}), 1'000'000);
  EXPECT_EQ(default_sync_tolerance_ns({}), 1'000'000);
}

TEST(DatasetGrouping, LoadedDatasetReportsDroppedFrames) {
  const auto dir = test::temp_dir("grouping");
  test::write_dataset(dir, {{1'000'000'000, 1'050'000'000, 1'100'000'000, 1'150'000'000},
                            {1'000'400'000, 1'049'700'000, 1'150'100'000}});
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->sync_tolerance_ns, 25'000'000);
  ASSERT_EQ(ds->frame_sets.size(), 4u);
  EXPECT_THAT(ds->frame_sets[2].image, ElementsAre(2, -1));
  EXPECT_EQ(ds->frame_sets[3].t_ns, 1'150'000'000);
  ASSERT_EQ(ds->warnings.size(), 1u);
  EXPECT_THAT(ds->warnings[0], HasSubstr("1 of 4 frame sets"));

  auto strict = load_dataset(dir, DatasetOptions{.sync_tolerance_ns = 0, .check_images = false});
  ASSERT_TRUE(strict.ok());
  EXPECT_EQ(strict->frame_sets.size(), 7u);
  EXPECT_FALSE(
      load_dataset(dir, DatasetOptions{.sync_tolerance_ns = -1, .check_images = false}).ok());
  std::filesystem::remove_all(dir);
}

TEST(DatasetCsv, ToleratesCrlfSpacesCommentsAndBlankLines) {
  const auto dir = test::good_dataset("csv-tolerant");
  test::write_file(dir / "cam1" / "data.csv",
                   "#timestamp [ns],filename\r\n"
                   "\r\n"
                   "1000000000, 1000000000.png\r\n"
                   "# a comment in between\r\n"
                   "   \r\n"
                   "1050000000 ,\t1050000000.png\r\n"
                   "1100000000,1100000000.png");  // no final newline
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  ASSERT_EQ(ds->cams[1].images.size(), 3u);
  EXPECT_EQ(ds->cams[1].images[1].t_ns, 1'050'000'000);
  EXPECT_EQ(ds->cams[1].images[1].csv_line, 6);
  EXPECT_EQ(ds->cams[1].images[1].path.filename(), "1050000000.png");
  EXPECT_TRUE(ds->cams[1].images[1].path.is_absolute());
  EXPECT_EQ(ds->frame_sets.size(), 3u);
  std::filesystem::remove_all(dir);
}

TEST(DatasetCsv, TokenizerKeepsHeaderAndLineNumbers) {
  const auto dir = test::temp_dir("csv-tokenizer");
  test::write_file(dir / "a.csv", "\xEF\xBB\xBF#a [x], b\n\n1, 2 ,3\n#late comment\n4\n");
  auto t = csv::read(dir / "a.csv");
  ASSERT_TRUE(t.ok());
  EXPECT_THAT(t->comment_header, ElementsAre("a [x]", "b"));
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0].line, 3);
  EXPECT_THAT(t->rows[0].fields, ElementsAre("1", "2", "3"));
  EXPECT_EQ(t->rows[1].line, 5);
  int64_t i = 0;
  double d = 0;
  EXPECT_FALSE(csv::parse_int64("12x", i));
  EXPECT_TRUE(csv::parse_double("+1.5e-3", d));
  EXPECT_EQ(d, 1.5e-3);
  EXPECT_FALSE(csv::parse_double("1.5.", d));
  std::filesystem::remove_all(dir);
}

TEST(DatasetGroundtruth, HeadCsvRoundTripAndMavWrapper) {
  const auto dir = test::temp_dir("gt-mav0");
  test::write_dataset(dir / "mav0", {{1'000'000'000, 1'050'000'000}});
  std::vector<PoseSample> poses(2);
  poses[0].t_ns = 1'000'000'000;
  poses[1].t_ns = 1'050'000'000;
  poses[1].T_rig_head = make_isometry_rotvec(Eigen::Vector3d(0, 3.0, 0), Eigen::Vector3d(1, 2, 3));
  std::filesystem::create_directories(dir / "mav0" / "head_groundtruth");
  ASSERT_TRUE(
      save_pose_groundtruth_csv(dir / "mav0" / "head_groundtruth" / "data.csv", poses).ok());
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_EQ(ds->root, dir / "mav0");
  ASSERT_EQ(ds->groundtruth.size(), 2u);
  EXPECT_LT((ds->groundtruth[1].T_rig_head.matrix() - poses[1].T_rig_head.matrix()).norm(), 1e-14);
  std::filesystem::remove_all(dir);
}

TEST(EurocBodyGroundtruth, ConvertedToHeadPoseAsInverse) {
  const auto dir = test::temp_dir("euroc-body");
  test::write_dataset(dir / "mav0", {{1'000'000'000, 1'050'000'000}});
  // q = 90 deg about z, p = (1, 2, 3): T_W_B.
  test::write_file(dir / "mav0" / "state_groundtruth_estimate0" / "data.csv",
                   "#timestamp,p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],"
                   "q_RS_y [],q_RS_z [],v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],"
                   "b_w_RS_S_x [rad s^-1],b_w_RS_S_y [rad s^-1],b_w_RS_S_z [rad s^-1],"
                   "b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],b_a_RS_S_z [m s^-2]\n"
                   "1000000000,1,2,3,0.7071067811865476,0,0,0.7071067811865476,0,0,0,0,0,0,0,0,0\n"
                   "1050000000,1,2,3.5,1,0,0,0,0,0,0,0,0,0,0,0,0\n");
  auto ds = load_dataset(dir);
  ASSERT_TRUE(ds.ok()) << ds.error().message;
  EXPECT_THAT(ds->groundtruth_source, HasSubstr("state_groundtruth_estimate0"));
  ASSERT_EQ(ds->groundtruth.size(), 2u);
  const Eigen::Isometry3d T_W_B = make_isometry(
      Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(1, 2, 3));
  EXPECT_LT((ds->groundtruth[0].T_rig_head.matrix() - T_W_B.inverse().matrix()).norm(), 1e-12);
  EXPECT_LT((ds->groundtruth[1].T_rig_head.translation() - Eigen::Vector3d(-1, -2, -3.5)).norm(),
            1e-12);

  // A head_groundtruth file takes precedence.
  std::filesystem::create_directories(dir / "mav0" / "head_groundtruth");
  ASSERT_TRUE(
      save_pose_groundtruth_csv(dir / "mav0" / "head_groundtruth" / "data.csv", {PoseSample{}})
          .ok());
  auto ds2 = load_dataset(dir);
  ASSERT_TRUE(ds2.ok()) << ds2.error().message;
  EXPECT_EQ(ds2->groundtruth.size(), 1u);
  EXPECT_THAT(ds2->groundtruth_source, HasSubstr("head_groundtruth"));
  std::filesystem::remove_all(dir);
}

TEST(DatasetHeadModel, PointFilesRoundTrip) {
  const auto dir = test::temp_dir("points");
  const std::vector<Eigen::Vector3d> pts = {{0.1, 0.2, 0.3}, {-1e-3, 1.0 / 3, 2}};
  ASSERT_TRUE(save_points_csv(dir / "p.csv", pts).ok());
  auto back = load_points_csv(dir / "p.csv");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, pts);
  EXPECT_FALSE(save_named_points_csv(dir / "n.csv", {{"a,b", {0, 0, 0}}}).ok());
  EXPECT_FALSE(save_named_points_csv(dir / "n.csv", {{" a", {0, 0, 0}}}).ok());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace headtrack
