#pragma once
// Scan conversion into a visibility buffer: per pixel, the nearest triangle and its depth. Shading is
// deferred, so each pixel is shaded once however deep the scene is.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "tools/sim/world.h"

namespace dub4::sim {

constexpr std::uint32_t kNoTriangle = 0xFFFFFFFFu;

struct PinholeCamera {
  int width = 640, height = 480;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Matrix3f R_cw = Eigen::Matrix3f::Identity();  // p_cam = R_cw * p_world + t_cw
  Eigen::Vector3f t_cw = Eigen::Vector3f::Zero();
  Eigen::Vector3f centre_w() const { return -R_cw.transpose() * t_cw; }
};

struct VisibilityBuffer {
  int width = 0, height = 0;
  std::vector<float> inv_depth;          // 1 / z_cam; 0 where only sky is seen
  std::vector<std::uint32_t> triangle;   // kNoTriangle for sky
  void reset(int w, int h);
};

// Keeps, per pixel, the largest interpolated value `d` (1/z for perspective, height towards the sun for
// shadow maps). Screen coordinates have pixel centres at integers.
void raster_triangle(const double sx[3], const double sy[3], const double d[3], int width, int height,
                     float* dbuf, std::uint32_t* ids, std::uint32_t id);

// Draws every triangle of the world in view; triangles whose flags intersect `hidden_flags` are skipped.
// `moving` (optional) are drawn too, with ids world.triangles.size() + their index.
void rasterize(const World& world, const PinholeCamera& cam, std::uint8_t hidden_flags, VisibilityBuffer& out,
               const std::vector<Triangle>* moving = nullptr);

}  // namespace dub4::sim
