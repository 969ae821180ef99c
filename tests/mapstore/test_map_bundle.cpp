// The pod's map bundle: what is written comes back within quantisation, the graph searched in place
// matches the host's, the node cache stays within its capacity, and every kind of bad file is refused
// with a named error.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "alloc_counter.h"
#include "core/common/crc32.h"
#include "mapstore/bundle_writer.h"
#include "mapstore/map_bundle.h"
#include "synthetic_graph.h"

using namespace dub4;
using namespace dub4::mapstore;

namespace {

constexpr std::uint64_t kCalib = 0x1234abcd5678ef00ull;

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("dub4_bundle_" + name + "_" + std::to_string(::getpid()))).string();
}

std::vector<MapLandmark> node_landmarks(std::uint32_t node, int n) {
  std::mt19937 rng(node);
  std::uniform_real_distribution<float> u(-40, 40);
  std::vector<MapLandmark> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    v[std::size_t(i)].X = Eigen::Vector4f(std::fabs(u(rng)) + 1, u(rng), u(rng) * 0.1f, i % 17 ? 1.f : 0.f);
    if (i % 17 == 0) v[std::size_t(i)].X.head<3>().normalize();
    // Every point cue, in cue order (as the writer orders them): BRIEF's bits and SURF's int8 values.
    v[std::size_t(i)].type = FeatureType(i * kPointCueCount / n);
    if (is_surf(v[std::size_t(i)].type))
      for (auto& x : v[std::size_t(i)].descriptor.surf.v) x = std::int8_t(int(rng() % 255) - 127);
    else
      for (auto& w : v[std::size_t(i)].descriptor.brief.bits) w = (std::uint64_t(rng()) << 32) | rng();
  }
  return v;
}

struct Fixture {
  test::SyntheticGraph g = test::make_synthetic_graph(3, 200, 10);
  std::string path = temp_path("map");
  int landmarks = 120;
  Fixture() {
    BundleWriter w;
    EXPECT_TRUE(w.open(path, 7, kCalib, 3, std::uint32_t(g.T_world_node.size())).ok);
    for (std::uint32_t n = 0; n < g.T_world_node.size(); ++n) {
      const auto lms = node_landmarks(n, landmarks);
      EXPECT_TRUE(w.add_node(n / 200, n % 200, lms.data(), lms.size()).ok);
    }
    EXPECT_TRUE(w.finish(g.offsets, g.edges, {{0, 3, 4}, {0, 4, 205}}).ok);
  }
  ~Fixture() { std::filesystem::remove(path); }
};

std::vector<char> read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}
void write_all(const std::string& p, const std::vector<char>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(b.data(), std::streamsize(b.size()));
}

}  // namespace

TEST(MapBundle, RoundTripsWithinQuantisationAndSearchesInPlace) {
  Fixture fx;
  MapBundle b({64, 200, 512});
  const BundleStatus s = b.open(fx.path.c_str(), kCalib);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(b.header().node_count, 600u);
  EXPECT_EQ(b.header().map_revision, 7u);
  EXPECT_EQ(b.header().experience_count, 3u);
  EXPECT_EQ(b.path_edge_count(), 2u);
  EXPECT_EQ(b.path_edges()[1].dst, 205u);
  EXPECT_EQ(b.entry(250).experience, 1u);
  EXPECT_EQ(b.entry(250).sequence, 50u);
  BoundedVector<NodePose> region(512);
  const BundleStatus p = b.prefetch(250, Eigen::Isometry3d::Identity(), 10.0, &region);
  ASSERT_TRUE(p.ok()) << p.message;
  std::set<std::uint32_t> expected;
  for (std::uint32_t n = 0; n < 600; ++n)
    if ((fx.g.T_world_node[250].inverse() * fx.g.T_world_node[n]).translation().norm() <= 10.0) expected.insert(n);
  std::set<std::uint32_t> found;
  for (const NodePose& np : region) found.insert(np.node);
  EXPECT_EQ(found, expected);
  for (std::uint32_t n : found) {
    const CachedNode* c = b.node(n);
    ASSERT_NE(c, nullptr) << n;
    const auto truth = node_landmarks(n, fx.landmarks);
    ASSERT_EQ(c->count, truth.size());
    for (std::size_t k = 0; k < truth.size(); ++k) {
      // 16 bits over +-41 m: half a quantum is 0.63 mm; directions to 1/32767.
      EXPECT_EQ(c->landmarks[k].X.w(), truth[k].X.w());
      EXPECT_LT((c->landmarks[k].X.head<3>() - truth[k].X.head<3>()).cwiseAbs().maxCoeff(), 0.0007f);
      ASSERT_EQ(c->landmarks[k].type, truth[k].type);
      if (is_surf(truth[k].type))
        EXPECT_EQ(c->landmarks[k].descriptor.surf.v, truth[k].descriptor.surf.v);
      else
        EXPECT_EQ(c->landmarks[k].descriptor.brief.bits, truth[k].descriptor.brief.bits);
    }
  }
  EXPECT_EQ(b.node(0), nullptr);  // 250 m away: never loaded
}

TEST(MapBundle, CacheStaysWithinCapacityAndEvictsTheLeastRecentlyUsed) {
  Fixture fx;
  MapBundle b({30, 200, 512});
  ASSERT_TRUE(b.open(fx.path.c_str(), kCalib).ok());
  BoundedVector<NodePose> region(512);
  // 3 experiences x ~13 nodes within 6 m: more than 30 slots.
  BundleStatus s = b.prefetch(100, Eigen::Isometry3d::Identity(), 6.0, &region);
  EXPECT_EQ(s.error, BundleError::Capacity) << region.size() << " nodes in the region, " << b.cached_count() << " cached";
  EXPECT_LE(b.cached_count(), 30u);
  for (std::uint32_t seed = 100; seed < 160; ++seed) {  // drive along: old nodes make way
    s = b.prefetch(seed, Eigen::Isometry3d::Identity(), 2.0, &region);
    ASSERT_TRUE(s.ok()) << s.message;
    for (const NodePose& np : region) EXPECT_NE(b.node(np.node), nullptr);
    EXPECT_LE(b.cached_count(), 30u);
  }
  EXPECT_EQ(b.node(100), nullptr);
}

