// Renderer geometry: a marker at a known 3D point lands where CameraModel::project_rig predicts
// (both the cached-background and the per-frame head path, every preset), and the z-buffer.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "tools/sim/camera_view.hpp"
#include "tools/sim/raster.hpp"
#include "tools/sim/rig.hpp"

namespace headtrack::sim {
namespace {

// A square facing the camera centred on p_rig with side `size` (m); its texture is a Gaussian
// blob on black, so the rendered intensity centroid is the projection of p_rig.
Mesh marker_quad(const CameraModel& cam, const Eigen::Vector3d& p_rig, double size) {
  const Eigen::Matrix3d R = cam.T_rig_cam.linear();
  const Eigen::Vector3d ax = R.col(0) * (0.5 * size), ay = R.col(1) * (0.5 * size);
  Mesh m;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      m.positions.push_back((p_rig + (2 * i - 1) * ax + (2 * j - 1) * ay).cast<float>());
      m.uvs.emplace_back(static_cast<float>(i), static_cast<float>(j));
      m.normals.push_back((-R.col(2)).cast<float>());
    }
  // Counter-clockwise as seen from the camera (outward normal towards it).
  m.triangles = {{0, 2, 1}, {1, 2, 3}};
  return m;
}

std::shared_ptr<Texture> blob_texture() {
  cv::Mat img(64, 64, CV_32F);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const double dx = x + 0.5 - 32, dy = y + 0.5 - 32;
      img.at<float>(y, x) = static_cast<float>(std::exp(-(dx * dx + dy * dy) / (2 * 7.0 * 7.0)));
    }
  return std::make_shared<Texture>(Texture::from_albedo(img));
}

std::shared_ptr<Texture> flat_texture(double albedo) {
  return std::make_shared<Texture>(Texture::from_albedo(cv::Mat(4, 4, CV_32F, cv::Scalar(albedo))));
}

Scene unlit_scene() {
  Scene s;
  s.lighting.ambient = 1.0;  // shade 1 everywhere: radiance = albedo
  return s;
}

Eigen::Vector2d centroid(const cv::Mat& img, const Eigen::Vector2d& around, int half) {
  double sw = 0, sx = 0, sy = 0;
  const int cx = static_cast<int>(std::lround(around.x())), cy = static_cast<int>(std::lround(around.y()));
  for (int y = cy - half; y <= cy + half; ++y)
    for (int x = cx - half; x <= cx + half; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const double v = img.type() == CV_8U ? img.at<uint8_t>(y, x) : img.at<float>(y, x);
      sw += v, sx += v * x, sy += v * y;
    }
  return sw > 0 ? Eigen::Vector2d(sx / sw, sy / sw) : Eigen::Vector2d(-1e9, -1e9);
}

// Points at a typical working depth spread over the image, corners included (distortion).
std::vector<Eigen::Vector3d> probe_points(const CameraModel& cam, double depth) {
  std::vector<Eigen::Vector3d> pts;
  for (double fy : {0.12, 0.5, 0.88})
    for (double fx : {0.1, 0.37, 0.5, 0.9}) {
      const Eigen::Vector2d xn = cam.pixel_to_normalized(Eigen::Vector2d(fx * (cam.width - 1), fy * (cam.height - 1)));
      pts.push_back(cam.T_rig_cam * (Eigen::Vector3d(xn.x(), xn.y(), 1.0) * depth));
    }
  return pts;
}

