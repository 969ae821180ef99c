// The physics that makes thesis eq. 2.45 meaningful: on a surface half in cast shadow, the
// illumination-invariant image hardly changes across the shadow edge while grayscale changes a lot.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "core/image/illumination_invariant.h"
#include "sim_test_util.h"

using namespace dub4::sim;

namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double percentile(std::vector<float> v, double q) {
  const std::size_t k = std::size_t(q * double(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

}  // namespace

TEST(SimShadowInvariance, InvariantIgnoresCastShadowGrayscaleDoesNot) {
  const auto calib = default_rig_calib();
  const int W = calib.width, H = calib.height;
  const World& w = simtest::default_world();
  dub4::InvariantConfig cfg;
  cfg.alpha = calib.invariance_alpha;
  cfg.channel_long = 0;   // 620 nm
  cfg.channel_mid = 1;    // 540 nm
  cfg.channel_short = 2;  // 470 nm
  int tested = 0;
  for (int frame = 0; frame < 600 && tested < 2; frame += 40) {
    const auto f = simtest::render_one("sunny-afternoon", frame, 3);
    std::vector<float> inv(std::size_t(W) * H);
    dub4::illumination_invariant(dub4::make_view<const std::uint8_t>(f.left.data(), W, H, 3),
                                 dub4::make_view(inv.data(), W, H, 1), cfg);
    for (Material m : {Material::Pavement, Material::Road}) {
      std::vector<double> inv_lit, inv_dark, gray_lit, gray_dark;
      for (std::size_t i = 0; i < inv.size(); ++i) {
        const std::uint32_t t = f.debug.triangle[i];
        if (t == kNoTriangle || w.triangles[t].material != m || f.debug.depth[i] > 25) continue;
        const std::uint8_t* p = &f.left[i * 3];
        if (*std::max_element(p, p + 3) >= 250 || *std::min_element(p, p + 3) < 3) continue;  // unclipped only
        const double gray = (p[0] + p[1] + p[2]) / 3.0;
        if (f.debug.sun_visibility[i] > 0.999f) inv_lit.push_back(inv[i]), gray_lit.push_back(gray);
        if (f.debug.sun_visibility[i] < 0.001f) inv_dark.push_back(inv[i]), gray_dark.push_back(gray);
      }
      if (inv_lit.size() < 800 || inv_dark.size() < 800) continue;
      const double range = percentile(inv, 0.99) - percentile(inv, 0.01);
      const double d_inv = std::fabs(median(inv_lit) - median(inv_dark));
      const double g_lit = median(gray_lit), g_dark = median(gray_dark);
      SCOPED_TRACE("frame " + std::to_string(frame) + " material " + std::to_string(int(m)));
      EXPECT_LT(d_inv, 0.05 * range) << "invariant lit " << median(inv_lit) << " shadow " << median(inv_dark)
                                     << " range " << range;
      EXPECT_GT((g_lit - g_dark) / g_lit, 0.40) << "gray lit " << g_lit << " shadow " << g_dark;
      std::printf("frame %d material %d: invariant lit %.3f shadow %.3f (range %.3f), gray lit %.1f shadow %.1f\n", frame,
                  int(m), median(inv_lit), median(inv_dark), range, g_lit, g_dark);
      ++tested;
    }
  }
  EXPECT_GE(tested, 1) << "no frame with a surface half in cast shadow";
}
