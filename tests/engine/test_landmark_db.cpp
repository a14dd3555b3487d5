#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <random>

#include "pipeline/engine/landmark_db.hpp"
#include "pipeline/engine/tracker.hpp"
#include "tests/common/test_data.hpp"
#include "tests/common/test_rig.hpp"

namespace headtrack {
namespace {

cv::Mat random_descriptors(int rows, std::mt19937& rng) {
  cv::Mat d(rows, 128, CV_32F);
  std::normal_distribution<float> n;
  for (int r = 0; r < rows; ++r) {
    float s = 0;
    for (int k = 0; k < 128; ++k) s += (d.at<float>(r, k) = n(rng)) * d.at<float>(r, k);
    d.row(r) /= std::sqrt(s);
  }
  return d;
}

TEST(LandmarkDatabase, SaveLoadRoundTripAndCompaction) {
  std::mt19937 rng(3);
  LandmarkDatabase db;
  for (int i = 0; i < 50; ++i) db.add(Eigen::Vector3d(i, -i, 0.5 * i), random_descriptors(1 + i % 3, rng), i);
  db.remove(7);
  db[3].inliers = 9;
  const auto dir = test::temp_dir("lmdb");
  ASSERT_TRUE(db.save(dir / "db.bin").ok());
  auto loaded = LandmarkDatabase::load(dir / "db.bin");
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->alive_count(), 49u);
  db.compact();
  ASSERT_EQ(db.size(), loaded->size());
  for (size_t i = 0; i < db.size(); ++i) {
    EXPECT_EQ(db[i].X_ref, (*loaded)[i].X_ref);
    EXPECT_EQ(db[i].inliers, (*loaded)[i].inliers);
    EXPECT_EQ(db[i].desc_count, (*loaded)[i].desc_count);
  }
  EXPECT_EQ(cv::norm(db.descriptors(), loaded->descriptors(), cv::NORM_INF), 0.0);
}

TEST(LandmarkDatabase, TemplatesAreSavedAndChecked) {
  std::mt19937 rng(5);
  LandmarkDatabase db;
  for (int i = 0; i < 4; ++i) db.add(Eigen::Vector3d(i, 1, 2), random_descriptors(1, rng), i);
  Landmark::Template t;
  t.camera = 1;
  t.q_M = Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()));
  t.offset_px = {0.25, -0.5};
  t.t_M = {0.012, -0.003, 0.025};  // version 3
  t.pixels.resize(15 * 15);
  for (size_t k = 0; k < t.pixels.size(); ++k) t.pixels[k] = uint8_t(k * 7);
  // An averaged template holds fractional grey levels: saved rounded to 8 bits.
  t.pixels[0] = 10.4f;
  t.pixels[1] = 260.f;
  db[2].templates.push_back(t);
  t.camera = 0;
  db[2].templates.push_back(t);
  const auto dir = test::temp_dir("lmdb-tpl");
  ASSERT_TRUE(db.save(dir / "db.bin").ok());
  auto loaded = LandmarkDatabase::load(dir / "db.bin");
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE((*loaded)[0].templates.empty());
  ASSERT_EQ((*loaded)[2].templates.size(), 2u);
  const auto& u = (*loaded)[2].templates[0];
  EXPECT_EQ(u.camera, 1);
  EXPECT_LT(u.q_M.angularDistance(t.q_M), 1e-12);
  EXPECT_EQ(u.offset_px, t.offset_px);
  EXPECT_EQ(u.t_M, t.t_M);
  ASSERT_EQ(u.pixels.size(), t.pixels.size());
  EXPECT_EQ(u.pixels[0], 10.f);
  EXPECT_EQ(u.pixels[1], 255.f);
  EXPECT_TRUE(std::equal(u.pixels.begin() + 2, u.pixels.end(), t.pixels.begin() + 2));
  EXPECT_EQ((*loaded)[2].templates[1].camera, 0);
  // A template whose rotation is not a unit quaternion is corruption, named as such.
  {
    std::fstream f(dir / "db.bin", std::ios::in | std::ios::out | std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), {});
    // Landmark 2's first template starts after three landmarks of (8 + 24 + 28 + 512) bytes, its
    // own 572 and the template count; past the header (8 + 4 + 4 + 8 + 8).
    const size_t header = 32, record = 8 + 24 + 28 + 512;
    const size_t q_w = header + 2 * (record + 1) + record + 1 + 4;
    f.seekp(long(q_w));
    const double bad = 3.0;
    f.write(reinterpret_cast<const char*>(&bad), sizeof bad);
  }
  auto corrupt = LandmarkDatabase::load(dir / "db.bin");
  ASSERT_FALSE(corrupt.ok());
  EXPECT_NE(corrupt.error().message.find("corrupt template of landmark 2"), std::string::npos)
      << corrupt.error().message;
}

