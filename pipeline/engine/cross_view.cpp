// CrossViewMatcher: epipolar-guided pairwise matching, union of pairs into tracks, triangulation.
#include "pipeline/engine/cross_view.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace headtrack {

CrossViewMatcher::CrossViewMatcher(const Rig& rig, const CrossViewConfig& config)
    : config_(config), cameras_(estimation::make_pinhole_cameras(rig)) {
  for (size_t a = 0; a < rig.cameras.size(); ++a) {
    for (size_t b = a + 1; b < rig.cameras.size(); ++b) {
      if (!estimation::view_overlap(rig.cameras[a], rig.cameras[b]).overlap) continue;
      pairs_.emplace_back(static_cast<int>(a), static_cast<int>(b));
      filters_.emplace_back(rig.cameras[a], rig.cameras[b], config.epipolar_px);
      indices_.emplace_back(filters_.back().F);
    }
  }
  tri_options_.max_reprojection_px = config.max_reprojection_px;
  tri_options_.min_angle_deg = config.min_angle_deg;
}

void CrossViewMatcher::match_pair(size_t pair, const FrameFeatures& a, const FrameFeatures& b,
                                  std::vector<std::pair<int, int>>& out) const {
  out.clear();
  const auto& F = filters_[pair].F;
  const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
  if (na == 0 || nb == 0) return;
  const int dims = a.descriptors.cols;
  const double max_px = config_.epipolar_px;
  const float ratio2 = static_cast<float>(config_.ratio * config_.ratio);
  constexpr float kInf = std::numeric_limits<float>::max();

  // Best and second best per feature of a and of b, over epipolar candidates only: the epipolar
  // constraint is applied first, so the ratio test compares only geometrically possible matches.
  std::vector<float> best_a(size_t(na), kInf), second_a(size_t(na), kInf);
  std::vector<int> arg_a(size_t(na), -1);
  std::vector<float> best_b(size_t(nb), kInf), second_b(size_t(nb), kInf);
  std::vector<int> arg_b(size_t(nb), -1);
  std::vector<int> claims_b(size_t(nb), 0);  // how many a-features chose this b-feature

  // b's features near each epipolar line, from b's features ordered along the lines (a copy of
  // the pair's index: match() is const and keeps no per-frame state).
  estimation::EpipolarIndex index = indices_[pair];
  index.build(b.ideal_px);
  std::vector<int> near;
  for (int i = 0; i < na; ++i) {
    const float* da = a.descriptors.ptr<float>(i);
    near.clear();
    index.near_line(a.ideal_px[size_t(i)], max_px, near);
    for (const int j : near) {
      const auto& xb = b.ideal_px[size_t(j)];
      // Symmetric check: distance of xa to the line F^T xb.
      if (!estimation::passes_epipolar(F, a.ideal_px[size_t(i)], xb, max_px)) continue;
      const float d = descriptor_distance2(da, b.descriptors.ptr<float>(j), dims);
      if (d < best_a[size_t(i)]) {
        second_a[size_t(i)] = best_a[size_t(i)];
        best_a[size_t(i)] = d;
        arg_a[size_t(i)] = j;
      } else if (d < second_a[size_t(i)]) {
        second_a[size_t(i)] = d;
      }
      if (d < best_b[size_t(j)]) {
        second_b[size_t(j)] = best_b[size_t(j)];
        best_b[size_t(j)] = d;
        arg_b[size_t(j)] = i;
      } else if (d < second_b[size_t(j)]) {
        second_b[size_t(j)] = d;
      }
    }
  }
  for (int i = 0; i < na; ++i) {
    const int j = arg_a[size_t(i)];
    if (j >= 0 && best_a[size_t(i)] < ratio2 * second_a[size_t(i)]) ++claims_b[size_t(j)];
  }
  for (int i = 0; i < na; ++i) {
    const int j = arg_a[size_t(i)];
    if (j < 0) continue;
    if (!(best_a[size_t(i)] < ratio2 * second_a[size_t(i)])) continue;  // ratio test a -> b
    // Multiple-match filter (Kyme 2020 §2.A a): a feature matched by more than one feature of
    // the other view is ambiguous and dropped entirely.
    if (claims_b[size_t(j)] > 1) continue;
    if (config_.mutual) {
      if (arg_b[size_t(j)] != i) continue;
      if (!(best_b[size_t(j)] < ratio2 * second_b[size_t(j)])) continue;
    }
    out.emplace_back(i, j);
  }
}

