// Test helper: writes pose CSVs made from a ground truth, perfect and deterministically perturbed,
// to exercise headtrack-eval on real data (docs/evaluation.md, "Examples").
#include <cmath>
#include <iostream>
#include <random>
#include <string>

#include "io/dataset.hpp"
#include "io/pose_csv.hpp"
#include "pipeline/core/rigid.hpp"
#include "tools/eval/inputs.hpp"
#include "tools/eval/metrics.hpp"

namespace {

int usage() {
  std::cerr << "usage: make_eval_poses DATASET GROUNDTRUTH PERFECT.csv [PERTURBED.csv]\n"
               "  poses at the dataset's frame sets; PERTURBED adds a 0.5 mm offset, a 0.1 deg\n"
               "  tilt about rig y, 0.2 mm / 0.02 deg noise, frames 10-14 lost, 30 suspect and\n"
               "  frames 60-61 dropped\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace headtrack;
  if (argc < 4 || argc > 5) return usage();
  auto ds = load_dataset(argv[1]);
  if (!ds) {
    std::cerr << ds.error().message << "\n";
    return 1;
  }
  auto format = eval::detect_groundtruth_format(argv[2]);
  if (!format) {
    std::cerr << format.error().message << "\n";
    return 1;
  }
  auto gt = *format == eval::GroundTruthFormat::euroc_body ? load_euroc_body_groundtruth_csv(argv[2])
            : *format == eval::GroundTruthFormat::tum_body ? load_tum_body_groundtruth_txt(argv[2])
                                                           : load_pose_groundtruth_csv(argv[2]);
  if (!gt) {
    std::cerr << gt.error().message << "\n";
    return 1;
  }

  std::vector<std::pair<int64_t, Eigen::Isometry3d>> truth;  // (frame set t, T_rig_head)
  for (const FrameSet& fs : ds->frame_sets)
    if (auto T = eval::groundtruth_at(*gt, fs.t_ns)) truth.emplace_back(fs.t_ns, *T);
  if (truth.empty()) {
    std::cerr << "no frame set has ground truth\n";
    return 1;
  }
  const Eigen::Isometry3d ref_inv = truth.front().second.inverse();

  for (int pass = 0; pass < (argc == 5 ? 2 : 1); ++pass) {
    auto out = PoseCsvWriter::open(argv[3 + pass]);
    if (!out) {
      std::cerr << out.error().message << "\n";
      return 1;
    }
    std::mt19937 rng(1234);
    std::normal_distribution<double> n_mm(0.0, 0.2), n_deg(0.0, 0.02);
    for (size_t i = 0; i < truth.size(); ++i) {
      Eigen::Isometry3d M = truth[i].second * ref_inv;
      PoseRecord r;
      r.frame = static_cast<int64_t>(i);
      r.t_ns = truth[i].first;
      r.status = PoseStatus::ok;
      r.landmarks = 60;
      r.inliers = 55;
      r.rms_px = 0.3;
      if (pass == 1) {
        if (i == 60 || i == 61) continue;
        if (i >= 10 && i < 15) r.status = PoseStatus::lost;
        if (i == 30) r.status = PoseStatus::suspect;
        if (i > 0) {
          Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
          E.linear() = from_euler_xyz_deg({n_deg(rng), 0.1 + n_deg(rng), n_deg(rng)});
          E.translation() = Eigen::Vector3d(0.5 + n_mm(rng), n_mm(rng), n_mm(rng)) / 1000.0;
          M = E * M;
        }
      }
      r.q = Eigen::Quaterniond(M.linear());
      r.t_mm = M.translation() * 1000.0;
      if (auto ok = out->write(r); !ok) {
        std::cerr << ok.error().message << "\n";
        return 1;
      }
    }
    out->flush();
  }
  return 0;
}
