#include "core/features/fast.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "core/features/keypoint_order.h"

namespace dub4 {
namespace {

constexpr int kCircle = 16, kArc = 9;
// Bresenham circle of radius 3, clockwise from the top; 0, 4, 8 and 12 are the compass points.
constexpr std::array<int, kCircle> kDx = {0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1};
constexpr std::array<int, kCircle> kDy = {-3, -3, -2, -1, 0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3};

using Offsets = std::array<std::ptrdiff_t, kCircle>;

Offsets circle_offsets(std::ptrdiff_t stride) {
  Offsets off;
  for (int i = 0; i < kCircle; ++i) off[i] = kDy[i] * stride + kDx[i];
  return off;
}

// max over 9-arcs of the arc's min of max(I - p, 0) and of max(p - I, 0), minus 1.
int score_at(const std::uint8_t* c, const Offsets& off) {
  std::array<int, kCircle> up, down;
  for (int i = 0; i < kCircle; ++i) {
    const int d = int(c[off[i]]) - int(*c);
    up[i] = std::max(d, 0);
    down[i] = std::max(-d, 0);
  }
  int best = 0;
  for (int start = 0; start < kCircle; ++start) {
    int mu = 255, md = 255;
    for (int j = 0; j < kArc; ++j) {
      mu = std::min(mu, up[(start + j) % kCircle]);
      md = std::min(md, down[(start + j) % kCircle]);
    }
    best = std::max({best, mu, md});
  }
  return best - 1;
}

#if CV_SIMD
constexpr int kLanes = cv::v_uint8::nlanes;

// Lane-wise max over the 16 starting points of the min of 9 circular neighbours, built by doubling
// (min of 2, of 4, of 8, then one more): 64 min and 16 max instead of 16 x 8 min.
cv::v_uint8 best_arc_min(const cv::v_uint8 (&d)[kCircle]) {
  cv::v_uint8 m2[kCircle], m4[kCircle];
  for (int i = 0; i < kCircle; ++i) m2[i] = cv::v_min(d[i], d[(i + 1) % kCircle]);
  for (int i = 0; i < kCircle; ++i) m4[i] = cv::v_min(m2[i], m2[(i + 2) % kCircle]);
  cv::v_uint8 best = cv::vx_setzero_u8();
  for (int i = 0; i < kCircle; ++i)
    best = cv::v_max(best, cv::v_min(cv::v_min(m4[i], m4[(i + 4) % kCircle]), d[(i + 8) % kCircle]));
  return best;
}

// Scores kLanes pixels starting at c into s (0: no corner at t). The high-speed test first: any
// 9-arc holds two neighbouring compass points, both beyond p +- t; most blocks fail it for all lanes.
void score_block(const std::uint8_t* c, const Offsets& off, cv::v_uint8 t, std::uint8_t* s) {
  const cv::v_uint8 zero = cv::vx_setzero_u8();
  const cv::v_uint8 p = cv::vx_load(c);
  const cv::v_uint8 hi = p + t, lo = p - t;  // saturating: nothing is beyond 255 or below 0
  const cv::v_uint8 n = cv::vx_load(c + off[0]), e = cv::vx_load(c + off[4]);
  const cv::v_uint8 so = cv::vx_load(c + off[8]), w = cv::vx_load(c + off[12]);
  const cv::v_uint8 bn = n > hi, be = e > hi, bs = so > hi, bw = w > hi;
  const cv::v_uint8 dn = n < lo, de = e < lo, ds = so < lo, dw = w < lo;
  const cv::v_uint8 maybe = (bn & be) | (be & bs) | (bs & bw) | (bw & bn) |
                            (dn & de) | (de & ds) | (ds & dw) | (dw & dn);
  if (!cv::v_check_any(maybe)) {
    cv::v_store(s, zero);
    return;
  }
  cv::v_uint8 up[kCircle], down[kCircle];
  for (int i = 0; i < kCircle; ++i) {
    const cv::v_uint8 v = cv::vx_load(c + off[i]);
    up[i] = v - p;  // saturating differences: one of each pair is 0
    down[i] = p - v;
  }
  const cv::v_uint8 best = cv::v_max(best_arc_min(up), best_arc_min(down));
  cv::v_store(s, cv::v_select(best > t, best - cv::vx_setall_u8(1), zero));
}
#endif

void score_row(const std::uint8_t* row, const Offsets& off, int x0, int x1, int t, std::uint8_t* s) {
  int x = x0;
#if CV_SIMD
  if (x1 - x0 >= kLanes) {
    const cv::v_uint8 tv = cv::vx_setall_u8(std::uint8_t(t));
    for (; x + kLanes <= x1; x += kLanes) score_block(row + x, off, tv, s + x);
    // The ragged end: one more block ending at x1, rescoring a few pixels to the same values.
    if (x < x1) score_block(row + x1 - kLanes, off, tv, s + x1 - kLanes);
    return;
  }
#endif
  for (; x < x1; ++x) {
    const int score = score_at(row + x, off);
    s[x] = score >= t ? std::uint8_t(score) : 0;
  }
}

bool raster_before(const Keypoint& a, const Keypoint& b) { return a.y != b.y ? a.y < b.y : a.x < b.x; }

// Fills `out`; once full, it becomes a heap with the weakest keypoint on top, which a stronger
// newcomer replaces. Corners arrive in raster order, so an equal score never displaces.
class StrongestKeeper {
 public:
  explicit StrongestKeeper(IVector<Keypoint>& out) : out_(out) { out_.clear(); }

