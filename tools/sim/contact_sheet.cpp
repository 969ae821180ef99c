#include "tools/sim/contact_sheet.h"

#include <cmath>
#include <cstring>
#include <vector>

#include "tools/common/png_io.h"
#include "tools/sim/drive_path.h"
#include "tools/sim/renderer.h"
#include "tools/sim/traverse.h"

namespace dub4::sim {
namespace {

// 5x7 glyphs for labels: a-z and '-', one row per byte, bit 4 leftmost.
const std::uint8_t* glyph(char ch) {
  static const std::uint8_t font[27][7] = {
      {0, 14, 1, 15, 17, 17, 15},   {16, 16, 30, 17, 17, 17, 30}, {0, 14, 17, 16, 16, 17, 14},
      {1, 1, 15, 17, 17, 17, 15},   {0, 14, 17, 31, 16, 17, 14},  {6, 9, 8, 28, 8, 8, 8},
      {0, 15, 17, 17, 15, 1, 14},   {16, 16, 30, 17, 17, 17, 17}, {4, 0, 12, 4, 4, 4, 14},
      {2, 0, 6, 2, 2, 18, 12},      {16, 16, 18, 20, 24, 20, 18}, {12, 4, 4, 4, 4, 4, 14},
      {0, 26, 21, 21, 21, 21, 21},  {0, 30, 17, 17, 17, 17, 17},  {0, 14, 17, 17, 17, 17, 14},
      {0, 30, 17, 17, 30, 16, 16},  {0, 15, 17, 17, 15, 1, 1},    {0, 22, 25, 16, 16, 16, 16},
      {0, 15, 16, 14, 1, 1, 30},    {8, 8, 28, 8, 8, 9, 6},       {0, 17, 17, 17, 17, 19, 13},
      {0, 17, 17, 17, 17, 10, 4},   {0, 17, 17, 21, 21, 21, 10},  {0, 17, 10, 4, 4, 10, 17},
      {0, 17, 17, 17, 15, 1, 14},   {0, 31, 2, 4, 8, 16, 31},     {0, 0, 0, 31, 0, 0, 0}};
  if (ch >= 'a' && ch <= 'z') return font[ch - 'a'];
  if (ch == '-') return font[26];
  return nullptr;
}

void draw_label(std::vector<std::uint8_t>& img, int W, int x0, int y0, const std::string& text, int scale) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const std::uint8_t* g = glyph(text[k]);
    if (!g) continue;
    for (int r = 0; r < 7; ++r)
      for (int c = 0; c < 5; ++c) {
        if (!(g[r] & (16 >> c))) continue;
        for (int dy = 0; dy < scale; ++dy)
          for (int dx = 0; dx < scale; ++dx) {
            const std::size_t i = (std::size_t(y0 + r * scale + dy) * W + x0 + int(k) * 6 * scale + c * scale + dx) * 3;
            img[i] = img[i + 1] = img[i + 2] = 255;
          }
      }
  }
}

}  // namespace

hal::Status write_contact_sheet(const std::string& png_path, const WorldParams& wp, int places) {
  const World world = build_world(wp);
  TraverseParams tp;
  tp.seed = 1;
  Traverse trav;
  if (world.route) {  // the loop, all the way round
    tp.length_m = world.route->length();
    trav = plan_traverse(world, tp);
  } else {  // a grid: a random drive of 150 m per place
    RouteSpec spec;
    spec.seed = 1;
    DrivePath drive;
    tp.length_m = 150.0 * places;
    if (auto st = plan_drive(*world.network, spec, tp.length_m, drive); !st) return st;
    trav = plan_traverse(world, *drive.path, tp);
  }
  const StereoCalib calib = default_rig_calib();
  const int tw = calib.width / 2, th = calib.height / 2, label_h = 24;
  const auto& conds = conditions();
  const int W = tw * int(conds.size()), H = label_h + th * places;
  std::vector<std::uint8_t> sheet(std::size_t(W) * H * 3, 0);
  std::vector<std::uint8_t> left(std::size_t(calib.width) * calib.height * 3), right(left.size());
  for (std::size_t c = 0; c < conds.size(); ++c) {
    draw_label(sheet, W, int(c) * tw + 6, 5, conds[c].name, 2);
    for (int p = 0; p < places; ++p) {
      // Places spread along the loop; each rendered as the first frame of a fresh camera.
      const std::size_t f = std::size_t((p + 0.3) / places * double(trav.frames.size()));
      StereoRenderer renderer(world, conds[c], calib, 1);
      renderer.render(0, trav.frames[f].T_world_vehicle, make_view(left.data(), calib.width, calib.height, 3),
                      make_view(right.data(), calib.width, calib.height, 3));
      for (int y = 0; y < th; ++y)
        for (int x = 0; x < tw; ++x)
          for (int k = 0; k < 3; ++k) {
            const auto at = [&](int xx, int yy) { return float(left[(std::size_t(yy) * calib.width + xx) * 3 + k]); };
            const float v = 0.25f * (at(2 * x, 2 * y) + at(2 * x + 1, 2 * y) + at(2 * x, 2 * y + 1) + at(2 * x + 1, 2 * y + 1));
            sheet[(std::size_t(label_h + p * th + y) * W + c * tw + x) * 3 + k] =
                std::uint8_t(std::lround(255.0 * std::pow(v / 255.0, 1.0 / 2.2)));
          }
    }
  }
  return host::write_png(png_path, make_view<const std::uint8_t>(sheet.data(), W, H, 3));
}

}  // namespace dub4::sim