TEST(LandmarkDatabase, IndicesFromBeforeACompactionAreMappedThroughIds) {
  std::mt19937 rng(4);
  LandmarkDatabase db;
  for (int i = 0; i < 20; ++i) db.add(Eigen::Vector3d(i, 0, 1), random_descriptors(1, rng), i);
  const std::vector<int64_t> ids = {db[2].id, db[5].id, db[19].id};
  const uint64_t generation = db.generation();
  db.remove(0);
  db.remove(5);
  db.compact();
  EXPECT_NE(db.generation(), generation);
  std::vector<int> indices;
  db.remap(ids, indices);
  ASSERT_EQ(indices.size(), 3u);
  EXPECT_EQ(indices[0], 1);   // landmark 2 moved down by one
  EXPECT_EQ(indices[1], -1);  // landmark 5 is gone
  EXPECT_EQ(indices[2], 17);
  EXPECT_EQ(db[size_t(indices[2])].X_ref.x(), 19);
}

TEST(LandmarkDatabase, CorruptFilesAreErrorsNamingTheFile) {
  std::mt19937 rng(4);
  LandmarkDatabase db;
  for (int i = 0; i < 5; ++i) db.add(Eigen::Vector3d(i, 0, 0), random_descriptors(2, rng), 0);
  const auto dir = test::temp_dir("lmdb-bad");
  const auto file = dir / "db.bin";
  ASSERT_TRUE(db.save(file).ok());
  std::filesystem::resize_file(file, std::filesystem::file_size(file) - 100);
  auto r = LandmarkDatabase::load(file);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("db.bin"), std::string::npos);
  EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
  std::ofstream(dir / "junk.bin") << "not a database at all";
  EXPECT_FALSE(LandmarkDatabase::load(dir / "junk.bin").ok());
  EXPECT_FALSE(LandmarkDatabase::load(dir / "missing.bin").ok());
}

// A map of another detector's descriptor length is refused by name, not matched out of bounds.
TEST(LandmarkDatabase, TrackerRefusesAMapOfAnotherDescriptorLength) {
  LandmarkDatabase db(64);
  db.add(Eigen::Vector3d(0, 0, 0.5), cv::Mat::ones(1, 64, CV_32F) / 8, 0);
  const auto file = test::temp_dir("lmdb-dims") / "db64.bin";
  ASSERT_TRUE(db.save(file).ok());
  Rig rig;
  rig.cameras = {test::yawed_camera("cam0", 10, {-0.025, 0, 0}), test::yawed_camera("cam1", -10, {0.025, 0, 0})};
  Tracker tracker(rig, EngineConfig{});
  const auto r = tracker.load_database(file);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("db64.bin"), std::string::npos);
  EXPECT_NE(r.error().message.find("64"), std::string::npos);
  EXPECT_EQ(tracker.database_size(), 0u);
}

TEST(LandmarkDatabase, NearestNeighboursFindTheOwningLandmarkAtScale) {
  std::mt19937 rng(5);
  LandmarkDatabase db;
  const cv::Mat all = random_descriptors(12000, rng);
  for (int i = 0; i < all.rows; ++i) db.add(Eigen::Vector3d(i, 0, 0), all.row(i), 0);
  cv::Mat queries = all.rowRange(100, 200).clone();
  std::vector<std::array<LandmarkDatabase::Neighbour, 2>> nn;
  db.knn2(queries, nn);
  int correct = 0;
  for (int q = 0; q < queries.rows; ++q) correct += nn[size_t(q)][0].landmark == 100 + q;
  EXPECT_GE(correct, 95);  // approximate index: a few misses are allowed
}

}  // namespace
}  // namespace headtrack
