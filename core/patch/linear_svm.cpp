#include "core/patch/linear_svm.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/common/splitmix64.h"

namespace dub4 {

float LinearSvm::score(const float* x) const {
  double s = bias;
  for (std::size_t i = 0; i < w.size(); ++i) s += double(w[i]) * double(x[i]);
  return float(s);
}

// Dual coordinate descent for the L2-regularised, L2-loss (squared hinge) SVM (Hsieh et al. 2008,
// algorithm 1; LIBLINEAR's solver 1 without shrinking):
//   min_alpha  1/2 alpha^T (Q + D) alpha - e^T alpha,  alpha >= 0,
//   Q_ij = y_i y_j x_i . x_j,  D_ii = 1 / (2 C_i),
// with w = sum_i alpha_i y_i x_i kept up to date. x_i carries the constant bias feature as its last
// component, so the bias is regularised like any weight (as in LIBLINEAR with -B).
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
  const double bf = cfg.bias_feature;
  const std::size_t d = std::size_t(dim);

  const std::size_t nn = std::size_t(n);
  std::vector<double> w(d + 1, 0.0), alpha(nn, 0.0), qd(nn, 0.0);
  std::vector<int> order(nn, 0);
  std::iota(order.begin(), order.end(), 0);
  for (int i = 0; i < n; ++i) {
    const float* xi = x + std::size_t(i) * d;
    double q = bf * bf;
    for (std::size_t j = 0; j < d; ++j) q += double(xi[j]) * double(xi[j]);
    qd[std::size_t(i)] = q + 0.5 / (y[i] > 0 ? c_pos : c_neg);
  }

  SplitMix64 rng(cfg.seed);
  int epoch = 0;
  while (epoch < std::max(cfg.max_epochs, 1)) {
    ++epoch;
    for (int i = 0; i < n - 1; ++i) std::swap(order[std::size_t(i)], order[std::size_t(i + rng.below(n - i))]);
    double pg_max = -HUGE_VAL, pg_min = HUGE_VAL;
    for (int s = 0; s < n; ++s) {
      const std::size_t i = std::size_t(order[std::size_t(s)]);
      const float* xi = x + i * d;
      const double yi = y[i] > 0 ? 1.0 : -1.0;
      const double dii = 0.5 / (yi > 0 ? c_pos : c_neg);
      double wx = w[d] * bf;
      for (std::size_t j = 0; j < d; ++j) wx += w[j] * double(xi[j]);
      const double g = yi * wx - 1.0 + dii * alpha[i];
      const double pg = alpha[i] == 0.0 ? std::min(g, 0.0) : g;  // no upper bound for the L2 loss
      pg_max = std::max(pg_max, pg);
      pg_min = std::min(pg_min, pg);
      if (std::fabs(pg) > 1e-12) {
        const double a_old = alpha[i];
        alpha[i] = std::max(a_old - g / qd[i], 0.0);
        const double step = (alpha[i] - a_old) * yi;
        for (std::size_t j = 0; j < d; ++j) w[j] += step * double(xi[j]);
        w[d] += step * bf;
      }
    }
    if (pg_max - pg_min < cfg.tolerance) break;
  }

  out.w.resize(d);
  for (std::size_t j = 0; j < d; ++j) out.w[j] = float(w[j]);
  out.bias = float(w[d] * bf);
  out.epochs = epoch;
  return out;
}

}  // namespace dub4
