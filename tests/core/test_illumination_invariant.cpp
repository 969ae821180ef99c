// The illumination-invariant image (eq. 2.45): intensity and Planckian colour temperature cancel.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/image/illumination_invariant.h"

namespace dub4 {
namespace {

constexpr int kW = 64, kH = 16;
constexpr std::array<double, 3> kWavelengthM = {620e-9, 540e-9, 470e-9};  // channels R, G, B

InvariantConfig matched_config() {
  InvariantConfig cfg;
  cfg.alpha = invariance_alpha_from_wavelengths(470, 540, 620);
  return cfg;
}

std::vector<float> invariant(const std::vector<std::uint8_t>& rgb, const InvariantConfig& cfg) {
  std::vector<float> out(kW * kH);
  illumination_invariant(make_view(rgb.data(), kW, kH, 3), make_view(out.data(), kW, kH), cfg);
  return out;
}

float max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  float worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

// Wien's approximation of a black body: E(lambda) = lambda^-5 exp(-c2 / (lambda T)).
double wien(double lambda_m, double temperature_k) {
  const double c2 = 1.4388e-2;  // m K, h c / k_B
  return std::pow(lambda_m, -5) * std::exp(-c2 / (lambda_m * temperature_k));
}

// Surfaces with random reflectance seen under a black body of `temperature_k`, exposed so the
// brightest channel reaches 250: float radiance well inside 8 bits, then rounded.
std::vector<std::uint8_t> render_scene(double temperature_k, unsigned seed) {
  std::array<double, 3> e;
  for (int c = 0; c < 3; ++c) e[c] = wien(kWavelengthM[c], temperature_k);
  const double gain = 250.0 / *std::max_element(e.begin(), e.end());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> reflectance(0.5, 1.0);
  std::vector<std::uint8_t> rgb(kW * kH * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = std::uint8_t(std::lround(gain * reflectance(rng) * e[i % 3]));
  return rgb;
}

TEST(IlluminationInvariant, ComputesEquation245PerPixel) {
  std::vector<std::uint8_t> rgb(kW * kH * 3);
  rgb[0] = 100;  // R, the longest wavelength
  rgb[1] = 50;   // G
  rgb[2] = 200;  // B, the shortest
  const InvariantConfig cfg = matched_config();
  const double a = cfg.alpha, f = cfg.floor;
  const double want = std::log(50 + f) - a * std::log(200 + f) - (1 - a) * std::log(100 + f);
  EXPECT_NEAR(invariant(rgb, cfg)[0], want, 1e-5);
}

TEST(IlluminationInvariant, CommonScaleOfAPixelCancels) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> value(40, 120);
  std::vector<std::uint8_t> dim(kW * kH * 3), bright(dim.size()), greener(dim.size());
  for (std::size_t i = 0; i < dim.size(); ++i) {
    dim[i] = std::uint8_t(value(rng));
    bright[i] = std::uint8_t(2 * dim[i]);
    greener[i] = i % 3 == 1 ? bright[i] : dim[i];
  }
  const InvariantConfig cfg = matched_config();
  const auto base = invariant(dim, cfg);
  EXPECT_LT(max_abs_difference(base, invariant(bright, cfg)), 0.01f);
  // Not a constant: doubling green alone moves it by about log 2.
  EXPECT_GT(max_abs_difference(base, invariant(greener, cfg)), 0.6f);
}

TEST(IlluminationInvariant, PlanckianColourTemperatureCancels) {
  const auto warm = render_scene(5000, 11), cold = render_scene(10000, 11);
  int largest_raw_change = 0;
  for (std::size_t i = 0; i < warm.size(); ++i) largest_raw_change = std::max(largest_raw_change, std::abs(warm[i] - cold[i]));
  EXPECT_GT(largest_raw_change, 80);  // the raw image changes a lot

  EXPECT_LT(max_abs_difference(invariant(warm, matched_config()), invariant(cold, matched_config())), 0.02f);
  // With an alpha that does not fit the wavelengths, the temperature shows through.
  InvariantConfig wrong = matched_config();
  wrong.alpha = 0.2;
  EXPECT_GT(max_abs_difference(invariant(warm, wrong), invariant(cold, wrong)), 0.1f);
}

}  // namespace
}  // namespace dub4