void check_marker_positions(const RigSetup& rig, double depth, int supersample) {
  SensorModel exact;
  exact.noise = false;
  exact.gain_dn = 250;
  const auto blob = blob_texture();
  for (const auto& cam : rig.rig.cameras) {
    auto view = CameraView::create(cam, supersample, 0.0);
    ASSERT_TRUE(view) << view.error().message;
    const double size = 14.0 * depth / cam.fu;  // ~14 px wide in the image, blob sigma ~1.5 px
    const std::vector<Eigen::Vector3d> points = probe_points(cam, depth);
    // Background path: all markers (far apart) in the cached static scene at once.
    Scene scene = unlit_scene();
    for (const auto& p : points) scene.objects.push_back({"marker", marker_quad(cam, p, size), blob, true});
    view->render_background(scene);
    const cv::Mat background = view->background_radiance().clone();
    // Head path: each marker as the per-frame mesh over an empty background.
    view->render_background(unlit_scene());
    RenderScratch scratch;
    for (const auto& p : points) {
      const auto expected = cam.project_rig(p);
      ASSERT_TRUE(expected);
      const Eigen::Vector2d c_bg = centroid(background, *expected, 12);
      EXPECT_LT((c_bg - *expected).norm(), 0.25)
          << rig.name << " " << cam.name << " x" << supersample << " background path at "
          << expected->transpose() << " got " << c_bg.transpose();
      const Mesh quad = marker_quad(cam, p, size);
      HeadInstant inst{quad.positions, std::vector<float>(4, 1.0f)};
      const HeadPatch patch = view->render_head(quad, *blob, {inst}, scratch);
      const cv::Mat img = view->expose(patch, exact, 1);
      const Eigen::Vector2d c_head = centroid(img, *expected, 12);
      EXPECT_LT((c_head - *expected).norm(), 0.25)
          << rig.name << " " << cam.name << " x" << supersample << " head path at "
          << expected->transpose() << " got " << c_head.transpose();
    }
  }
}

TEST(Render, MarkerLandsWhereTheCameraModelProjectsPet4) {
  auto rig = make_rig("pet4", false);
  ASSERT_TRUE(rig);
  check_marker_positions(*rig, 0.6, 1);  // the pet4 default
  check_marker_positions(*rig, 0.6, 2);
}

TEST(Render, MarkerLandsWhereTheCameraModelProjectsMri2) {
  auto rig = make_rig("mri2", false);
  ASSERT_TRUE(rig);
  check_marker_positions(*rig, 0.09, 2);  // the mri2 default
}

TEST(Render, MarkerLandsWhereTheCameraModelProjectsMri2Hires) {
  auto rig = make_rig("mri2", true);
  ASSERT_TRUE(rig);
  check_marker_positions(*rig, 0.09, 1);
}

TEST(Render, NearerSurfaceHidesFartherInEitherDrawOrder) {
  auto rig = make_rig("mri2", false);
  ASSERT_TRUE(rig);
  const CameraModel& cam = rig->rig.cameras[0];
  const Eigen::Vector3d axis = cam.T_rig_cam.linear().col(2), c = cam.center_rig();
  const Mesh near_quad = marker_quad(cam, c + 0.08 * axis, 0.05);
  const Mesh far_quad = marker_quad(cam, c + 0.12 * axis, 0.10);
  const Eigen::Vector2d centre(cam.cu, cam.cv);
  for (bool near_first : {true, false}) {
    auto view = CameraView::create(cam, 1, 0.0);
    ASSERT_TRUE(view);
    Scene scene = unlit_scene();
    SceneObject n{"near", near_quad, flat_texture(0.8), true}, f{"far", far_quad, flat_texture(0.3), true};
    if (near_first) {
      scene.objects = {n, f};
    } else {
      scene.objects = {f, n};
    }
    view->render_background(scene);
    const cv::Mat& bg = view->background_radiance();
    const int cx = static_cast<int>(centre.x()), cy = static_cast<int>(centre.y());
    EXPECT_NEAR(bg.at<float>(cy, cx), 0.8, 0.01) << "near first: " << near_first;
    // The far quad is visible around the near one.
    const auto edge = cam.project_rig(c + 0.12 * axis + cam.T_rig_cam.linear().col(0) * 0.04);
    ASSERT_TRUE(edge);
    EXPECT_NEAR(bg.at<float>(static_cast<int>(edge->y()), static_cast<int>(edge->x())), 0.3, 0.01);
  }
  // A static surface in front of the moving head occludes it (the coil over the face).
  auto view = CameraView::create(cam, 2, 0.0);
  ASSERT_TRUE(view);
  Scene scene = unlit_scene();
  scene.objects.push_back({"near", near_quad, flat_texture(0.8), true});
  view->render_background(scene);
  HeadInstant inst{far_quad.positions, std::vector<float>(4, 1.0f)};
  RenderScratch scratch;
  SensorModel exact;
  exact.noise = false;
  exact.gain_dn = 250;
  const cv::Mat img = view->expose(view->render_head(far_quad, *flat_texture(0.3), {inst}, scratch), exact, 1);
  EXPECT_EQ(img.at<uint8_t>(static_cast<int>(centre.y()), static_cast<int>(centre.x())), 200);
  const auto edge = cam.project_rig(c + 0.12 * axis + cam.T_rig_cam.linear().col(0) * 0.04);
  EXPECT_EQ(img.at<uint8_t>(static_cast<int>(edge->y()), static_cast<int>(edge->x())), 75);
}