TEST(MapBundle, PrefetchAllocatesNothing) {
  Fixture fx;
  MapBundle b({64, 200, 512});
  ASSERT_TRUE(b.open(fx.path.c_str(), kCalib).ok());
  BoundedVector<NodePose> region(512);
  test::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (std::uint32_t seed = 0; seed < 200; seed += 3) b.prefetch(seed, Eigen::Isometry3d::Identity(), 6.0, &region);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.count(), 0);
  EXPECT_GT(b.cached_count(), 20u);
}

TEST(MapBundle, BadFilesAreRefusedWithANamedError) {
  Fixture fx;
  const std::vector<char> good = read_all(fx.path);
  const std::string bad = temp_path("bad");
  MapBundle b({64, 200, 512});
  const auto open_bytes = [&](const std::vector<char>& bytes, std::uint64_t calib = kCalib) {
    write_all(bad, bytes);
    return b.open(bad.c_str(), calib);
  };
  const auto patched = [&](std::size_t at, char xor_mask) {
    std::vector<char> v = good;
    v[at] = char(v[at] ^ xor_mask);
    return v;
  };
  bundle::Header h;
  std::memcpy(&h, good.data(), sizeof h);

  EXPECT_EQ(open_bytes({}).error, BundleError::NotABundle);
  EXPECT_EQ(open_bytes(std::vector<char>(4096, 'x')).error, BundleError::NotABundle);
  for (std::size_t cut : {std::size_t(20), sizeof h + 100, good.size() / 2, good.size() - 1}) {
    const BundleStatus s = open_bytes({good.begin(), good.begin() + long(cut)});
    EXPECT_EQ(s.error, BundleError::Truncated) << cut << ": " << s.message;
    EXPECT_NE(std::strstr(s.message, bad.c_str()), nullptr) << "the message names the file";
  }
  EXPECT_EQ(open_bytes(patched(30, 1)).error, BundleError::Checksum);  // header field
  EXPECT_EQ(open_bytes(patched(h.node_table_offset + 5, 4)).error, BundleError::Checksum);
  EXPECT_EQ(open_bytes(patched(h.graph_offset + 4000, 2)).error, BundleError::Checksum);
  for (std::uint16_t version : {std::uint16_t(bundle::kFormatVersion + 1), std::uint16_t(1)}) {
    std::vector<char> v = good;  // a newer format, or one before the point cues: refused as such, not as corruption
    bundle::Header n = h;
    n.format_version = version;
    n.header_crc = crc32(&n, offsetof(bundle::Header, header_crc));
    std::memcpy(v.data(), &n, sizeof n);
    const BundleStatus s = open_bytes(v);
    EXPECT_EQ(s.error, BundleError::Version) << s.message;
    EXPECT_NE(std::strstr(s.message, "dub4-map export"), nullptr) << "the message says how to rebuild: " << s.message;
  }
  {
    const BundleStatus s = open_bytes(good, kCalib + 1);
    EXPECT_EQ(s.error, BundleError::CalibrationMismatch);
    EXPECT_NE(std::strstr(s.message, "calibration"), nullptr) << s.message;
  }
  {
    MapBundle small({64, 100, 512});  // nodes hold 120 landmarks
    write_all(bad, good);
    EXPECT_EQ(small.open(bad.c_str(), kCalib).error, BundleError::Capacity);
  }
  {
    // A damaged node record is found when the node is loaded: named, and its neighbours still load.
    bundle::NodeEntry e;
    std::memcpy(&e, good.data() + h.node_table_offset + 251 * sizeof e, sizeof e);
    ASSERT_TRUE(open_bytes(patched(e.record_offset + 40, 8)).ok());
    const BundleStatus s = b.prefetch(250, Eigen::Isometry3d::Identity(), 3.0);
    EXPECT_EQ(s.error, BundleError::Checksum);
    EXPECT_NE(std::strstr(s.message, "node 251"), nullptr) << s.message;
    EXPECT_EQ(b.node(251), nullptr);
    EXPECT_NE(b.node(250), nullptr);
    EXPECT_NE(b.node(252), nullptr);
  }
  EXPECT_FALSE(b.prefetch(0, Eigen::Isometry3d::Identity(), 3.0).ok() && !b.is_open());
  std::filesystem::remove(bad);
}

TEST(BundleWriter, AFailedExportLeavesTheOldBundleUntouched) {
  Fixture fx;
  const std::vector<char> before = read_all(fx.path);
  {
    BundleWriter w;
    ASSERT_TRUE(w.open(fx.path, 8, kCalib, 1, 2).ok);
    const auto lms = node_landmarks(0, 10);
    ASSERT_TRUE(w.add_node(0, 0, lms.data(), lms.size()).ok);
    const Result r = w.finish({0, 0}, {}, {});  // one node short of what was announced
    EXPECT_FALSE(r.ok);
  }
  EXPECT_EQ(read_all(fx.path), before);
  EXPECT_FALSE(std::filesystem::exists(fx.path + ".partial"));
  BundleWriter w;
  EXPECT_FALSE(w.open("/nonexistent-dir/x.dub4map", 1, kCalib, 1, 1).ok);
}
