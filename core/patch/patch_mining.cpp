#include "core/patch/patch_mining.h"

#include <algorithm>
#include <cmath>

#include "core/common/splitmix64.h"
#include "core/vo/stereo_matcher.h"

namespace dub4 {

MiningStats& MiningStats::operator+=(const MiningStats& o) {
  seeds += o.seeds;
  stereo += o.stereo;
  consistent += o.consistent;
  retrained += o.retrained;
  unaliased += o.unaliased;
  kept += o.kept;
  return *this;
}

namespace {

struct Window {
  int cx, cy, w, h;
};

float overlap(const Window& a, const Window& b) {
  const int ix = std::max(0, std::min(a.cx + a.w, b.cx + b.w) - std::max(a.cx, b.cx));
  const int iy = std::max(0, std::min(a.cy + a.h, b.cy + b.h) - std::max(a.cy, b.cy));
  const float inter = float(ix * iy);
  return inter / float(a.w * a.h + b.w * b.h - ix * iy);
}

bool inside(const AcfView& acf, int cx, int cy, int w, int h) {
  return cx >= 0 && cy >= 0 && cx + w <= acf.cells_w && cy + h <= acf.cells_h;
}

// The distinctive windows of one size: most normalised-gradient energy (ACF channel 3), greedy, with
// little overlap.
std::vector<Window> seed_windows(const AcfView& acf, const PatchSize& s, const MiningConfig& cfg) {
  const int W = acf.cells_w, H = acf.cells_h;
  std::vector<double> sat(std::size_t(W + 1) * std::size_t(H + 1), 0.0);  // summed area of channel 3
  for (int y = 0; y < H; ++y) {
    double row = 0;
    for (int x = 0; x < W; ++x) {
      row += acf.cell(x, y)[3];
      sat[std::size_t(y + 1) * (W + 1) + std::size_t(x + 1)] = sat[std::size_t(y) * (W + 1) + std::size_t(x + 1)] + row;
    }
  }
  const auto area = [&](int x, int y, int w, int h) {
    return sat[std::size_t(y + h) * (W + 1) + std::size_t(x + w)] - sat[std::size_t(y) * (W + 1) + std::size_t(x + w)] -
           sat[std::size_t(y + h) * (W + 1) + std::size_t(x)] + sat[std::size_t(y) * (W + 1) + std::size_t(x)];
  };
  struct Scored {
    double e;
    Window w;
  };
  std::vector<Scored> all;
  const int b = cfg.border_cells;
  for (int y = b; y + s.cells_h <= H - b; y += cfg.candidate_stride)
    for (int x = b; x + s.cells_w <= W - b; x += cfg.candidate_stride)
      all.push_back({area(x, y, s.cells_w, s.cells_h), {x, y, s.cells_w, s.cells_h}});
  std::stable_sort(all.begin(), all.end(), [](const Scored& a, const Scored& c) { return a.e > c.e; });
  std::vector<Window> out;
  for (const Scored& c : all) {
    if (int(out.size()) >= s.candidates) break;
    if (c.e <= 0) break;
    bool ok = true;
    for (const Window& o : out)
      if (overlap(o, c.w) > cfg.max_overlap) {
        ok = false;
        break;
      }
    if (ok) out.push_back(c.w);
  }
  return out;
}

// Scales every channel by s (clamped) or box-blurs or shifts: the synthetic variants.
void scaled(ConstImageU8 in, float s, std::vector<std::uint8_t>& out) {
  out.resize(std::size_t(in.width) * in.height * in.channels);
  std::uint8_t lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = std::uint8_t(std::clamp(std::lround(float(i) * s), 0L, 255L));
  for (int y = 0; y < in.height; ++y) {
    const std::uint8_t* r = in.row(y);
    std::uint8_t* o = out.data() + std::size_t(y) * in.width * in.channels;
    for (int x = 0; x < in.width * in.channels; ++x) o[x] = lut[r[x]];
  }
}
void box_blurred(ConstImageU8 in, int radius, std::vector<std::uint8_t>& out) {
  const int w = in.width, h = in.height, c = in.channels;
  std::vector<std::uint32_t> tmp(std::size_t(w) * h * c);
  out.resize(tmp.size());
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* r = in.row(y);
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) {
        std::uint32_t s = 0;
        int n = 0;
        for (int d = -radius; d <= radius; ++d) {
          const int xx = std::clamp(x + d, 0, w - 1);
          s += r[xx * c + k];
          ++n;
        }
        tmp[(std::size_t(y) * w + x) * c + k] = s * 16 / std::uint32_t(n);
      }
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) {
        std::uint32_t s = 0;
        int n = 0;
        for (int d = -radius; d <= radius; ++d) {
          const int yy = std::clamp(y + d, 0, h - 1);
          s += tmp[(std::size_t(yy) * w + x) * c + k];
          ++n;
        }
        out[(std::size_t(y) * w + x) * c + k] = std::uint8_t((s / std::uint32_t(n) + 8) / 16);
      }
}
void shifted(ConstImageU8 in, int d, std::vector<std::uint8_t>& out) {
  const int w = in.width, h = in.height, c = in.channels;
  out.resize(std::size_t(w) * h * c);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* r = in.row(std::clamp(y - d, 0, h - 1));
    std::uint8_t* o = out.data() + std::size_t(y) * w * c;
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k) o[x * c + k] = r[std::clamp(x - d, 0, w - 1) * c + k];
  }
}