  void offer(int x, int y, std::uint8_t score) {
    ++found_;
    const Keypoint k{float(x), float(y), float(score)};
    if (out_.push_back(k) || out_.capacity() == 0) return;
    if (!heap_) {
      std::make_heap(out_.begin(), out_.end(), stronger_keypoint);
      heap_ = true;
    }
    if (!stronger_keypoint(k, out_[0])) return;
    std::pop_heap(out_.begin(), out_.end(), stronger_keypoint);
    out_[out_.size() - 1] = k;
    std::push_heap(out_.begin(), out_.end(), stronger_keypoint);
  }

  std::size_t finish() {
    if (heap_) std::sort(out_.begin(), out_.end(), raster_before);
    return found_;
  }

 private:
  IVector<Keypoint>& out_;
  std::size_t found_ = 0;
  bool heap_ = false;
};

// Where the corners of a score row go: to the keeper, or (counting pass of the adaptive detector)
// into a histogram of their scores. Corners below `t` are skipped (the map may hold lower ones).
struct CornerSink {
  StrongestKeeper* keep = nullptr;
  std::uint32_t* histogram = nullptr;
  int t = 1;
  void offer(int x, int y, std::uint8_t score) const {
    if (score < t) return;
    if (histogram) ++histogram[score];
    else keep->offer(x, y, score);
  }
};

void emit_lanes(unsigned bits, int x, int y, const std::uint8_t* mid, const CornerSink& sink) {
  while (bits != 0) {
    const int i = std::countr_zero(bits);
    sink.offer(x + i, y, mid[x + i]);
    bits &= bits - 1;
  }
}

bool is_local_max(const std::uint8_t* a, const std::uint8_t* m, const std::uint8_t* b, int x) {
  const std::uint8_t c = m[x];
  return c > m[x - 1] && c >= m[x + 1] && c > a[x - 1] && c > a[x] && c > a[x + 1] && c >= b[x - 1] &&
         c >= b[x] && c >= b[x + 1];
}

// Emits the corners of score row y (rows above and below are a and b); all of them without NMS.
void select_row(const std::uint8_t* a, const std::uint8_t* m, const std::uint8_t* b, int x0, int x1,
                int y, bool nonmax, const CornerSink& sink) {
  int x = x0;
#if CV_SIMD
  const cv::v_uint8 zero = cv::vx_setzero_u8();
  for (; x + kLanes <= x1; x += kLanes) {
    const cv::v_uint8 c = cv::vx_load(m + x);
    cv::v_uint8 mask = c > zero;
    if (!cv::v_check_any(mask)) continue;
    if (nonmax) {
      mask = (c > cv::vx_load(m + x - 1)) & (c >= cv::vx_load(m + x + 1)) & (c > cv::vx_load(a + x - 1)) &
             (c > cv::vx_load(a + x)) & (c > cv::vx_load(a + x + 1)) & (c >= cv::vx_load(b + x - 1)) &
             (c >= cv::vx_load(b + x)) & (c >= cv::vx_load(b + x + 1));
    }
    emit_lanes(unsigned(cv::v_signmask(mask)), x, y, m, sink);
  }
#endif
  for (; x < x1; ++x)
    if (m[x] > 0 && (!nonmax || is_local_max(a, m, b, x))) sink.offer(x, y, m[x]);
}

}  // namespace

int fast_corner_score(ConstImageU8 img, int x, int y) {
  return score_at(&img.at(x, y), circle_offsets(img.stride));
}

std::size_t detect_fast(ConstImageU8 img, const FastConfig& cfg, ImageU8 score, IVector<Keypoint>& out) {
  StrongestKeeper keep(out);
  if (img.empty() || img.channels != 1 || score.data == nullptr || score.width != img.width ||
      score.height != img.height || score.channels != 1)
    return 0;
  const int t = std::clamp(cfg.threshold, 1, 254);
  const int border = std::max(cfg.border, 3);
  const int x0 = border, x1 = img.width - border, y0 = border, y1 = img.height - border;
  if (x1 <= x0 || y1 <= y0) return 0;

  // The suppression reads one pixel around the tested region: keep that ring at zero.
  std::memset(score.row(y0 - 1) + x0 - 1, 0, std::size_t(x1 - x0 + 2));
  std::memset(score.row(y1) + x0 - 1, 0, std::size_t(x1 - x0 + 2));
  const Offsets off = circle_offsets(img.stride);
  const auto score_image = [&](int threshold) {
    for (int y = y0; y < y1; ++y) {
      std::uint8_t* s = score.row(y);
      s[x0 - 1] = s[x1] = 0;
      score_row(img.row(y), off, x0, x1, threshold, s);
    }
  };
  const auto select = [&](const CornerSink& sink) {
    for (int y = y0; y < y1; ++y) select_row(score.row(y - 1), score.row(y), score.row(y + 1), x0, x1, y, cfg.nonmax, sink);
  };
  score_image(t);
  int t_used = t;
  if (cfg.adaptive) {
    // The score of the reference_rank-th strongest corner (0 if there are fewer), from a histogram
    // of the corners in the score map.
    std::uint32_t hist[256];
    const auto reference_score = [&](int scored_at) {
      std::fill(std::begin(hist), std::end(hist), 0u);
      select(CornerSink{nullptr, hist, scored_at});
      std::uint32_t n = 0;
      for (int s = 255; s >= scored_at; --s)
        if ((n += hist[s]) >= std::uint32_t(std::max(cfg.reference_rank, 1))) return s;
      return 0;
    };
    const int t_min = std::clamp(cfg.min_threshold, 1, t);
    const auto wanted = [&](int ref) {
      return std::clamp(int(std::lround(double(cfg.reference_ratio) * ref)), t_min, t);
    };
    // Scores are exact at or above the threshold scored at, so a reference found at `t` stands;
    // otherwise the image is scored again at the floor.
    const int ref = reference_score(t);
    t_used = wanted(ref);
    if (t_used < t && t_min < t) {
      score_image(t_min);
      t_used = wanted(reference_score(t_min));
    }
  }
  select(CornerSink{&keep, nullptr, t_used});
  return keep.finish();
}

}  // namespace dub4
