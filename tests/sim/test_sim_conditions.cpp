// Every preset renders with the image statistics its weather and light should give.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <map>

#include "sim_test_util.h"

using namespace dub4::sim;

namespace {

struct Stats {
  double mean = 0, contrast = 0, bottom_mean = 0, exposure = 0, foliage_rg = 0, shadow_fraction = 0;
};

Stats measure(const std::string& cond, int frame) {
  const auto f = simtest::render_one(cond, frame, 3);
  const auto calib = default_rig_calib();
  const int W = calib.width, H = calib.height;
  const World& w = simtest::default_world();
  double sum = 0, sum2 = 0, bottom = 0, fr = 0, fg = 0, shadow = 0;
  int nb = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      const std::uint8_t* p = &f.left[i * 3];
      const double g = (p[0] + p[1] + p[2]) / 3.0;
      sum += g;
      sum2 += g * g;
      if (y > H * 3 / 4) bottom += g, ++nb;
      const std::uint32_t t = f.debug.triangle[i];
      if (t != kNoTriangle && w.triangles[t].material == Material::Foliage) fr += p[0], fg += p[1];
      shadow += f.debug.sun_visibility[i] < 0.5f;
    }
  Stats s;
  const double n = double(W) * H;
  s.mean = sum / n;
  s.contrast = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  s.bottom_mean = bottom / nb;
  s.exposure = f.exposure;
  s.foliage_rg = fg > 0 ? fr / fg : 0;
  s.shadow_fraction = shadow / n;
  return s;
}

const std::map<std::string, Stats>& all_stats() {
  static const std::map<std::string, Stats> m = [] {
    std::map<std::string, Stats> r;
    for (const auto& c : conditions()) r[c.name] = measure(c.name, 120);
    return r;
  }();
  return m;
}

}  // namespace

TEST(SimConditions, EveryPresetRendersSomethingSane) {
  for (const auto& [name, s] : all_stats()) {
    EXPECT_TRUE(std::isfinite(s.mean)) << name;
    EXPECT_GT(s.mean, 2) << name << ": black image";
    EXPECT_LT(s.mean, 200) << name << ": washed out";
    EXPECT_GT(s.contrast, 3) << name << ": flat image";
  }
}

TEST(SimConditions, NightIsFarDarkerThanDay) {
  const auto& s = all_stats();
  EXPECT_LT(s.at("night").mean, 0.35 * s.at("overcast").mean);
  EXPECT_GT(s.at("night").exposure, 100 * s.at("overcast").exposure);  // the camera is at its limit
}

TEST(SimConditions, DuskNeedsFarLongerExposureThanDay) {
  const auto& s = all_stats();
  EXPECT_GT(s.at("dusk").exposure, 50 * s.at("overcast").exposure);
  EXPECT_LT(s.at("dusk").exposure, s.at("night").exposure * 1.0001);
}

TEST(SimConditions, FogAndRainLowerContrast) {
  const auto& s = all_stats();
  EXPECT_LT(s.at("fog").contrast, 0.7 * s.at("overcast").contrast);
  EXPECT_LT(s.at("rain").contrast, s.at("overcast").contrast);
}

TEST(SimConditions, SunCastsShadowsOvercastDoesNot) {
  const auto& s = all_stats();
  EXPECT_EQ(s.at("overcast").shadow_fraction, 0.0);
  EXPECT_GT(s.at("sunny-morning").shadow_fraction, 0.05);
  EXPECT_GT(s.at("sunny-afternoon").shadow_fraction, 0.03);
}

TEST(SimConditions, SnowWhitensTheRoadAheadAndBaresTrees) {
  const auto& s = all_stats();
  // Relative to the whole image, the road in the bottom quarter is bright in snow and dark otherwise.
  EXPECT_GT(s.at("snow").bottom_mean / s.at("snow").mean, 1.0);
  EXPECT_LT(s.at("overcast").bottom_mean / s.at("overcast").mean, 1.0);
  EXPECT_EQ(s.at("snow").foliage_rg, 0.0);  // no leaves rendered
}

TEST(SimConditions, AutumnFoliageTurnsRed) {
  const auto& s = all_stats();
  ASSERT_GT(s.at("overcast").foliage_rg, 0.0) << "no foliage in view";
  EXPECT_LT(s.at("overcast").foliage_rg, 0.8);
  EXPECT_GT(s.at("autumn").foliage_rg, 1.3);
}
