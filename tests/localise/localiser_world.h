#pragma once
// A synthetic world for localiser tests: the synthetic graph's loop (tests/graph/synthetic_graph.h)
// lined with landmark points; each node holds the points ahead of it in its own frame, and a live
// frame anywhere sees the same points through the left camera with pixel noise and a few flipped
// descriptor bits. `condition` scrambles descriptors: a node whose experience's condition differs
// from the live one's shares no descriptors with it.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/camera/stereo_calib.h"
#include "core/geometry/pose_solver.h"
#include "core/localise/localiser.h"
#include "synthetic_graph.h"
#include "test_camera.h"

namespace dub4::test {

inline MonoCamera world_camera() { return pinhole_640x480(); }

struct LandmarkWorld {
  SyntheticGraph graph;
  std::vector<Eigen::Vector3d> points;  // world
  std::vector<Descriptor256> descriptors;
  std::vector<SurfDescriptor> surf;     // each point's SURF descriptor (type SurfGray worlds)
  FeatureType type = FeatureType::BriefGray;
  std::vector<std::vector<MapLandmark>> node_landmarks;
  std::vector<int> node_condition;

  static Descriptor256 scrambled(const Descriptor256& d, int condition) {
    Descriptor256 out = d;
    std::mt19937_64 rng(std::uint64_t(condition) * 7919u + 1);
    if (condition != 0)
      for (auto& w : out.bits) w ^= rng();
    return out;
  }

  // A point's SURF descriptor: one of 400 appearances (so that a vocabulary has words to find), each
  // a random int8 direction, with a little variation of its own; another condition draws it afresh.
  static SurfDescriptor surf_of(std::uint64_t point, int condition) {
    std::mt19937_64 rng((point % 400) * 1000003u + std::uint64_t(condition) * 7919u + 17);
    std::normal_distribution<double> g(0, 1);
    double v[64], n2 = 0;
    for (double& x : v) {
      x = g(rng);
      n2 += x * x;
    }
    std::mt19937_64 own(point * 31u + 5);
    SurfDescriptor d;
    for (int i = 0; i < 64; ++i)
      d.v[std::size_t(i)] = std::int8_t(std::clamp(std::lround(127 * v[i] / std::sqrt(n2)) + long(own() % 17) - 8, -127L, 127L));
    return d;
  }

  // experiences traverses of a length_m loop; experience e is seen in condition conditions[e].
  // type: BriefGray, or SurfGray (descriptors from surf_of).
  LandmarkWorld(int experiences, int length_m, const std::vector<int>& conditions, FeatureType t = FeatureType::BriefGray) {
    type = t;
    graph = make_synthetic_graph(experiences, length_m, 10);
    std::mt19937_64 rng(99);
    const double R = length_m / (2 * M_PI);
    std::uniform_real_distribution<double> angle(0, 2 * M_PI), side(3, 25), up(-4, 1);
    for (int k = 0; k < length_m * 12; ++k) {
      const double a = angle(rng), r = R + (rng() % 2 ? 1 : -1) * side(rng);
      points.emplace_back(r * std::cos(a), r * std::sin(a), up(rng));
      Descriptor256 d;
      for (auto& w : d.bits) w = rng();
      descriptors.push_back(d);
      surf.push_back(surf_of(std::uint64_t(k), 0));
    }
    const MonoCamera cam = world_camera();
    for (std::size_t n = 0; n < graph.T_world_node.size(); ++n) {
      const int cond = conditions[n / graph.nodes_per_experience];
      node_condition.push_back(cond);
      std::vector<MapLandmark> lms;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const Eigen::Vector3d p = graph.T_world_node[n].inverse() * points[k];
        Eigen::Vector2d uv;
        if (p.norm() > 45 || !project_to_image(cam, cam.T_camera_vehicle * p, uv) || uv.x() < 0 || uv.y() < 0 ||
            uv.x() >= 640 || uv.y() >= 480)
          continue;
        if (type == FeatureType::SurfGray)
          lms.push_back({Eigen::Vector4f(float(p.x()), float(p.y()), float(p.z()), 1.f), type,
                         cond == 0 ? surf[k] : surf_of(k, cond)});
        else
          lms.push_back({Eigen::Vector4f(float(p.x()), float(p.y()), float(p.z()), 1.f), FeatureType::BriefGray,
                         scrambled(descriptors[k], cond)});
      }
      node_landmarks.push_back(std::move(lms));
    }
  }

  // What the camera sees at T_world_robot in `condition`.
  std::vector<LiveFeature> live(const Eigen::Isometry3d& T_world_robot, int condition, std::uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> px(0, 0.3);
    const MonoCamera cam = world_camera();
    std::vector<LiveFeature> out;
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector3d p = T_world_robot.inverse() * points[k];
      Eigen::Vector2d uv;
      if (p.norm() > 45 || !project_to_image(cam, cam.T_camera_vehicle * p, uv) || uv.x() < 0 || uv.y() < 0 ||
          uv.x() >= 640 || uv.y() >= 480)
        continue;
      LiveFeature f;
      f.uv = Eigen::Vector2f(float(uv.x() + px(rng)), float(uv.y() + px(rng)));
      if (type == FeatureType::SurfGray) {
        f.type = type;
        f.descriptor = condition == 0 ? surf[k] : surf_of(k, condition);
        for (int b = 0; b < 4; ++b) {
          auto& x = f.descriptor.surf.v[rng() % 64];
          x = std::int8_t(std::clamp(int(x) + int(rng() % 5) - 2, -127, 127));
        }
      } else {
        f.descriptor = scrambled(descriptors[k], condition);
        for (int b = 0; b < 5; ++b) f.descriptor.brief.bits[rng() % 4] ^= 1ull << (rng() % 64);
      }
      out.push_back(f);
    }
    return out;
  }
};

// The robot drives experience 0's line, 0.5 m per frame, 0.2 m to its right.
inline Eigen::Isometry3d robot_at(const LandmarkWorld& w, int frame) {
  const std::uint32_t n = std::uint32_t(frame / 2) % w.graph.nodes_per_experience;
  return w.graph.T_world_node[n] * Eigen::Translation3d(0.5 * (frame % 2), 0.2, 0);
}
inline Eigen::Isometry3d motion(const LandmarkWorld& w, int frame) {
  return frame == 0 ? Eigen::Isometry3d::Identity() : robot_at(w, frame).inverse() * robot_at(w, frame - 1);
}
// How far the localiser's pose, through its node, is from where the robot is.
inline double world_error_m(const LandmarkWorld& w, const LocaliserOutput& o, int frame) {
  return ((w.graph.T_world_node[o.node] * o.T_node_robot).translation() - robot_at(w, frame).translation()).norm();
}

class WorldLandmarks final : public NodeLandmarkSource {
 public:
  explicit WorldLandmarks(const LandmarkWorld& w) : w_(w) {}
  bool landmarks(std::uint32_t node, const MapLandmark*& out, std::uint32_t& count) const override {
    if (node >= w_.node_landmarks.size()) return false;
    out = w_.node_landmarks[node].data();
    count = std::uint32_t(w_.node_landmarks[node].size());
    return true;
  }

 private:
  const LandmarkWorld& w_;
};

}  // namespace dub4::test
