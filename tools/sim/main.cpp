// headtrack-sim: command line for the simulator (docs/simulator.md). Exit codes: 0 ok, 64 bad
// usage, 1 runtime error.
#include <CLI/CLI.hpp>
#include <iostream>
#include <sstream>
#include <string>

#include "tools/sim/motion.hpp"
#include "tools/sim/simulator.hpp"

namespace {
constexpr int kExitUsage = 64;
}

int main(int argc, char** argv) {
  using headtrack::sim::SimConfig;
  SimConfig c;
  CLI::App app{
      "headtrack-sim: renders a synthetic multi-camera head-motion dataset (EuRoC/ASL layout) "
      "with ground truth, the software twin of the papers' phantom bench."};
  app.add_option("--rig", c.rig, "pet4 | mri2 | dataset folder with camN/sensor.yaml")->required();
  std::string motions;
  for (const auto& n : headtrack::sim::Motion::names()) motions += (motions.empty() ? "" : "|") + n;
  app.add_option("--motion", c.motion, motions)->required()->check(CLI::IsMember(headtrack::sim::Motion::names()));
  app.add_option("--frames", c.frames, "number of frame sets")->check(CLI::Range(1, 10000000))->capture_default_str();
  app.add_option("--seed", c.seed, "seed for textures, motion, noise and drops")->capture_default_str();
  app.add_option("--out", c.out, "output dataset folder (new or empty)")->required();
  app.add_flag("--overwrite", c.overwrite, "replace an earlier headtrack-sim output in --out");
  app.add_flag("--hires", c.hires, "mri2 at 1284x724 instead of 640x360");
  app.add_option("--motion-scale", c.motion_scale, "amplitude factor (laser, clinical)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_option("--motion-speed", c.motion_speed, "time factor for laser (>1 faster)")
      ->check(CLI::Range(0.01, 100.0))->capture_default_str();
  app.add_flag("--motion-fit", c.motion_fit, "time-scale the laser programme to the sequence length");
  app.add_option("--motion-offset", c.motion_offset_s,
                 "programme time (s) at frame 0, e.g. 105 starts laser at segment g")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  app.add_option("--event", c.events,
                 "eyebrow:F0-F1 | smile:F0-F1 | talk:F0-F1 | leave-pair:P:F0-F1 | drop:C:F0-F1 "
                 "(repeatable)");
  app.add_option("--drop-rate", c.drop_rate, "probability that a camera image is dropped")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--head", c.head_file, "head mesh (.glb); default: bundled Lee Perry-Smith scan")
      ->check(CLI::ExistingFile);
  app.add_option("--texture", c.texture_file, "albedo image for the head mesh")->check(CLI::ExistingFile);
  std::vector<double> head_pose;
  app.add_option("--head-pose", head_pose,
                 "reference pose T_rig_head: x y z (mm) rx ry rz (deg, R = Rz Ry Rx)")
      ->expected(6);
  app.add_option("--exposure-ms", c.exposure_ms, "exposure time (default 5 pet4, 4 mri2; 0 = no blur)");
  app.add_option("--blur-subframes", c.blur_subframes, "sub-frames per exposure (0 = adaptive)")
      ->check(CLI::Range(0, 64))->capture_default_str();
  app.add_option("--max-subframes", c.max_subframes, "cap for adaptive sub-frames")
      ->check(CLI::Range(1, 64))->capture_default_str();
  app.add_option("--supersample", c.supersample,
                 "anti-aliasing: canvas pixels per pixel (1-4; 0 = per rig: pet4 1, mri2 2)")
      ->check(CLI::Range(0, 4))->capture_default_str();
  app.add_option("--vignetting", c.vignetting, "relative darkening at the corners (0 = off)")
      ->check(CLI::Range(0.0, 0.95))->capture_default_str();
  app.add_option("--skin-detail", c.skin_detail, "amplitude of fine procedural skin texture (0 = off)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  app.add_option("--read-noise", c.sensor.read_noise_dn, "read noise sigma (DN)")
      ->check(CLI::Range(0.0, 100.0))->capture_default_str();
  app.add_option("--electrons-per-dn", c.sensor.electrons_per_dn, "conversion gain for shot noise (0 = off)")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  app.add_option("--gain", c.sensor.gain_dn, "DN per unit radiance (brightness)")
      ->check(CLI::Range(1.0, 10000.0))->capture_default_str();
  bool no_noise = false;
  app.add_flag("--no-noise", no_noise, "noise-free images");
  app.add_flag("--mark-landmarks", c.mark_landmarks, "paint the 16 facial landmarks (visual check)");
  app.add_option("--threads", c.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 256))->capture_default_str();
  app.add_option("--png-compression", c.png_compression, "PNG compression level 0-9")
      ->check(CLI::Range(0, 9))->capture_default_str();
  app.add_option("--t0-ns", c.t0_ns, "timestamp of frame 0 (ns)")->capture_default_str();
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "no progress output");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }
  if (!head_pose.empty()) c.head_pose = {head_pose[0], head_pose[1], head_pose[2],
                                          head_pose[3], head_pose[4], head_pose[5]};
  c.sensor.noise = !no_noise;
  c.progress = !quiet;
  std::ostringstream cmd;
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  c.command_line = cmd.str();

  // Event specs are usage: check them before any work.
  for (const auto& spec : c.events) {
    auto e = headtrack::sim::parse_event(spec);
    if (!e) {
      std::cerr << "headtrack-sim: " << e.error().message << "\n";
      return kExitUsage;
    }
  }
  auto r = headtrack::sim::run_simulation(c, &std::cerr);
  if (!r) {
    std::cerr << "headtrack-sim: " << r.error().message << "\n";
    return 1;
  }
  if (!quiet) {
    std::cerr << "headtrack-sim: wrote " << r->images_written << " images (" << r->images_dropped
              << " dropped) for " << r->frames << " frame sets to " << c.out.string() << " in "
              << r->wall_s << " s (start-up " << r->setup_s << " s, " << r->frame_sets_per_s
              << " frame sets/s)\n";
  }
  return 0;
}
