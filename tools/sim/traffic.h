#pragma once
// Moving cars and pedestrians: the clutter a localiser must ignore. They move during a log and differ
// between traverses (drawn from the render seed), and they are never part of the World: no landmarks,
// no ground truth. The renderer draws them frame by frame (MovingScene).
//
// Cars drive random routes through the network in their lane (both directions), slowing for turns
// and stopping now and then, as the rig's own car does (plan_drive + plan_traverse). Each lives 25-60 s
// and starts (after the first frame) and ends only 250 m or more from the rig, out of sight; a car
// that would come within a margin of the rig's car, or of another car, is drawn again elsewhere.
// Pedestrians walk up and down their own stretch of pavement (no two share one), clear of bus shelters.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "tools/sim/world.h"

namespace dub4::sim {

struct TrafficParams {
  std::uint64_t seed = 0;
  double cars_per_km = 8;          // of street, at any time
  double pedestrians_per_km = 14;  // of pavement (each side of a street counts)
  double rate_hz = 16;             // frame rate of the log
};

struct TrafficAgent {
  ObjectKind kind = ObjectKind::MovingCar;
  int id = 0;                                       // the car's or the pedestrian's, for the whole log
  Eigen::Vector2d p = Eigen::Vector2d::Zero();      // on the ground, world
  Eigen::Vector2d along = Eigen::Vector2d::UnitX(); // unit, facing
  double length = 0, width = 0;                     // footprint
};

class Traffic {
 public:
  // Plans every agent for frames [0, ego.size()); ego[i] is the rig's car (T_world_vehicle) at frame i.
  // The world must be a network (layout grid).
  Traffic(const World& world, const TrafficParams& p, const std::vector<Eigen::Isometry3d>& ego);

  int cars() const { return int(cars_.size()); }  // over the whole log
  // Draws refused because the car would have come near the rig's car, or near another car.
  int cars_left_out_near_rig() const { return left_out_near_rig_; }
  int cars_left_out_near_cars() const { return left_out_near_cars_; }
  int pedestrians() const { return int(walkers_.size()); }
  std::vector<TrafficAgent> agents(int frame) const;  // those present at `frame`
  // The meshes of the agents within reach of `camera` at `frame` (replaces `out`'s contents).
  void scene(int frame, const Eigen::Vector3d& camera, MovingScene& out) const;

 private:
  struct Car {
    int first = 0;                          // its first frame
    std::vector<Eigen::Vector2d> p, along;  // per frame of its life
    Eigen::Vector3f colour;
    float length = 4.3f;
  };
  struct Walker {
    int street = 0, side = 1;
    double s0 = 0, s1 = 0, lateral = 6.7, speed = 1.3, phase = 0;
    float height = 1.75f;
    Eigen::Vector3f shirt, trousers, skin;
  };
  // Position (street s), facing (+1/-1) and distance walked at time t.
  void walker_at(const Walker& w, double t, double& s, int& dir, double& walked) const;

  const World& world_;
  double rate_hz_;
  std::vector<Car> cars_;
  std::vector<Walker> walkers_;
  int left_out_near_rig_ = 0, left_out_near_cars_ = 0;
};

}  // namespace dub4::sim
