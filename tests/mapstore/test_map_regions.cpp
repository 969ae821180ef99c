// Regions of the host map (mapstore/map_regions.h) and one region's bundle (export_bundle's `only`):
// tiles of each component's chained poses with a margin, and a bundle that holds exactly the region's
// nodes, the edges between them and only the place references that stay inside.
#include <gtest/gtest.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "mapstore/export_bundle.h"
#include "mapstore/map_bundle.h"
#include "mapstore/map_regions.h"

using namespace dub4;
using namespace dub4::mapstore;

namespace {

constexpr std::uint64_t kCalib = 0x1234abcd5678ef00ull;

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "/dub4_regions_" + name + "_" + std::to_string(::getpid());
}

std::vector<MapLandmark> landmarks(int node) {
  std::vector<MapLandmark> out(20);
  for (int k = 0; k < 20; ++k) {
    MapLandmark& l = out[std::size_t(k)];
    l.X = Eigen::Vector4f(5.0f + float(k % 5), float(k / 5), 1.0f, 1.0f);
    for (std::size_t w = 0; w < l.descriptor.brief.bits.size(); ++w)
      l.descriptor.brief.bits[w] = std::uint64_t(node) * 0x9e3779b97f4a7c15ull + std::uint64_t(k * 4 + int(w));
  }
  return out;
}

std::vector<PatchLandmark> patches(int place) {
  std::vector<PatchLandmark> bank(2);
  for (std::size_t i = 0; i < bank.size(); ++i) {
    PatchLandmark& l = bank[i];
    l.X = Eigen::Vector4f(float(place), float(i), 1.25f, 1.0f);
    l.detector.cells_w = 16;
    l.detector.cells_h = 16;
    l.detector.scale = 1e-3f;
    l.detector.bias = -0.5f;
    for (int k = 0; k < l.detector.weight_count(); ++k) l.detector.w[std::size_t(k)] = std::int8_t(k % 200 - 100);
  }
  return bank;
}

// Experience 1: 30 nodes 1 m apart along X (node i at x = i), places at 0, 10 and 20 referenced by
// the nodes after them. Experience 2: 5 nodes joined to nothing, a component of its own.
void make_map(const std::string& path, std::vector<std::int64_t>& line, std::vector<std::int64_t>& island) {
  MapDb db;
  ASSERT_TRUE(db.open(path, true).ok);
  ASSERT_TRUE(db.set_meta("calib_hash", "1234abcd5678ef00").ok);
  const auto chain = [&](const char* uuid, int n, std::vector<std::int64_t>& ids) {
    std::int64_t exp = 0;
    ASSERT_TRUE(db.begin_experience(uuid, "day", "test", exp).ok);
    for (int i = 0; i < n; ++i) {
      std::int64_t id = 0;
      ASSERT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
      ASSERT_TRUE(db.put_landmarks(id, landmarks(i)).ok);
      if (!ids.empty()) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translation().x() = 1;
        ASSERT_TRUE(db.add_edge(ids.back(), id, EdgeKind::Odometry, T, Eigen::Matrix<double, 6, 6>::Identity() * 1e-4).ok);
      }
      ids.push_back(id);
    }
    if (n == 30) {
      for (int p : {0, 10, 20}) ASSERT_TRUE(db.put_patch_bank(ids[std::size_t(p)], patches(p)).ok);
      for (int i = 1; i < 30; ++i) {
        if (i % 10 == 0) continue;
        const int p = i / 10 * 10;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translation().x() = p - i;
        ASSERT_TRUE(db.put_patch_ref(ids[std::size_t(i)], ids[std::size_t(p)], T).ok);
      }
    }
    ASSERT_TRUE(db.commit_experience().ok);
  };
  chain("line", 30, line);
  chain("island", 5, island);
}

}  // namespace

