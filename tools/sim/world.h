#pragma once
// The town as triangles, each carrying its material, object and a texture frame in metres.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tools/sim/road_network.h"
#include "tools/sim/route.h"
#include "tools/sim/textures.h"

namespace dub4::sim {

enum class Material : std::uint8_t {
  Road, Pavement, Kerb, Grass, Facade, Roof, Foliage, Hedge, Bark, Paint, Glass, SignFace, Barrier,
  Skyline, LampHead, Concrete, Earth
};

enum class ObjectKind : std::uint8_t {
  Ground, Building, Tree, Hedge, LampPost, SignPost, PostBox, BusShelter, Bollard, ParkedCar, Railing,
  RoadWorks, Skyline,
  MovingCar, Pedestrian  // traffic (tools/sim/traffic.h): rendered per frame, never part of the World
};
const char* object_kind_name(ObjectKind k);

enum TriangleFlags : std::uint8_t {
  kFoliage = 1,  // leaves: hidden when trees are bare (snow), recoloured in autumn
  kRoof = 2,     // faces up: snow settles here
  // Road material only: 4 side-road markings (give-way line and centre line), 8 junction surface (no
  // markings, uv in world metres), 16 a painted road marking (give-way dashes, laid just above the road).
};

struct Triangle {
  std::array<Eigen::Vector3f, 3> v;
  Eigen::Vector3f normal;            // unit, outward
  Eigen::Matrix<float, 2, 3> uv_A;   // uv = uv0 + uv_A * (P - v[0]), metres on the surface
  Eigen::Vector2f uv0;
  Material material;
  std::uint8_t flags = 0;
  std::uint16_t layout = 0;          // facade layout (Facade material)
  std::uint32_t object = 0;
};

struct ObjectInfo {
  ObjectKind kind;
  Eigen::Vector3f colour{0.5f, 0.5f, 0.5f};  // paint reflectance at (620, 540, 470) nm
  Eigen::Vector3d centre;                    // world, metres (z down)
};

// How a building's walls look: window grid, ground floor and wall material.
struct FacadeLayout {
  TextureKind wall = TextureKind::Brick;
  bool curtain_glass = false;  // an office block of glass panels
  int ground_floor = 0;        // 0 windows, 1 shop front with sign, 2 terrace: door + window
  float floor_h = 3.2f, window_w = 1.2f, window_h = 1.5f, spacing = 2.6f, sill = 0.9f;
  Eigen::Vector3f door_colour{0.1f, 0.1f, 0.3f}, sign_colour{0.7f, 0.1f, 0.1f};
  std::uint32_t sign_seed = 0;
};

// What moves in one frame (tools/sim/traffic.h): triangles whose `object` ids count on from
// world.objects.size() into `objects`. Drawn after the world's triangles; they cast no shadows.
struct MovingScene {
  std::vector<Triangle> triangles;
  std::vector<ObjectInfo> objects;
  void clear() {
    triangles.clear();
    objects.clear();
  }
};

struct Lamp {
  Eigen::Vector3f position;  // light centre
  bool sodium = true;        // low-pressure sodium (warm) or LED (cool)
};

struct Chunk {
  Eigen::Vector3f lo, hi;  // bounding box
  std::vector<std::uint32_t> triangles;
};

struct WorldParams {
  Layout layout = Layout::Loop;  // the single loop of the first towns, or a grid of streets
  double loop_length = 1000;     // metres, 200 .. 10000 (layout loop)
  std::uint64_t world = 0;       // which town
  std::uint64_t changes = 0;     // 0: the town as built; else a day's structural changes (seeded)
};

// Where a pavement is taken up by something a pedestrian cannot walk through (a bus shelter).
struct PavementObstacle {
  int street = 0, side = 1;  // side +1 right, -1 left of the street's direction
  double s0 = 0, s1 = 0;     // along the street
};

struct World {
  WorldParams params;
  std::unique_ptr<RoadNetwork> network;
  const Route* route = nullptr;         // layout loop: the loop (the network's one street); null for a grid
  std::vector<Triangle> triangles;
  std::vector<ObjectInfo> objects;
  std::vector<FacadeLayout> layouts;
  std::vector<Lamp> lamps;
  std::vector<Chunk> chunks;            // spatial groups, culled per frame
  std::vector<std::uint32_t> always;    // far skyline and ground: never culled
  std::shared_ptr<const TextureSet> textures;
  double lane_offset = -1.75;           // lane centre, metres right of the centreline (drive on the left)
  double road_half_width = kRoadHalfWidth;  // kerb line
  std::vector<PavementObstacle> pavement_obstacles;
};

// Builds the town, deterministically from params.
World build_world(const WorldParams& params);

}  // namespace dub4::sim
