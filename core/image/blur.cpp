#include "core/image/blur.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <array>

#include "core/image/grayscale.h"

namespace dub4 {
namespace {

template <int R>
constexpr std::array<std::uint16_t, 2 * R + 1> binomial_taps() {
  std::array<std::uint16_t, 2 * R + 1> w{};
  w[0] = 1;
  for (int n = 1; n <= 2 * R; ++n)  // Pascal's triangle, in place from the right
    for (int k = n; k > 0; --k) w[k] = std::uint16_t(w[k] + w[k - 1]);
  return w;
}

template <int R, bool Binomial>
struct Kernel {
  static constexpr int kTaps = 2 * R + 1;
  static constexpr std::array<std::uint16_t, kTaps> kWeights = [] {
    if constexpr (Binomial) return binomial_taps<R>();
    std::array<std::uint16_t, kTaps> w{};
    w.fill(1);
    return w;
  }();
  static constexpr std::uint32_t kNorm = Binomial ? (1u << (4 * R)) : std::uint32_t(kTaps * kTaps);

  // Every box, and binomials up to radius 2, sum within 16 bits: the cheaper horizontal pass.
  static constexpr bool kFits16 = kNorm * 255 <= 65535;

  static std::uint8_t finish(std::uint32_t sum) { return std::uint8_t((sum + kNorm / 2) / kNorm); }
};

#if CV_SIMD
// Rounded division by the odd tap count in float: exact, as sum / norm is never within 1 / (2 norm)
// of a half, far beyond float's error at these magnitudes.
template <typename K>
cv::v_uint16 finish_box(cv::v_uint32 lo, cv::v_uint32 hi) {
  const cv::v_float32 inv = cv::vx_setall_f32(1.0f / float(K::kNorm));
  const cv::v_int32 qlo = cv::v_round(cv::v_cvt_f32(cv::v_reinterpret_as_s32(lo)) * inv);
  const cv::v_int32 qhi = cv::v_round(cv::v_cvt_f32(cv::v_reinterpret_as_s32(hi)) * inv);
  return cv::v_pack_u(qlo, qhi);
}
#endif

// col[x] = sum_k w_k src(x, y - R + k), rows clamped to the image (replicated border).
template <typename K, int R>
void vertical_pass(ConstImageU8 src, int y, std::uint16_t* col) {
  std::array<const std::uint8_t*, K::kTaps> rows;
  for (int k = 0; k < K::kTaps; ++k) rows[k] = src.row(std::clamp(y - R + k, 0, src.height - 1));
  int x = 0;
#if CV_SIMD
  constexpr int kLanes = cv::v_uint8::nlanes;
  for (; x + kLanes <= src.width; x += kLanes) {
    cv::v_uint16 lo = cv::vx_setzero_u16(), hi = cv::vx_setzero_u16();
    for (int k = 0; k < K::kTaps; ++k) {
      cv::v_uint16 a, b;
      cv::v_expand(cv::vx_load(rows[k] + x), a, b);
      const cv::v_uint16 w = cv::vx_setall_u16(K::kWeights[k]);
      lo += cv::v_mul_wrap(a, w);  // operator* saturates, and costs a widening; sums never wrap
      hi += cv::v_mul_wrap(b, w);
    }
    cv::v_store(col + x, lo);
    cv::v_store(col + x + kLanes / 2, hi);
  }
#endif
  for (; x < src.width; ++x) {
    std::uint32_t s = 0;
    for (int k = 0; k < K::kTaps; ++k) s += K::kWeights[k] * rows[k][x];
    col[x] = std::uint16_t(s);
  }
}

#if CV_SIMD
// 8 (or 16 on AVX2) outputs from the padded column sums, each already rounded to 0 .. 255.
template <typename K, bool Binomial, int R>
cv::v_uint16 horizontal_block(const std::uint16_t* col) {
  if constexpr (K::kFits16) {
    cv::v_uint16 acc = cv::vx_setzero_u16();
    for (int k = 0; k < K::kTaps; ++k) acc += cv::v_mul_wrap(cv::vx_load(col + k), cv::vx_setall_u16(K::kWeights[k]));
    if constexpr (Binomial) return cv::v_shr<4 * R>(acc + cv::vx_setall_u16(K::kNorm / 2));
    cv::v_uint32 lo, hi;
    cv::v_expand(acc, lo, hi);
    return finish_box<K>(lo, hi);
  } else {
    cv::v_uint32 lo = cv::vx_setzero_u32(), hi = cv::vx_setzero_u32();
    for (int k = 0; k < K::kTaps; ++k) {
      cv::v_uint32 a, b;
      cv::v_mul_expand(cv::vx_load(col + k), cv::vx_setall_u16(K::kWeights[k]), a, b);
      lo += a;
      hi += b;
    }
    if constexpr (Binomial) return cv::v_rshr_pack<4 * R>(lo, hi);  // rounded division by 2^(4R)
    return finish_box<K>(lo, hi);
  }
}
#endif

// out[x] = finish(sum_k w_k col[x + k]); col is padded by R on both sides.
template <typename K, bool Binomial, int R>
void horizontal_pass(const std::uint16_t* col, int width, std::uint8_t* out) {
  int x = 0;
#if CV_SIMD
  constexpr int kLanes = cv::v_uint16::nlanes;
  for (; x + kLanes <= width; x += kLanes) cv::v_pack_store(out + x, horizontal_block<K, Binomial, R>(col + x));
#endif
  for (; x < width; ++x) {
    std::uint32_t s = 0;
    for (int k = 0; k < K::kTaps; ++k) s += std::uint32_t(K::kWeights[k]) * col[x + k];
    out[x] = K::finish(s);
  }
}

template <int R, bool Binomial>
void blur_with(ConstImageU8 src, ImageU8 dst, std::uint16_t* padded) {
  using K = Kernel<R, Binomial>;
  std::uint16_t* col = padded + R;
  for (int y = 0; y < src.height; ++y) {
    vertical_pass<K, R>(src, y, col);
    for (int i = 1; i <= R; ++i) {  // replicate the first and last column sums
      col[-i] = col[0];
      col[src.width - 1 + i] = col[src.width - 1];
    }
    horizontal_pass<K, Binomial, R>(padded, src.width, dst.row(y));
  }
}

template <bool Binomial>
void blur_radius(ConstImageU8 src, ImageU8 dst, int radius, std::uint16_t* padded) {
  switch (radius) {
    case 1: return blur_with<1, Binomial>(src, dst, padded);
    case 2: return blur_with<2, Binomial>(src, dst, padded);
    case 3: return blur_with<3, Binomial>(src, dst, padded);
    default: return blur_with<4, Binomial>(src, dst, padded);
  }
}

}  // namespace

bool blur(ConstImageU8 src, ImageU8 dst, const BlurConfig& cfg, std::span<std::uint16_t> scratch) {
  if (src.empty() || src.channels != 1 || dst.channels != 1 || dst.data == nullptr ||
      src.width != dst.width || src.height != dst.height)
    return false;
  if (cfg.radius < 0 || cfg.radius > kMaxBlurRadius) return false;
  if (cfg.radius == 0) return copy_gray(src, dst);
  if (scratch.size() < blur_scratch_size(src.width, cfg.radius)) return false;
  if (cfg.kernel == BlurKernel::binomial)
    blur_radius<true>(src, dst, cfg.radius, scratch.data());
  else
    blur_radius<false>(src, dst, cfg.radius, scratch.data());
  return true;
}

}  // namespace dub4