TEST(MapRegions, TilesEachComponentsChainedPosesWithAMargin) {
  const std::string path = temp_path("tiles") + ".db";
  std::vector<std::int64_t> line, island;
  make_map(path, line, island);
  MapDb db;
  ASSERT_TRUE(db.open_read_only(path).ok);
  std::vector<MapRegion> rs;
  const Result r = map_regions(db, RegionConfig{10, 2}, rs);
  ASSERT_TRUE(r.ok) << r.message;
  ASSERT_EQ(rs.size(), 4u);  // x in [0,10), [10,20), [20,30) of the line; the island from its own origin
  EXPECT_EQ(rs[0].name, "0.0.0");
  EXPECT_EQ(rs[1].name, "0.1.0");
  EXPECT_EQ(rs[2].name, "0.2.0");
  EXPECT_EQ(rs[3].name, "1.0.0");
  EXPECT_EQ(rs[1].home, std::vector<std::int64_t>(line.begin() + 10, line.begin() + 20));
  // The margin: x in [8, 22).
  EXPECT_EQ(rs[1].nodes, std::vector<std::int64_t>(line.begin() + 8, line.begin() + 22));
  EXPECT_EQ(rs[0].nodes, std::vector<std::int64_t>(line.begin(), line.begin() + 12));
  EXPECT_EQ(rs[3].home, island);
  EXPECT_EQ(rs[3].nodes, island) << "another component's nodes never join a region";
  EXPECT_FALSE(map_regions(db, RegionConfig{0, 0}, rs).ok);
  EXPECT_FALSE(map_regions(db, RegionConfig{10, 10}, rs).ok) << "a margin as wide as the tile";
  ::unlink(path.c_str());
}

TEST(MapRegions, ARegionsBundleHoldsItsNodesTheirEdgesAndOnlyPlacesInside) {
  const std::string path = temp_path("export") + ".db", out = temp_path("export") + ".dub4map";
  std::vector<std::int64_t> line, island;
  make_map(path, line, island);
  MapDb db;
  ASSERT_TRUE(db.open_read_only(path).ok);
  std::vector<MapRegion> rs;
  ASSERT_TRUE(map_regions(db, RegionConfig{10, 6}, rs).ok);
  ASSERT_EQ(rs[1].name, "0.1.0");
  const std::vector<std::int64_t> want(line.begin() + 4, line.begin() + 26);  // x in [4, 26)
  ASSERT_EQ(rs[1].nodes, want);
  ExportReport rep;
  const Result r = export_bundle(db, out, rep, {}, &rs[1].nodes);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(rep.nodes, 22u);
  EXPECT_EQ(rep.experiences, 1u) << "the island has no node in the region";
  EXPECT_EQ(rep.edges, 21u) << "the chain between the region's nodes, no edge leaving it";
  EXPECT_EQ(rep.patch_places, 2u) << "places 10 and 20";
  MapBundle b({64, 64, 64, 4, 8});
  ASSERT_TRUE(b.open(out.c_str(), kCalib).ok());
  ASSERT_TRUE(b.verify_records().ok());
  ASSERT_TRUE(b.prefetch(0, Eigen::Isometry3d::Identity(), 100.0).ok());
  for (std::uint32_t i = 0; i < 22; ++i) {
    const CachedNode* c = b.node(i);
    ASSERT_NE(c, nullptr) << i;
    const int x = int(i) + 4;  // the line's node
    if (x < 10)
      EXPECT_EQ(c->patch_place, bundle::kNoPlace) << "node " << x << "'s place 0 is outside the region";
    else
      EXPECT_EQ(c->patch_place, std::uint32_t(x / 10 * 10 - 4)) << x;
  }
  // A region naming a node the map lacks is refused.
  std::vector<std::int64_t> bad = rs[1].nodes;
  bad.push_back(999999);
  EXPECT_FALSE(export_bundle(db, out + "2", rep, {}, &bad).ok);
  ::unlink(path.c_str());
  ::unlink(out.c_str());
}
