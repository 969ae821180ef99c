#include "core/patch/linear_svm.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/core/hal/intrin.hpp>

#include "core/common/splitmix64.h"

namespace dub4 {

float LinearSvm::score(const float* x) const {
  double s = bias;
  for (std::size_t i = 0; i < w.size(); ++i) s += double(w[i]) * double(x[i]);
  return float(s);
}

namespace {

#if CV_SIMD
// The lanes of v summed in one order on every ISA: halves added pairwise, (l0 + l2) + (l1 + l3) for
// four lanes, which is SSE2's v_reduce_sum; NEON's adds neighbours first, so v_reduce_sum itself would
// round differently on aarch64 (docs/ECU.md).
float reduce_sum_fixed_order(const cv::v_float32& v) {
  constexpr int L = cv::v_float32::nlanes;
  alignas(64) float lanes[L];
  cv::v_store_aligned(lanes, v);
  for (int half = L / 2; half >= 1; half /= 2)
    for (int i = 0; i < half; ++i) lanes[i] = lanes[i] + lanes[i + half];
  return lanes[0];
}
#endif

// sum a[j] * b[j], in float with universal intrinsics (a fixed summation order: deterministic, and
// the same on x86-64 and aarch64: products and sums are rounded separately, never fused, as v_fma
// would be on NEON).
float dot(const float* a, const float* b, std::size_t n) {
  std::size_t j = 0;
  float s = 0;
#if CV_SIMD
  constexpr std::size_t L = std::size_t(cv::v_float32::nlanes);
  cv::v_float32 acc0 = cv::vx_setzero_f32(), acc1 = cv::vx_setzero_f32();
  for (; j + 2 * L <= n; j += 2 * L) {
    acc0 = acc0 + cv::vx_load(a + j) * cv::vx_load(b + j);
    acc1 = acc1 + cv::vx_load(a + j + L) * cv::vx_load(b + j + L);
  }
  s = reduce_sum_fixed_order(acc0 + acc1);
#endif
  for (; j < n; ++j) s += a[j] * b[j];
  return s;
}

// w += step * x (multiply, then add: unfused on every ISA).
void axpy(float step, const float* x, float* w, std::size_t n) {
  std::size_t j = 0;
#if CV_SIMD
  constexpr std::size_t L = std::size_t(cv::v_float32::nlanes);
  const cv::v_float32 k = cv::vx_setall_f32(step);
  for (; j + L <= n; j += L) cv::v_store(w + j, cv::vx_load(w + j) + k * cv::vx_load(x + j));
#endif
  for (; j < n; ++j) w[j] += step * x[j];
}

}  // namespace

// Dual coordinate descent for the L2-regularised, L2-loss (squared hinge) SVM (Hsieh et al. 2008,
// algorithm 1 with the shrinking of their section 3.2, as LIBLINEAR's solver 1 does):
//   min_alpha  1/2 alpha^T (Q + D) alpha - e^T alpha,  alpha >= 0,
//   Q_ij = y_i y_j x_i . x_j,  D_ii = 1 / (2 C_i),
// with w = sum_i alpha_i y_i x_i kept up to date. x_i carries the constant bias feature as its last
// component, so the bias is regularised like any weight (as in LIBLINEAR with -B). A sample at
// alpha = 0 whose gradient exceeds the last epoch's largest projected gradient is set aside (shrunk);
// when the active set has converged, every sample is checked once more before stopping.
LinearSvm train_linear_svm(const float* x, const std::int8_t* y, int n, int dim, const SvmConfig& cfg) {
  LinearSvm out;
  if (x == nullptr || y == nullptr || n <= 0 || dim <= 0) return out;
  int n_pos = 0, n_neg = 0;
  for (int i = 0; i < n; ++i) {
    if (y[i] == 1) ++n_pos;
    else if (y[i] == -1) ++n_neg;
    else return out;  // labels must be +1 or -1
  }
  if (n_pos == 0 || n_neg == 0 || !(cfg.C > 0) || cfg.positive_weight < 0) return out;

  const double c_neg = cfg.C;
  const double c_pos = cfg.C * (cfg.positive_weight > 0 ? cfg.positive_weight : double(n_neg) / n_pos);
  const float bf = float(cfg.bias_feature);
  const std::size_t d = std::size_t(dim);

  const std::size_t nn = std::size_t(n);
  std::vector<float> w(d, 0.f);
  float wb = 0;  // the bias feature's weight
  std::vector<double> alpha(nn, 0.0), qd(nn, 0.0);
  std::vector<int> active(nn, 0);
  std::iota(active.begin(), active.end(), 0);
  for (int i = 0; i < n; ++i) {
    const float* xi = x + std::size_t(i) * d;
    qd[std::size_t(i)] = double(dot(xi, xi, d)) + double(bf) * bf + 0.5 / (y[i] > 0 ? c_pos : c_neg);
  }

  SplitMix64 rng(cfg.seed);
  int epoch = 0;
  std::size_t n_active = nn;
  double pg_max_old = HUGE_VAL;
  while (epoch < std::max(cfg.max_epochs, 1)) {
    ++epoch;
    for (std::size_t i = 0; i + 1 < n_active; ++i)
      std::swap(active[i], active[i + std::size_t(rng.below(int(n_active - i)))]);
    double pg_max = -HUGE_VAL, pg_min = HUGE_VAL;
    for (std::size_t s = 0; s < n_active; ++s) {
      const std::size_t i = std::size_t(active[s]);
      const float* xi = x + i * d;
      const double yi = y[i] > 0 ? 1.0 : -1.0;
      const double dii = 0.5 / (yi > 0 ? c_pos : c_neg);
      const double wx = double(dot(w.data(), xi, d)) + double(wb) * bf;
      const double g = yi * wx - 1.0 + dii * alpha[i];
      double pg = g;
      if (alpha[i] == 0.0) {
        if (g > pg_max_old) {  // shrink: it stays at 0 for now
          std::swap(active[s], active[--n_active]);
          --s;
          continue;
        }
        pg = std::min(g, 0.0);
      }
      pg_max = std::max(pg_max, pg);
      pg_min = std::min(pg_min, pg);
      if (std::fabs(pg) > 1e-12) {
        const double a_old = alpha[i];
        alpha[i] = std::max(a_old - g / qd[i], 0.0);
        const float step = float((alpha[i] - a_old) * yi);
        axpy(step, xi, w.data(), d);
        wb += step * bf;
      }
    }
    if (pg_max - pg_min < cfg.tolerance) {
      if (n_active == nn) break;
      n_active = nn;  // converged on the active set: check every sample once more
      pg_max_old = HUGE_VAL;
      continue;
    }
    pg_max_old = pg_max > 0 ? pg_max : HUGE_VAL;
  }

  out.w = std::move(w);
  out.bias = wb * bf;
  out.epochs = epoch;
  return out;
}

}  // namespace dub4