// Rows of SVM training data.
struct Rows {
  int dim = 0;
  std::vector<float> x;
  std::vector<std::int8_t> y;
  void add(const AcfView& acf, int cx, int cy, int w, int h, std::int8_t label) {
    if (!inside(acf, cx, cy, w, h)) return;
    x.resize(x.size() + std::size_t(dim));
    acf_patch_features(acf, cx, cy, w, h, x.data() + x.size() - std::size_t(dim));
    y.push_back(label);
  }
  void append(const Rows& o) {
    x.insert(x.end(), o.x.begin(), o.x.end());
    y.insert(y.end(), o.y.begin(), o.y.end());
  }
  void append_row(const Rows& o, int k) {
    x.insert(x.end(), o.x.begin() + std::ptrdiff_t(k) * dim, o.x.begin() + std::ptrdiff_t(k + 1) * dim);
    y.push_back(o.y[std::size_t(k)]);
  }
  int n() const { return int(y.size()); }
};

// Luma of an RGB (or gray) image, for block matching.
std::vector<std::uint8_t> gray_of(ConstImageU8 in) {
  std::vector<std::uint8_t> g(std::size_t(in.width) * std::size_t(in.height));
  if (in.empty() || (in.channels != 1 && in.channels != 3)) return {};
  for (int y = 0; y < in.height; ++y) {
    const std::uint8_t* r = in.row(y);
    std::uint8_t* o = g.data() + std::size_t(y) * in.width;
    if (in.channels == 1)
      for (int x = 0; x < in.width; ++x) o[x] = r[x];
    else
      for (int x = 0; x < in.width; ++x) o[x] = std::uint8_t((r[3 * x] + 2 * r[3 * x + 1] + r[3 * x + 2] + 2) / 4);
  }
  return g;
}

// The disparity of the left window (x0, y0, w, h pixels) in the right image: the sum of absolute
// differences over every other row, for every integer disparity within `search` of `guess`, and a
// parabola through the best and its neighbours. False at the search range's end, off the image, or
// when the best is not clearly below every cost more than one pixel from it.
bool block_disparity(const std::vector<std::uint8_t>& L, const std::vector<std::uint8_t>& R, int W, int H, int x0,
                     int y0, int w, int h, double guess, int search, float distinct, double& out) {
  const int d0 = std::max(0, int(std::lround(guess)) - search), d1 = int(std::lround(guess)) + search;
  if (x0 < 0 || y0 < 0 || x0 + w > W || y0 + h > H || d1 <= d0 + 2) return false;
  std::vector<std::int64_t> cost;
  for (int d = d0; d <= d1; ++d) {
    if (x0 - d < 0) break;
    std::int64_t c = 0;
    for (int y = y0; y < y0 + h; y += 2) {
      const std::uint8_t* l = L.data() + std::size_t(y) * W + x0;
      const std::uint8_t* r = R.data() + std::size_t(y) * W + x0 - d;
      int row = 0;
      for (int x = 0; x < w; ++x) row += std::abs(int(l[x]) - int(r[x]));
      c += row;
    }
    cost.push_back(c);
  }
  const int n = int(cost.size());
  if (n < 3) return false;
  const int b = int(std::min_element(cost.begin(), cost.end()) - cost.begin());
  if (b == 0 || b == n - 1) return false;
  std::int64_t other = INT64_MAX;
  for (int k = 0; k < n; ++k)
    if (std::abs(k - b) > 1) other = std::min(other, cost[std::size_t(k)]);
  if (other != INT64_MAX && double(cost[std::size_t(b)]) > double(distinct) * double(other)) return false;
  const double cm = double(cost[std::size_t(b - 1)]), c0 = double(cost[std::size_t(b)]), cp = double(cost[std::size_t(b + 1)]);
  const double den = cm - 2 * c0 + cp;
  const double off = den > 0 ? std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5) : 0.0;
  out = double(d0 + b) + off;
  return true;
}

