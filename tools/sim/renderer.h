#pragma once
// Renders the stereo pair a rig sees from a vehicle pose: rasterise, shade with black-body lights and
// sun shadows, then the camera's optics and sensor (camera_response.h).
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/image/image_view.h"
#include "tools/sim/camera_response.h"
#include "tools/sim/conditions.h"
#include "tools/sim/rasterizer.h"
#include "tools/sim/shadow_map.h"
#include "tools/sim/world.h"

namespace dub4::sim {

// The simulated rig: 640x480 rectified stereo, 66 deg horizontal field of view, 0.24 m baseline,
// 1.5 m above the road, looking forward level.
StereoCalib default_rig_calib();

// What a test may want to know about the left image besides its pixels.
struct FrameDebug {
  std::vector<std::uint32_t> object;    // object id per pixel, kNoTriangle for sky
  std::vector<std::uint32_t> triangle;  // world triangle per pixel (gives the material), kNoTriangle for sky
  std::vector<float> sun_visibility;    // 0..1 per pixel (1 when there is no sun)
  std::vector<float> depth;             // camera z, metres (0 for sky)
};

class StereoRenderer {
 public:
  StereoRenderer(const World& world, const Condition& condition, const StereoCalib& calib, std::uint64_t seed);
  ~StereoRenderer();
  // Frames must be rendered in order (auto-exposure carries over). Images are width x height x 3.
  // `moving`: this frame's traffic (debug ids of its objects count on from world.objects.size()).
  void render(int frame, const Eigen::Isometry3d& T_world_vehicle, ImageU8 left, ImageU8 right,
              FrameDebug* debug = nullptr, const MovingScene* moving = nullptr);
  double exposure() const { return response_.exposure(); }
  // Projection of the camera `index` (0 left, 1 right) at a vehicle pose.
  PinholeCamera camera(int index, const Eigen::Isometry3d& T_world_vehicle) const;

 private:
  struct Lights;
  void shade(int cam_index, const PinholeCamera& cam, const VisibilityBuffer& vis, std::vector<Eigen::Vector3f>& rad,
             const Eigen::Isometry3d& T_world_vehicle, FrameDebug* debug) const;
  Eigen::Vector3f sky_radiance(const Eigen::Vector3f& dir) const;
  Eigen::Vector3f sky_without_sun(const Eigen::Vector3f& dir) const;  // exact, used to bake sky_map_

  const World& world_;
  const MovingScene* moving_ = nullptr;  // during render()
  Condition cond_;
  StereoCalib calib_;
  std::uint64_t seed_;
  std::uint8_t hidden_flags_ = 0;
  std::unique_ptr<Lights> lights_;
  std::unique_ptr<SunShadows> shadows_;
  VisibilityBuffer vis_[2];
  std::vector<Eigen::Vector3f> radiance_[2];
  CameraResponse response_;
  static constexpr int kSkyW = 1024, kSkyH = 256;  // lat-long sky: azimuth x sin(elevation)
  std::vector<Eigen::Vector3f> sky_map_;
};

}  // namespace dub4::sim
