#include "tools/sim/shadow_map.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <thread>

#include "tools/sim/rasterizer.h"

namespace dub4::sim {

SunShadows::SunShadows(const World& world, const Eigen::Vector3d& to_sun, std::uint8_t hidden_flags)
    : world_(world) {
  s_ = to_sun.normalized().cast<float>();
  e1_ = s_.cross(Eigen::Vector3f::UnitZ()).normalized();
  e2_ = s_.cross(e1_);
  std::vector<bool> skip(world.triangles.size(), false);
  for (auto t : world.always) skip[t] = true;  // distant skyline and open ground cast nothing here
  const float tile_m = kTexels * kTexel;
  for (std::uint32_t t = 0; t < world.triangles.size(); ++t) {
    const Triangle& tr = world.triangles[t];
    if (skip[t] || (tr.flags & hidden_flags)) continue;
    const bool flat_on_ground = std::fabs(tr.normal.z()) > 0.99f &&
                                std::max({-tr.v[0].z(), -tr.v[1].z(), -tr.v[2].z()}) < 0.2f;
    if (flat_on_ground) continue;  // roads and pavements only receive
    float alo = 1e30f, ahi = -1e30f, blo = 1e30f, bhi = -1e30f;
    for (auto& v : tr.v) {
      alo = std::min(alo, v.dot(e1_));
      ahi = std::max(ahi, v.dot(e1_));
      blo = std::min(blo, v.dot(e2_));
      bhi = std::max(bhi, v.dot(e2_));
    }
    for (std::int64_t ta = std::int64_t(std::floor(alo / tile_m)); ta <= std::int64_t(std::floor(ahi / tile_m)); ++ta)
      for (std::int64_t tb = std::int64_t(std::floor(blo / tile_m)); tb <= std::int64_t(std::floor(bhi / tile_m));
           ++tb)
        casters_[key_of(ta, tb)].push_back(t);
  }
}

void SunShadows::build_tile(std::int64_t ta, std::int64_t tb, Tile& tile) const {
  tile.height.assign(std::size_t(kTexels) * kTexels, -1e30f);
  auto it = casters_.find(key_of(ta, tb));
  if (it == casters_.end()) return;
  const double a0 = double(ta) * kTexels * kTexel, b0 = double(tb) * kTexels * kTexel;
  for (std::uint32_t t : it->second) {
    const Triangle& tr = world_.triangles[t];
    double sx[3], sy[3], d[3];
    for (int i = 0; i < 3; ++i) {
      sx[i] = (tr.v[i].dot(e1_) - a0) / kTexel - 0.5;
      sy[i] = (tr.v[i].dot(e2_) - b0) / kTexel - 0.5;
      d[i] = tr.v[i].dot(s_);
    }
    raster_triangle(sx, sy, d, kTexels, kTexels, tile.height.data(), nullptr, 0);
  }
}

void SunShadows::prepare(const std::vector<Eigen::Vector3f>& points) {
  ++frame_;
  std::vector<std::pair<std::int64_t, std::int64_t>> wanted;  // tile (a, b) indices
  const float tile_m = kTexels * kTexel, margin = 2 * kTexel;
  for (const auto& p : points) {
    const float a = p.dot(e1_), b = p.dot(e2_);
    for (int k = 0; k < 4; ++k) {
      const float aa = a + ((k & 1) ? margin : -margin), bb = b + ((k & 2) ? margin : -margin);
      const std::pair<std::int64_t, std::int64_t> t{std::int64_t(std::floor(aa / tile_m)),
                                                    std::int64_t(std::floor(bb / tile_m))};
      // Neighbouring samples almost always fall in a tile just seen: skip those before sorting.
      bool seen = false;
      for (std::size_t r = wanted.size() > 8 ? wanted.size() - 8 : 0; r < wanted.size() && !seen; ++r)
        seen = wanted[r] == t;
      if (!seen) wanted.push_back(t);
    }
  }
  std::sort(wanted.begin(), wanted.end());
  wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
  std::vector<std::pair<std::int64_t, std::int64_t>> missing;
  for (auto w : wanted) {
    auto it = tiles_.find(key_of(w.first, w.second));
    if (it == tiles_.end()) missing.push_back(w);
    else it->second.last_used = frame_;
  }
  // Build new tiles on two threads; each tile is independent, so the result does not depend on timing.
  std::vector<Tile> built(missing.size());
  auto work = [&](std::size_t first) {
    for (std::size_t i = first; i < missing.size(); i += 2) {
      build_tile(missing[i].first, missing[i].second, built[i]);
    }
  };
  std::thread helper(work, 1);
  work(0);
  helper.join();
  for (std::size_t i = 0; i < missing.size(); ++i) {
    built[i].last_used = frame_;
    tiles_[key_of(missing[i].first, missing[i].second)] = std::move(built[i]);
  }
  for (auto it = tiles_.begin(); it != tiles_.end();)
    it = (frame_ - it->second.last_used > 48) ? tiles_.erase(it) : std::next(it);
}

const float* SunShadows::fetch_tile(std::int64_t ta, std::int64_t tb, Cursor& c) const {
  const std::int64_t k = key_of(ta, tb);
  if (k == c.key) return c.tile;
  auto it = tiles_.find(k);
  c.key = k;
  c.tile = it == tiles_.end() ? nullptr : it->second.height.data();
  return c.tile;
}

float SunShadows::visibility(const Eigen::Vector3f& P, const Eigen::Vector3f& n, Cursor& cursor) const {
  const float cos_t = std::max(0.05f, std::fabs(n.dot(s_)));
  const float tan_t = std::sqrt(std::max(0.0f, 1 - cos_t * cos_t)) / cos_t;
  const float h = P.dot(s_) + 0.03f + std::min(0.6f, 1.5f * kTexel * tan_t);
  const float fx = P.dot(e1_) / kTexel - 0.5f, fy = P.dot(e2_) / kTexel - 0.5f;
  const std::int64_t gx = std::int64_t(std::floor(fx)), gy = std::int64_t(std::floor(fy));
  const float tx = fx - float(gx), ty = fy - float(gy);
  float lit[4];
  // Tile of the first texel; its neighbours are almost always in the same tile (fast path).
  const auto tile_index = [](std::int64_t g) { return g >= 0 ? g / kTexels : -((-g - 1) / kTexels) - 1; };
  const std::int64_t ta = tile_index(gx), tb = tile_index(gy);
  const std::int64_t lx = gx - ta * kTexels, ly = gy - tb * kTexels;
  if (lx + 1 < kTexels && ly + 1 < kTexels) {
    const float* tile = fetch_tile(ta, tb, cursor);
    if (!tile) return 1.0f;
    const float* p = tile + std::size_t(ly) * kTexels + std::size_t(lx);
    lit[0] = p[0] > h ? 0.0f : 1.0f;
    lit[1] = p[1] > h ? 0.0f : 1.0f;
    lit[2] = p[kTexels] > h ? 0.0f : 1.0f;
    lit[3] = p[kTexels + 1] > h ? 0.0f : 1.0f;
  } else {
    for (int k = 0; k < 4; ++k) {
      const std::int64_t x = gx + (k & 1), y = gy + ((k >> 1) & 1);
      const std::int64_t tx_i = tile_index(x), ty_i = tile_index(y);
      const float* tile = fetch_tile(tx_i, ty_i, cursor);
      lit[k] = !tile || tile[std::size_t(y - ty_i * kTexels) * kTexels + std::size_t(x - tx_i * kTexels)] <= h ? 1.0f : 0.0f;
    }
  }
  return (1 - ty) * ((1 - tx) * lit[0] + tx * lit[1]) + ty * ((1 - tx) * lit[2] + tx * lit[3]);
}

}  // namespace dub4::sim