struct Observation {
  int frame, camera;  // camera 0 left, 1 right
  double u, v;
};


}  // namespace

PatchMiner::PatchMiner(const StereoCalib& calib, const MiningConfig& cfg)
    : calib_(calib), cfg_(cfg), cam_(left_camera(calib)), acf_(calib.width, calib.height) {}

bool PatchMiner::project(const MiningFrame& f, int camera, const Eigen::Vector3d& X, double& u, double& v) const {
  Eigen::Vector3d p = cam_.T_camera_vehicle * (f.T_place_vehicle.inverse() * X);
  if (camera == 1) p.x() -= calib_.baseline;
  if (p.z() < 0.1) return false;
  u = calib_.fx * p.x() / p.z() + calib_.cx;
  v = calib_.fy * p.y() / p.z() + calib_.cy;
  return true;
}

std::vector<PatchLandmark> PatchMiner::mine(ConstImageU8 rgb, ConstImageU8 rgb_right, bool rgb_order,
                                            const MiningFrame* frames, int n_frames, int place, const AcfView* elsewhere,
                                            int n_elsewhere, std::uint64_t seed, MiningStats* stats_out) {
  MiningStats st;
  std::vector<PatchLandmark> bank;
  const MiningFrame& f0 = frames[place];
  if (f0.left.empty() || f0.right.empty()) return bank;
  const std::vector<std::uint8_t> gl = gray_of(rgb), gr = gray_of(rgb_right);
  if (gl.empty() || gr.size() != gl.size()) return bank;
  // The synthetic variants of the place's image.
  const std::size_t acf_bytes = AcfExtractor::output_bytes(calib_.width, calib_.height);
  std::vector<std::vector<std::uint8_t>> variant_acf(4, std::vector<std::uint8_t>(acf_bytes));
  std::vector<AcfView> variants;
  {
    std::vector<std::uint8_t> img;
    for (int k = 0; k < 4; ++k) {
      if (k == 0) scaled(rgb, cfg_.darker, img);
      if (k == 1) scaled(rgb, cfg_.lighter, img);
      if (k == 2) box_blurred(rgb, cfg_.blur_radius, img);
      if (k == 3) shifted(rgb, cfg_.shift_px, img);
      const ConstImageU8 v{img.data(), rgb.width, rgb.height, rgb.channels, std::ptrdiff_t(rgb.width) * rgb.channels};
      const AcfView a = acf_.compute(v, rgb_order, variant_acf[std::size_t(k)].data());
      if (!a.empty()) variants.push_back(a);
    }
  }
  // Which frames are near (I1) and around (I2) the place.
  std::vector<int> near, around;
  for (int j = 0; j < n_frames; ++j) {
    if (j == place || frames[j].left.empty()) continue;
    const double d = frames[j].T_place_vehicle.translation().norm();
    if (d <= cfg_.near_m) near.push_back(j);
    else if (d <= cfg_.alias_m) around.push_back(j);
  }
  SplitMix64 rng(seed);
  struct Survivor {
    PatchLandmark lm;
    int correct = 0;
    float margin = 0;
  };
  std::vector<Survivor> survivors;
  for (const PatchSize& size : cfg_.sizes) {
    const int w = size.cells_w, h = size.cells_h, dim = w * h * kAcfChannels;
    if (w * h > kPatchMaxCells || w > f0.left.cells_w || h > f0.left.cells_h) continue;
    // The negatives' pool: random windows of the place's image and of frames elsewhere.
    std::vector<Window> pool_windows;  // of the place image (so a seed can skip those it overlaps)
    Rows pool_place, pool_else;
    pool_place.dim = pool_else.dim = dim;
    for (int k = 0; k < cfg_.negatives; ++k) {
      const bool here = n_elsewhere == 0 || k % 2 == 0;
      const AcfView& a = here ? f0.left : elsewhere[rng.below(n_elsewhere)];
      const int cx = rng.below(std::max(1, a.cells_w - w + 1)), cy = rng.below(std::max(1, a.cells_h - h + 1));
      if (here) {
        pool_windows.push_back({cx, cy, w, h});
        pool_place.add(a, cx, cy, w, h, -1);
      } else {
        pool_else.add(a, cx, cy, w, h, -1);
      }
    }
    const std::vector<Window> seeds = seed_windows(f0.left, size, cfg_);
    st.seeds += int(seeds.size());
    for (const Window& s : seeds) {
      // 1. The seed detector.
      Rows rows;
      rows.dim = dim;
      rows.add(f0.left, s.cx, s.cy, w, h, +1);
      for (const AcfView& v : variants) rows.add(v, s.cx, s.cy, w, h, +1);
      const int positives = rows.n();
      // The seed needs only to be good enough to be found again nearby: a share of the pool.
      const int seed_half = std::max(1, cfg_.seed_negatives / 2);
      for (int k = 0; k < std::min(seed_half, pool_place.n()); ++k)
        if (overlap(pool_windows[std::size_t(k)], s) < 0.1f) rows.append_row(pool_place, k);
      for (int k = 0; k < std::min(seed_half, pool_else.n()); ++k) rows.append_row(pool_else, k);
      SvmConfig svm = cfg_.svm;
      svm.seed = seed ^ (std::uint64_t(s.cx) << 32) ^ (std::uint64_t(s.cy) << 16) ^ std::uint64_t(w);
      LinearSvm model = train_linear_svm(rows.x.data(), rows.y.data(), rows.n(), dim, svm);
      if (model.w.empty() || positives == 0) continue;
      PatchDetector det = quantise_detector(model, w, h);
      const double u0 = kAcfCell * s.cx + det.width_px() / 2.0 - 0.5, v0 = kAcfCell * s.cy + det.height_px() / 2.0 - 0.5;
      // 2. Stereo, then the frames within near_m, with the detector's best estimate in each.
      Eigen::Vector3d X;
      std::vector<Observation> obs;
      const auto observe = [&](const PatchDetector& d, bool& ok) {
        ok = false;
        obs.clear();
        obs.push_back({place, 0, u0, v0});
        const PatchHit r = detect_patch(f0.right, d, s.cx - cfg_.stereo_search_cells, s.cy - 1, s.cx, s.cy + 1);
        if (!r.found) return;
        double disparity = u0 - r.u;
        if (!block_disparity(gl, gr, rgb.width, rgb.height, kAcfCell * s.cx, kAcfCell * s.cy, d.width_px(), d.height_px(),
                             disparity, cfg_.block_search_px, cfg_.block_distinct, disparity) ||
            disparity < 0.5)
          return;
        obs.push_back({place, 1, u0 - disparity, v0});
        // Stereo point, in the place's vehicle frame.
        const StereoGeometry g{calib_.fx, calib_.fy, calib_.cx, calib_.cy, calib_.baseline};
        X = calib_.T_vehicle_camera * triangulate(g, u0, v0, disparity);
        const double range = X.norm();
        if (range < cfg_.min_range_m || range > cfg_.max_range_m) return;
        for (int j : near)
          for (int c = 0; c < 2; ++c) {
            double u, v;
            if (!project(frames[j], c, X, u, v)) continue;
            const int px = patch_cell_for_centre(u, w), py = patch_cell_for_centre(v, h);
            const PatchHit hit = detect_patch(c ? frames[j].right : frames[j].left, d, px - cfg_.track_cells,
                                              py - cfg_.track_cells, px + cfg_.track_cells, py + cfg_.track_cells);
            if (hit.found) obs.push_back({j, c, hit.u, hit.v});
          }
        if (int(obs.size()) < cfg_.min_observations) return;
        // Does the detector fire where the stereo point projects? (The right camera of the place is
        // checked against the ACF detection too, which the block matching refined.)
        double sq = 0, worst = 0;
        int m = 0;
        for (const Observation& o : obs) {
          double u, v;
          if (!project(frames[o.frame], o.camera, X, u, v)) return;
          const double e = std::hypot(u - o.u, v - o.v);
          sq += e * e;
          worst = std::max(worst, e);
          ++m;
        }
        const double rms = std::sqrt(sq / std::max(1, m));
        ok = rms <= cfg_.max_rms_px && worst <= cfg_.max_residual_px;
      };
      bool ok;
      observe(det, ok);
      if (obs.size() >= 2) ++st.stereo;
      if (!ok) continue;
      ++st.consistent;
      // 3. Retrain on every observation, with the windows beside each as hard negatives.
      Rows re;
      re.dim = dim;
      for (const AcfView& v : variants) re.add(v, s.cx, s.cy, w, h, +1);
      Rows hard;
      hard.dim = dim;
      for (const Observation& o : obs) {
        const MiningFrame& f = frames[o.frame];
        const AcfView& a = o.camera ? f.right : f.left;
        const int px = patch_cell_for_centre(o.u, w), py = patch_cell_for_centre(o.v, h);
        re.add(a, px, py, w, h, +1);
        const int k = cfg_.hard_negative_offset;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
            if (dx || dy) hard.add(a, px + k * dx, py + k * dy, w, h, -1);
      }
      re.append(hard);
      for (int k = 0; k < pool_place.n(); ++k)
        if (overlap(pool_windows[std::size_t(k)], s) < 0.1f) re.append_row(pool_place, k);
      re.append(pool_else);
      model = train_linear_svm(re.x.data(), re.y.data(), re.n(), dim, svm);
      if (model.w.empty()) continue;
      det = quantise_detector(model, w, h);
      observe(det, ok);
      if (!ok) continue;
      ++st.retrained;
      // 4. Aliasing in the frames within alias_m.
      bool aliased = false;
      int correct = 0;
      float margin = 1e30f;
      for (int j : around) {
        double u, v;
        if (!project(frames[j], 0, X, u, v)) continue;
        const int px = patch_cell_for_centre(u, w), py = patch_cell_for_centre(v, h);
        if (!inside(frames[j].left, px, py, w, h)) continue;
        const int r = cfg_.alias_cells, tol = cfg_.alias_tolerance_cells;
        const PatchHit hit = detect_patch(frames[j].left, det, px - r, py - r, px + r, py + r, tol + 1);
        if (!hit.found || hit.score <= cfg_.alias_threshold) continue;
        if (std::abs(hit.cx - px) > tol || std::abs(hit.cy - py) > tol || hit.second > cfg_.alias_threshold) {
          aliased = true;
          break;
        }
        ++correct;
        margin = std::min(margin, hit.score - std::max(hit.second, cfg_.alias_threshold));
      }
      if (aliased) continue;
      ++st.unaliased;
      Survivor sv;
      sv.lm.X = Eigen::Vector4f(float(X.x()), float(X.y()), float(X.z()), 1.f);
      sv.lm.detector = det;
      sv.correct = correct;
      sv.margin = correct ? margin : 0.f;
      survivors.push_back(sv);
    }
  }
  std::stable_sort(survivors.begin(), survivors.end(), [](const Survivor& a, const Survivor& b) {
    return a.correct != b.correct ? a.correct > b.correct : a.margin > b.margin;
  });
  for (const Survivor& s : survivors) {
    if (int(bank.size()) >= cfg_.max_detectors) break;
    bank.push_back(s.lm);
  }
  st.kept = int(bank.size());
  if (stats_out) *stats_out += st;
  return bank;
}

}  // namespace dub4