TEST(Render, TrianglesSharingAnEdgeLeaveNoGaps) {
  // A fan of thin triangles (many shared edges) over a flat background must cover every pixel.
  PinholeCanvas canvas;
  canvas.fx = canvas.fy = 100;
  canvas.cx = 31.7;
  canvas.cy = 30.2;
  canvas.width = canvas.height = 64;
  Mesh m;
  m.positions.emplace_back(0.0f, 0.0f, 1.0f);
  m.uvs.emplace_back(0.5f, 0.5f);
  const int n = 37;
  for (int i = 0; i <= n; ++i) {
    const double a = 2 * M_PI * i / n;
    m.positions.emplace_back(static_cast<float>(0.5 * std::cos(a)), static_cast<float>(0.5 * std::sin(a)), 1.0f);
    m.uvs.emplace_back(0.5f, 0.5f);
  }
  for (uint32_t i = 1; i <= static_cast<uint32_t>(n); ++i) m.triangles.push_back({0, i, i + 1});
  m.normals.assign(m.positions.size(), Eigen::Vector3f(0, 0, -1));
  std::vector<float> shade(m.positions.size(), 1.0f);
  const auto tex = flat_texture(1.0);
  RasterBuffer buf{cv::Mat(64, 64, CV_32F, cv::Scalar(0)), cv::Mat(64, 64, CV_32F, cv::Scalar(0)), 0, 0};
  DrawItem item{&m.positions, &shade, &m, tex.get(), false};
  rasterize(canvas, item, buf);
  // Pixels well inside the disc (radius 50 px) are all covered.
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if (std::hypot(x - canvas.cx, y - canvas.cy) < 25) {
        EXPECT_GT(buf.color.at<float>(y, x), 0.99f) << x << "," << y;
      }
}

TEST(Render, BackFacesAreCulled) {
  PinholeCanvas canvas;
  canvas.fx = canvas.fy = 50;
  canvas.cx = canvas.cy = 16;
  canvas.width = canvas.height = 32;
  Mesh m;
  m.positions = {{-1, -1, 2}, {1, -1, 2}, {0, 1, 2}};
  m.uvs.assign(3, Eigen::Vector2f(0.5f, 0.5f));
  m.normals.assign(3, Eigen::Vector3f(0, 0, -1));
  std::vector<float> shade(3, 1.0f);
  const auto tex = flat_texture(1.0);
  for (bool facing : {true, false}) {
    // In the camera frame (y down) a triangle is front-facing when its outward normal
    // (b - a) x (c - a) points towards the camera, i.e. has negative z.
    m.triangles = {facing ? std::array<uint32_t, 3>{0, 2, 1} : std::array<uint32_t, 3>{0, 1, 2}};
    RasterBuffer buf{cv::Mat(32, 32, CV_32F, cv::Scalar(0)), cv::Mat(32, 32, CV_32F, cv::Scalar(0)), 0, 0};
    DrawItem item{&m.positions, &shade, &m, tex.get(), true};
    rasterize(canvas, item, buf);
    EXPECT_EQ(buf.color.at<float>(16, 16) > 0.5f, facing);
  }
}

}  // namespace
}  // namespace headtrack::sim