namespace {
struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[size_t(x)] != x) x = parent[size_t(x)] = parent[size_t(parent[size_t(x)])];
    return x;
  }
  void unite(int a, int b) { parent[size_t(find(a))] = find(b); }
};
}  // namespace

void CrossViewMatcher::match(const std::vector<FrameFeatures>& features, std::vector<Track>& tracks,
                             CrossViewStats& stats) const {
  tracks.clear();
  stats = {};
  const size_t ncam = features.size();
  std::vector<int> offset(ncam + 1, 0);
  for (size_t c = 0; c < ncam; ++c) offset[c + 1] = offset[c] + static_cast<int>(features[c].size());
  const int total = offset[ncam];
  if (total == 0) return;
  UnionFind uf(static_cast<size_t>(total));
  std::vector<uint8_t> linked(static_cast<size_t>(total), 0);
  std::vector<std::pair<int, int>> matches;
  for (size_t p = 0; p < pairs_.size(); ++p) {
    const auto [ca, cb] = pairs_[p];
    match_pair(p, features[size_t(ca)], features[size_t(cb)], matches);
    stats.pair_matches += static_cast<int>(matches.size());
    for (const auto& [i, j] : matches) {
      const int na = offset[size_t(ca)] + i, nb = offset[size_t(cb)] + j;
      uf.unite(na, nb);
      linked[size_t(na)] = linked[size_t(nb)] = 1;
    }
  }
  // Gather components: root -> list of nodes.
  std::vector<int> root_to_track(static_cast<size_t>(total), -1);
  std::vector<Track> raw;
  std::vector<uint8_t> bad;
  for (size_t c = 0; c < ncam; ++c) {
    for (int f = 0; f < static_cast<int>(features[c].size()); ++f) {
      const int node = offset[c] + f;
      if (!linked[size_t(node)]) continue;
      const int root = uf.find(node);
      int& t = root_to_track[size_t(root)];
      if (t < 0) {
        t = static_cast<int>(raw.size());
        raw.emplace_back();
        bad.push_back(0);
      }
      Track& tr = raw[size_t(t)];
      bool dup = false;
      for (int v = 0; v < tr.num_views; ++v) dup |= tr.camera[size_t(v)] == static_cast<int>(c);
      if (dup || tr.num_views == Track::kMaxViews) {
        bad[size_t(t)] = 1;  // one camera twice: the pairwise matches disagree
        continue;
      }
      tr.camera[size_t(tr.num_views)] = static_cast<int>(c);
      tr.feature[size_t(tr.num_views)] = f;
      ++tr.num_views;
    }
  }
  std::array<estimation::ViewObservation, Track::kMaxViews> views;
  for (size_t t = 0; t < raw.size(); ++t) {
    ++stats.tracks_built;
    if (bad[t]) {
      ++stats.tracks_inconsistent;
      continue;
    }
    Track& tr = raw[t];
    for (int v = 0; v < tr.num_views; ++v)
      views[size_t(v)] = {tr.camera[size_t(v)],
                          features[size_t(tr.camera[size_t(v)])].ideal_px[size_t(tr.feature[size_t(v)])]};
    const auto tri = estimation::triangulate(
        cameras_, std::span<const estimation::ViewObservation>(views.data(), size_t(tr.num_views)),
        tri_options_);
    if (!tri.ok()) {
      ++stats.triangulation_failed;
      continue;
    }
    tr.X_rig = tri.X_rig;
    tr.max_reprojection_px = tri.max_reprojection_px;
    tracks.push_back(tr);
  }
}

}  // namespace headtrack
