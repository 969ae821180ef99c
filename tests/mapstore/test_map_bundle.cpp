// The pod's map bundle: what is written comes back within quantisation (patch detectors exactly), the
// graph searched in place matches the host's, the place-recognition section is read in place, the node
// and patch bank caches stay within their capacities, and every kind of bad file is refused with a
// named error.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <fstream>
#include <random>
#include <set>

#include "alloc_counter.h"
#include "core/common/crc32.h"
#include "mapstore/bundle_writer.h"
#include "mapstore/export_bundle.h"
#include "mapstore/map_bundle.h"
#include "synthetic_graph.h"
#include "synthetic_vocabulary.h"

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

// A place's patch detectors: both window shapes, every weight value, one at infinity.
std::vector<PatchLandmark> place_patches(std::uint32_t place, int n) {
  std::mt19937 rng(place * 7919u + 1);
  std::vector<PatchLandmark> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    PatchLandmark& l = v[std::size_t(i)];
    l.X = Eigen::Vector4f(float(rng() % 4000) * 0.01f, float(int(rng() % 2000) - 1000) * 0.01f, 1.25f, i == 1 ? 0.f : 1.f);
    l.detector.cells_w = i % 2 ? 8 : 16;
    l.detector.cells_h = i % 2 ? 32 : 16;
    l.detector.scale = 1e-5f * float(1 + rng() % 1000);
    l.detector.bias = float(int(rng() % 2001) - 1000) * 1e-3f;
    for (int k = 0; k < l.detector.weight_count(); ++k) l.detector.w[std::size_t(k)] = std::int8_t(int(rng() % 256) - 128);
  }
  return v;
}

void expect_same_patches(const PatchLandmark* got, std::uint32_t count, const std::vector<PatchLandmark>& truth) {
  ASSERT_NE(got, nullptr);
  ASSERT_EQ(count, truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    EXPECT_EQ(got[i].X, truth[i].X) << i;
    EXPECT_EQ(got[i].detector.cells_w, truth[i].detector.cells_w) << i;
    EXPECT_EQ(got[i].detector.cells_h, truth[i].detector.cells_h) << i;
    EXPECT_EQ(got[i].detector.scale, truth[i].detector.scale) << i;
    EXPECT_EQ(got[i].detector.bias, truth[i].detector.bias) << i;
    EXPECT_EQ(got[i].detector.w, truth[i].detector.w) << i;
  }
}

// The place index of nodes [0, count) of node_landmarks(n, landmarks), as the exporter makes it.
PlaceIndex fixture_places(const mapstore::PlaceVocabulary& v, std::uint32_t count, int landmarks) {
  std::vector<std::vector<std::uint32_t>> words(count);
  std::vector<SurfDescriptor> scratch;
  for (std::uint32_t n = 0; n < count; ++n) {
    const auto lms = node_landmarks(n, landmarks);
    landmark_words(v.view(), lms.data(), lms.size(), scratch, words[n]);
  }
  return build_place_index(v.tree, v.vocabulary.word_count, words);
}

struct Fixture {
  test::SyntheticGraph g = test::make_synthetic_graph(3, 200, 10);
  std::string path = temp_path("map");
  int landmarks = 120;
  // 16 x 16 words; every node a place, its words those of its 60 SURF landmarks.
  mapstore::PlaceVocabulary vocabulary = test::synthetic_vocabulary(16, 2, 42);
  PlaceIndex places;
  // Every tenth node of an experience is a place of 2..5 detectors; every node references the
  // nearest place of its experience, but for those of experience 2 at 7 m past a place.
  static bool is_place(std::uint32_t n) { return n % 10 == 0; }
  static int bank_size(std::uint32_t place) { return 2 + int(place / 10 % 4); }
  static std::uint32_t place_of(std::uint32_t n) {
    if (n / 200 == 2 && n % 10 == 7) return bundle::kNoPlace;
    return n / 200 * 200 + std::uint32_t(std::lround((n % 200) / 10.0) * 10) % 200;
  }
  Eigen::Matrix<float, 3, 4> T_node_place(std::uint32_t n) const {
    return (g.T_world_node[n].inverse() * g.T_world_node[place_of(n)]).matrix().topRows<3>().cast<float>();
  }
  explicit Fixture(bool with_places = true) {
    if (with_places) places = fixture_places(vocabulary, std::uint32_t(g.T_world_node.size()), landmarks);
    BundleWriter w;
    EXPECT_TRUE(w.open(path, 7, kCalib, 3, std::uint32_t(g.T_world_node.size())).ok);
    for (std::uint32_t n = 0; n < g.T_world_node.size(); ++n) {
      const auto lms = node_landmarks(n, landmarks);
      bundle::PatchRef ref;
      ref.place = place_of(n);
      if (ref.place != bundle::kNoPlace) ref.T_node_place = T_node_place(n);
      const auto bank = is_place(n) ? place_patches(n, bank_size(n)) : std::vector<PatchLandmark>{};
      EXPECT_TRUE(w.add_node(n / 200, n % 200, lms.data(), lms.size(), ref, bank.data(), bank.size()).ok);
    }
    const PlaceSection section{vocabulary.view(), places.view()};
    const Result r = w.finish(g.offsets, g.edges, {{0, 3, 4}, {0, 4, 205}}, with_places ? &section : nullptr);
    EXPECT_TRUE(r.ok) << r.message;
  }
  ~Fixture() { std::filesystem::remove(path); }
};

template <class T>
std::vector<T> as_vector(const T* p, std::size_t n) {
  return std::vector<T>(p, p + n);
}

bool inside(const void* p, std::size_t bytes, const MapBundle& b) {
  const auto* m = static_cast<const char*>(b.mapping());
  const auto* q = static_cast<const char*>(p);
  return q >= m && q + bytes <= m + b.mapping_bytes();
}

// Header fields patched and its CRC recomputed, as a writer with a bug would.
std::vector<char> with_header(std::vector<char> bytes, const std::function<void(bundle::Header&)>& edit) {
  bundle::Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  edit(h);
  h.header_crc = crc32(&h, offsetof(bundle::Header, header_crc));
  std::memcpy(bytes.data(), &h, sizeof h);
  return bytes;
}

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
    // Its place, the transform exactly as written, and the place's detectors bit for bit.
    ASSERT_EQ(c->patch_place, Fixture::place_of(n)) << n;
    if (c->patch_place == bundle::kNoPlace) {
      EXPECT_EQ(c->patches, nullptr);
      EXPECT_EQ(c->patch_count, 0u);
      continue;
    }
    EXPECT_EQ(c->T_node_place, fx.T_node_place(n)) << n;
    expect_same_patches(c->patches, c->patch_count, place_patches(c->patch_place, Fixture::bank_size(c->patch_place)));
  }
  EXPECT_EQ(b.node(0), nullptr);  // 250 m away: never loaded
  // The header counts the detectors and places: 60 places of 2..5 detectors.
  EXPECT_EQ(b.header().patch_place_count, 60u);
  std::uint32_t total = 0;
  for (std::uint32_t n = 0; n < 600; n += 10) total += std::uint32_t(Fixture::bank_size(n));
  EXPECT_EQ(b.header().patch_count, total);
  EXPECT_EQ(b.header().max_node_patches, 5u);
  EXPECT_EQ(b.header().landmark_count, 600u * 120u);
  EXPECT_TRUE(b.verify_records().ok());
}

TEST(MapBundle, PlaceRecognitionIsReadInPlaceAndFindsEachNodesOwnWords) {
  Fixture fx;
  MapBundle b({64, 200, 512});
  const BundleStatus s = b.open(fx.path.c_str(), kCalib);
  ASSERT_TRUE(s.ok()) << s.message;
  const bundle::Header& h = b.header();
  EXPECT_EQ(h.vocab_node_count, fx.vocabulary.vocabulary.nodes.size());
  EXPECT_EQ(h.vocab_word_count, fx.vocabulary.vocabulary.word_count);
  EXPECT_EQ(h.place_word_count, fx.places.place_words.size());
  EXPECT_EQ(h.vocabulary_bytes, fx.vocabulary.vocabulary.nodes.size() * sizeof(VocabNode));
  EXPECT_EQ(h.tree_bytes, fx.vocabulary.tree.size() * sizeof(ChowLiuNode));
  EXPECT_EQ(h.place_words_bytes, (fx.places.place_begin.size() + fx.places.place_words.size()) * 4);
  EXPECT_EQ(h.inverted_index_bytes, (fx.places.word_begin.size() + fx.places.word_places.size()) * 4);
  EXPECT_EQ(h.place_offset % 16, 0u);
  EXPECT_EQ(h.place_offset + h.vocabulary_bytes + h.tree_bytes + h.place_words_bytes + h.inverted_index_bytes, h.file_bytes);

  VocabularyView v;
  PlaceIndexView x;
  ASSERT_TRUE(b.place_recognition(v, x));
  ASSERT_EQ(v.node_count, fx.vocabulary.vocabulary.nodes.size());
  ASSERT_EQ(v.word_count, fx.vocabulary.vocabulary.word_count);
  ASSERT_EQ(x.place_count, 600u);
  ASSERT_EQ(x.word_count, v.word_count);
  // Views into the mapping, not copies, aligned for their records.
  EXPECT_TRUE(inside(v.nodes, h.vocabulary_bytes, b));
  EXPECT_TRUE(inside(x.tree, h.tree_bytes, b));
  EXPECT_TRUE(inside(x.place_begin, h.place_words_bytes, b));
  EXPECT_TRUE(inside(x.word_begin, h.inverted_index_bytes, b));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.nodes) % alignof(VocabNode), 0u);
  // Exactly what was written.
  for (std::uint32_t i = 0; i < v.node_count; ++i) {
    EXPECT_EQ(v.nodes[i].centre.v, fx.vocabulary.vocabulary.nodes[i].centre.v) << i;
    EXPECT_EQ(v.nodes[i].first_child, fx.vocabulary.vocabulary.nodes[i].first_child) << i;
    EXPECT_EQ(v.nodes[i].word, fx.vocabulary.vocabulary.nodes[i].word) << i;
  }
  for (std::uint32_t w = 0; w < v.word_count; ++w) {
    EXPECT_EQ(x.tree[w].parent, fx.vocabulary.tree[w].parent);
    EXPECT_EQ(x.tree[w].p_given_parent, fx.vocabulary.tree[w].p_given_parent);
  }
  EXPECT_EQ(as_vector(x.place_begin, 601), fx.places.place_begin);
  EXPECT_EQ(as_vector(x.place_words, h.place_word_count), fx.places.place_words);
  EXPECT_EQ(as_vector(x.word_begin, v.word_count + 1u), fx.places.word_begin);
  EXPECT_EQ(as_vector(x.word_places, h.place_word_count), fx.places.word_places);
  // A node's own words find that node first.
  FabMapQuery q(600, v.word_count, 256);
  PlaceCandidate best[3];
  std::vector<SurfDescriptor> scratch;
  std::vector<std::uint32_t> words;
  for (std::uint32_t n : {0u, 123u, 250u, 599u}) {
    const auto lms = node_landmarks(n, fx.landmarks);
    landmark_words(v, lms.data(), lms.size(), scratch, words);
    ASSERT_EQ(q.query(x, FabMapConfig{}, words.data(), int(words.size()), best, 3), 3);
    EXPECT_EQ(best[0].place, n);
  }
  EXPECT_TRUE(b.verify_records().ok());
  b.close();
  EXPECT_FALSE(b.place_recognition(v, x));
  EXPECT_TRUE(v.empty());
  EXPECT_EQ(x.place_count, 0u);
}

TEST(MapBundle, ABundleWithoutAVocabularyHasNoPlaceRecognition) {
  Fixture fx(false);
  MapBundle b({64, 200, 512});
  const BundleStatus s = b.open(fx.path.c_str(), kCalib);
  ASSERT_TRUE(s.ok()) << s.message;
  VocabularyView v;
  PlaceIndexView x;
  EXPECT_FALSE(b.place_recognition(v, x));
  EXPECT_TRUE(v.empty());
  const bundle::Header& h = b.header();
  EXPECT_EQ(h.vocab_node_count, 0u);
  EXPECT_EQ(h.vocabulary_bytes + h.tree_bytes + h.place_words_bytes + h.inverted_index_bytes, 0u);
  EXPECT_EQ(h.place_offset, h.file_bytes);
  ASSERT_TRUE(b.prefetch(250, Eigen::Isometry3d::Identity(), 5.0).ok());
  EXPECT_NE(b.node(250), nullptr);
  EXPECT_TRUE(b.verify_records().ok());
}

TEST(MapBundle, PrefetchLoadsTheBanksOfTheRegionsPlacesWhereverTheyAre) {
  Fixture fx;
  MapBundle b({64, 200, 512});
  ASSERT_TRUE(b.open(fx.path.c_str(), kCalib).ok());
  BoundedVector<NodePose> region(512);
  // Around node 255 within 1.5 m: 254..256 of experience 1 (and their neighbours on the other
  // traverses), whose places 250 and 260 are outside the region.
  const BundleStatus s = b.prefetch(255, Eigen::Isometry3d::Identity(), 1.5, &region);
  ASSERT_TRUE(s.ok()) << s.message;
  std::set<std::uint32_t> in_region, places;
  for (const NodePose& np : region) in_region.insert(np.node);
  ASSERT_TRUE(in_region.count(254) && in_region.count(255) && in_region.count(256));
  EXPECT_FALSE(in_region.count(250) || in_region.count(260));
  for (std::uint32_t n : in_region) {
    const CachedNode* c = b.node(n);
    ASSERT_NE(c, nullptr);
    if (c->patch_place == bundle::kNoPlace) continue;
    places.insert(c->patch_place);
    expect_same_patches(c->patches, c->patch_count, place_patches(c->patch_place, Fixture::bank_size(c->patch_place)));
  }
  EXPECT_TRUE(places.count(250) && places.count(260));
  EXPECT_EQ(b.cached_patch_banks(), places.size());
  EXPECT_EQ(b.node(250), nullptr) << "a place's bank is loaded, not its node";
  EXPECT_EQ(b.node(254)->patch_place, 250u);
  EXPECT_EQ(b.node(255)->patch_place, 260u);

  // One bank slot for a region of two places or more: Capacity, named; the bank that fitted is used.
  MapBundle one({64, 200, 512, 1, 8});
  ASSERT_TRUE(one.open(fx.path.c_str(), kCalib).ok());
  const BundleStatus full = one.prefetch(255, Eigen::Isometry3d::Identity(), 1.5, &region);
  EXPECT_EQ(full.error, BundleError::Capacity);
  EXPECT_NE(std::strstr(full.message, "patch bank cache full"), nullptr) << full.message;
  EXPECT_EQ(one.cached_patch_banks(), 1u);
  int with = 0, without = 0;
  for (const NodePose& np : region) {
    const CachedNode* c = one.node(np.node);
    ASSERT_NE(c, nullptr) << "every node still loads";
    if (c->patch_place == bundle::kNoPlace) continue;
    (c->patches ? with : without) += 1;
  }
  EXPECT_GT(with, 0);
  EXPECT_GT(without, 0);

  // Driving along with a few bank slots: the least recently used banks make way, and every region
  // node's place is at hand.
  MapBundle few({64, 200, 512, 8, 8});
  ASSERT_TRUE(few.open(fx.path.c_str(), kCalib).ok());
  for (std::uint32_t seed = 100; seed < 190; seed += 2) {
    const BundleStatus d = few.prefetch(seed, Eigen::Isometry3d::Identity(), 2.0, &region);
    ASSERT_TRUE(d.ok()) << d.message;
    EXPECT_LE(few.cached_patch_banks(), 8u);
    for (const NodePose& np : region) {
      const CachedNode* c = few.node(np.node);
      ASSERT_NE(c, nullptr);
      EXPECT_EQ(c->patches != nullptr, c->patch_place != bundle::kNoPlace) << np.node;
      if (c->patches) {
        EXPECT_EQ(c->patch_count, std::uint32_t(Fixture::bank_size(c->patch_place)));
      }
    }
  }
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
  MapBundle few_banks({64, 200, 512, 6, 5});  // banks evicted as it drives
  ASSERT_TRUE(b.open(fx.path.c_str(), kCalib).ok());
  ASSERT_TRUE(few_banks.open(fx.path.c_str(), kCalib).ok());
  BoundedVector<NodePose> region(512);
  FabMapQuery query(600, 4096, 256);  // the pod's init
  std::vector<std::uint32_t> words;
  {
    std::vector<SurfDescriptor> scratch;
    const auto lms = node_landmarks(42, fx.landmarks);
    landmark_words(fx.vocabulary.view(), lms.data(), lms.size(), scratch, words);
  }
  PlaceCandidate best[4];
  int found = 0;
  test::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (std::uint32_t seed = 0; seed < 200; seed += 3) {
    b.prefetch(seed, Eigen::Isometry3d::Identity(), 6.0, &region);
    few_banks.prefetch(seed, Eigen::Isometry3d::Identity(), 2.0, &region);
    VocabularyView v;
    PlaceIndexView x;
    if (b.place_recognition(v, x)) found = query.query(x, FabMapConfig{}, words.data(), int(words.size()), best, 4);
  }
  const bool verified = few_banks.verify_records().ok();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.count(), 0);
  EXPECT_TRUE(verified);
  ASSERT_EQ(found, 4);
  EXPECT_EQ(best[0].place, 42u);
  EXPECT_GT(b.cached_count(), 20u);
  EXPECT_GT(b.cached_patch_banks(), 3u);
  const CachedNode* c = b.node(region[0].node);
  ASSERT_NE(c, nullptr);
  EXPECT_NE(c->patches, nullptr);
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
  for (std::size_t cut : {std::size_t(20), sizeof h + 100, good.size() / 2, std::size_t(h.place_offset + 100), good.size() - 1}) {
    const BundleStatus s = open_bytes({good.begin(), good.begin() + long(cut)});
    EXPECT_EQ(s.error, BundleError::Truncated) << cut << ": " << s.message;
    EXPECT_NE(std::strstr(s.message, bad.c_str()), nullptr) << "the message names the file";
  }
  EXPECT_EQ(open_bytes(patched(30, 1)).error, BundleError::Checksum);  // header field
  EXPECT_EQ(open_bytes(patched(h.node_table_offset + 5, 4)).error, BundleError::Checksum);
  EXPECT_EQ(open_bytes(patched(h.graph_offset + 4000, 2)).error, BundleError::Checksum);
  for (std::uint16_t version : {std::uint16_t(bundle::kFormatVersion + 1), std::uint16_t(1), std::uint16_t(2), std::uint16_t(3)}) {
    // A newer format, one before the point cues, one before the patch detectors or one before place
    // recognition: refused as such, not as corruption.
    std::vector<char> v = good;
    bundle::Header n = h;
    n.format_version = version;
    n.header_crc = crc32(&n, offsetof(bundle::Header, header_crc));
    std::memcpy(v.data(), &n, sizeof n);
    const BundleStatus s = open_bytes(v);
    EXPECT_EQ(s.error, BundleError::Version) << s.message;
    EXPECT_NE(std::strstr(s.message, "dub4-map export"), nullptr) << "the message says how to rebuild: " << s.message;
    if (version == 2) {
      EXPECT_NE(std::strstr(s.message, "no patch detectors"), nullptr) << s.message;
    }
    if (version == 3) {
      EXPECT_NE(std::strstr(s.message, "no place recognition"), nullptr) << s.message;
    }
  }
  {  // The place-recognition section: a flipped byte in each part fails that part's checksum.
    const bundle::PlaceSectionLayout l = bundle::place_section_layout(h);
    const std::pair<std::uint64_t, const char*> parts[] = {{l.vocabulary + 70, "vocabulary checksum mismatch"},
                                                           {l.tree + 9, "Chow-Liu tree checksum mismatch"},
                                                           {l.place_begin + 13, "place words checksum mismatch"},
                                                           {l.place_words + 2, "place words checksum mismatch"},
                                                           {l.word_begin + 5, "inverted index checksum mismatch"},
                                                           {l.word_places + 21, "inverted index checksum mismatch"}};
    for (const auto& [at, what] : parts) {
      const BundleStatus s = open_bytes(patched(at, 1));
      EXPECT_EQ(s.error, BundleError::Checksum) << s.message;
      EXPECT_NE(std::strstr(s.message, what), nullptr) << s.message;
      EXPECT_NE(std::strstr(s.message, bad.c_str()), nullptr) << s.message;
    }
    // Bad contents under good checksums (a writer with a bug): the core checks name what is wrong.
    const auto rewritten = [&](std::uint64_t at, std::uint32_t value) {
      std::vector<char> v = good;
      std::memcpy(v.data() + at, &value, 4);
      const auto* base = reinterpret_cast<const std::uint8_t*>(v.data());
      return with_header(v, [&](bundle::Header& n) {
        n.vocabulary_crc = crc32(base + l.vocabulary, n.vocabulary_bytes);
        n.tree_crc = crc32(base + l.tree, n.tree_bytes);
        n.place_words_crc = crc32(base + l.place_begin, n.place_words_bytes);
        n.inverted_index_crc = crc32(base + l.word_begin, n.inverted_index_bytes);
      });
    };
    const std::pair<std::vector<char>, const char*> contents[] = {
        {rewritten(l.vocabulary + 64, 1u << 20), "vocabulary: "},      // the root's first child outside the array
        {rewritten(l.tree, 1u << 20), "Chow-Liu tree: "},                // word 0's parent outside the tree
        {rewritten(l.word_places, h.node_count), "place index: "},       // a posting to a place outside the map
        {rewritten(l.place_begin + 4 * 300, 0), "place index: "}};       // place 300's words begin before place 299's
    for (const auto& [bytes, what] : contents) {
      const BundleStatus s = open_bytes(bytes);
      EXPECT_EQ(s.error, BundleError::Corrupt) << s.message;
      EXPECT_NE(std::strstr(s.message, what), nullptr) << s.message;
    }
    // Section sizes that disagree with their counts, or a section that is not where the file ends.
    BundleStatus s = open_bytes(with_header(good, [](bundle::Header& n) { n.tree_bytes += 16; }));
    EXPECT_EQ(s.error, BundleError::Corrupt) << s.message;
    EXPECT_NE(std::strstr(s.message, "sizes do not match"), nullptr) << s.message;
    s = open_bytes(with_header(good, [](bundle::Header& n) { n.place_offset -= 16; }));
    EXPECT_EQ(s.error, BundleError::Corrupt) << s.message;
    s = open_bytes(with_header(good, [](bundle::Header& n) { n.vocab_node_count = 0; }));
    EXPECT_EQ(s.error, BundleError::Corrupt) << s.message;
    EXPECT_NE(std::strstr(s.message, "without a vocabulary"), nullptr) << s.message;
    EXPECT_FALSE(b.is_open());
  }
  {  // a version-2 bundle shorter than this version's header is still refused by its version
    std::vector<char> v(good.begin(), good.begin() + 104);
    const std::uint16_t two = 2;
    std::memcpy(v.data() + 8, &two, 2);
    EXPECT_EQ(open_bytes(v).error, BundleError::Version);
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
    MapBundle small_banks({64, 200, 512, 64, 4});  // places hold up to 5 detectors
    const BundleStatus s = small_banks.open(bad.c_str(), kCalib);
    EXPECT_EQ(s.error, BundleError::Capacity);
    EXPECT_NE(std::strstr(s.message, "5 patch detectors"), nullptr) << s.message;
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

TEST(BundleWriter, RefusesPlacesWithoutDetectorsAndDetectorsItCannotStore) {
  const std::string path = temp_path("refs");
  const auto lms = node_landmarks(0, 10);
  const auto bank = place_patches(0, 3);
  bundle::PatchRef to0, to1, outside;
  to0.place = 0, to1.place = 1, outside.place = 2;
  {  // node 1 references node 0, which holds no detectors
    BundleWriter w;
    ASSERT_TRUE(w.open(path, 1, kCalib, 1, 2).ok);
    ASSERT_TRUE(w.add_node(0, 0, lms.data(), lms.size()).ok);
    ASSERT_TRUE(w.add_node(0, 1, lms.data(), lms.size(), to0, nullptr, 0).ok);
    const Result r = w.finish({0, 0, 0}, {}, {});
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("node 1 references place 0, which holds no patch detectors"), std::string::npos) << r.message;
  }
  {
    BundleWriter w;
    ASSERT_TRUE(w.open(path, 1, kCalib, 1, 2).ok);
    const Result r = w.add_node(0, 0, lms.data(), lms.size(), outside, nullptr, 0);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("outside the map"), std::string::npos) << r.message;
  }
  {
    BundleWriter w;
    ASSERT_TRUE(w.open(path, 1, kCalib, 1, 2).ok);
    auto bad = bank;
    bad[2].X.x() = std::numeric_limits<float>::infinity();
    const Result r = w.add_node(0, 0, lms.data(), lms.size(), to0, bad.data(), bad.size());
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("patch landmark 2"), std::string::npos) << r.message;
  }
  {  // a forward reference is fine: node 0 uses node 1's detectors
    BundleWriter w;
    ASSERT_TRUE(w.open(path, 1, kCalib, 1, 2).ok);
    ASSERT_TRUE(w.add_node(0, 0, lms.data(), lms.size(), to1, nullptr, 0).ok);
    ASSERT_TRUE(w.add_node(0, 1, lms.data(), lms.size(), to1, bank.data(), bank.size()).ok);
    const Result r = w.finish({0, 0, 0}, {}, {});
    EXPECT_TRUE(r.ok) << r.message;
    MapBundle b({4, 16, 16, 2, 4});
    ASSERT_TRUE(b.open(path.c_str(), kCalib).ok());
    ASSERT_TRUE(b.verify_records().ok());
    EXPECT_EQ(b.header().patch_count, 3u);
    EXPECT_EQ(b.header().patch_place_count, 1u);
  }
  std::filesystem::remove(path);
}

TEST(BundleWriter, RefusesAPlaceIndexThatIsNotOverItsNodesAndVocabulary) {
  const std::string path = temp_path("places");
  const auto lms = node_landmarks(0, 40);
  const mapstore::PlaceVocabulary a = test::synthetic_vocabulary(4, 2, 1), b = test::synthetic_vocabulary(5, 2, 2);
  const PlaceIndex three = fixture_places(a, 3, 40), two = fixture_places(a, 2, 40);
  const auto attempt = [&](const PlaceSection& section) {
    BundleWriter w;
    EXPECT_TRUE(w.open(path, 1, kCalib, 1, 2).ok);
    for (std::uint32_t n = 0; n < 2; ++n) EXPECT_TRUE(w.add_node(0, n, lms.data(), lms.size()).ok);
    return w.finish({0, 0, 0}, {}, {}, &section);
  };
  Result r = attempt({a.view(), three.view()});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("the place index has 3 places, the bundle 2 nodes"), std::string::npos) << r.message;
  r = attempt({b.view(), two.view()});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("words, the vocabulary"), std::string::npos) << r.message;
  PlaceIndexView broken = two.view();
  std::vector<std::uint32_t> begin = two.place_begin;
  std::swap(begin[1], begin[2]);
  broken.place_begin = begin.data();
  r = attempt({a.view(), broken});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("place index: "), std::string::npos) << r.message;
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  r = attempt({a.view(), two.view()});
  ASSERT_TRUE(r.ok) << r.message;
  MapBundle bundle({4, 64, 16});
  ASSERT_TRUE(bundle.open(path.c_str(), kCalib).ok());
  VocabularyView v;
  PlaceIndexView x;
  ASSERT_TRUE(bundle.place_recognition(v, x));
  EXPECT_EQ(x.place_count, 2u);
  std::filesystem::remove(path);
}

TEST(BundleRecord, InconsistentPatchSectionsAreRefusedWithAReason) {
  const auto lms = node_landmarks(3, 40);
  const auto bank = place_patches(3, 4);
  bundle::PatchRef ref;
  ref.place = 9;
  std::vector<std::uint8_t> rec(bundle::max_record_bytes(lms.size(), bank.size()));
  std::size_t bytes = 0;
  ASSERT_TRUE(bundle::encode_record(3, lms.data(), lms.size(), ref, bank.data(), bank.size(), rec.data(), bytes));
  rec.resize(bytes);
  std::vector<MapLandmark> out(64);
  std::vector<PatchLandmark> patches(8);
  std::size_t n = 0, np = 0;
  bundle::PatchRef got;
  const char* why = "";
  ASSERT_TRUE(bundle::decode_record(rec.data(), rec.size(), 3, 10, out.data(), out.size(), n, got, np, why)) << why;
  EXPECT_EQ(n, 40u);
  EXPECT_EQ(np, 4u);
  EXPECT_EQ(got.place, 9u);
  ASSERT_TRUE(bundle::decode_record_patches(rec.data(), rec.size(), patches.data(), patches.size(), np, why)) << why;
  expect_same_patches(patches.data(), std::uint32_t(np), bank);
  const auto refused = [&](std::vector<std::uint8_t> r, std::uint32_t node_count = 10) {
    why = "";
    if (bundle::decode_record(r.data(), r.size(), 3, node_count, out.data(), out.size(), n, got, np, why) &&
        bundle::decode_record_patches(r.data(), r.size(), patches.data(), patches.size(), np, why))
      return std::string("accepted");
    return std::string(why);
  };
  EXPECT_EQ(refused(rec, 9), "place reference outside the map");
  const std::size_t ref_at = bundle::record_point_bytes({10, 10, 10, 10, 4}) - bundle::kPatchRefBytes;
  ASSERT_EQ(bundle::record_point_bytes({10, 10, 10, 10, 4}) + 2 * patch_entry_bytes(256) + 2 * patch_entry_bytes(256), rec.size());
  {
    auto r = rec;
    const float two = 2;
    std::memcpy(r.data() + ref_at + 4, &two, 4);  // R(0, 0)
    EXPECT_EQ(refused(r), "place transform is not rigid");
  }
  const std::size_t first_patch = ref_at + bundle::kPatchRefBytes;
  {
    auto r = rec;
    r[first_patch + 16] = 0;
    EXPECT_EQ(refused(r), "patch entry: bad cell counts");
    r = rec;
    r[r.size() - patch_entry_bytes(256) + 17] = 16;  // the last one 8 x 16: the entries no longer fill the record
    EXPECT_EQ(refused(r), "record size does not match its landmark counts");
    r = rec;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(r.data() + first_patch + 24, &nan, 4);  // bias
    EXPECT_EQ(refused(r), "a patch detector scale or bias that is not finite");
    r = rec;
    r.resize(r.size() - 1);
    EXPECT_EQ(refused(r), "patch entry cut short");
  }
  EXPECT_FALSE(bundle::decode_record_patches(rec.data(), rec.size(), patches.data(), 3, np, why));
  EXPECT_STREQ(why, "place has more patch detectors than the cache slot holds");
}

TEST(ExportBundle, CarriesTheHostMapsPatchBanksAndReferences) {
  const std::string db_path = temp_path("host") + ".db", out = temp_path("exported");
  std::vector<std::int64_t> ids;
  {
    MapDb db;
    ASSERT_TRUE(db.open(db_path, true).ok);
    ASSERT_TRUE(db.set_meta("calib_hash", "1234abcd5678ef00").ok);
    std::int64_t exp = 0;
    ASSERT_TRUE(db.begin_experience("e", "day", "test", exp).ok);
    for (int i = 0; i < 25; ++i) {
      std::int64_t id = 0;
      ASSERT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
      ASSERT_TRUE(db.put_landmarks(id, node_landmarks(std::uint32_t(i), 30)).ok);
      if (!ids.empty()) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translation().x() = 1;
        ASSERT_TRUE(db.add_edge(ids.back(), id, EdgeKind::Odometry, T, Eigen::Matrix<double, 6, 6>::Identity()).ok);
      }
      ids.push_back(id);
    }
    // Places at 0, 10 and 20; 20 references itself explicitly, 0 and 10 not at all; node 24 no place.
    for (int p : {0, 10, 20}) ASSERT_TRUE(db.put_patch_bank(ids[std::size_t(p)], place_patches(std::uint32_t(p), 3 + p / 10)).ok);
    for (int i = 1; i < 24; ++i) {
      if (i == 10) continue;
      const int p = i < 5 ? 0 : i < 15 ? 10 : 20;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation().x() = p - i;
      T.linear() = Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      ASSERT_TRUE(db.put_patch_ref(ids[std::size_t(i)], ids[std::size_t(p)], T).ok);
    }
    ASSERT_TRUE(db.commit_experience().ok);
  }
  MapDb db;
  ASSERT_TRUE(db.open(db_path, false).ok);
  ExportReport rep;
  const Result r = export_bundle(db, out, rep);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(rep.vocabulary_words, 0u) << "a map without a vocabulary exports without place recognition";
  EXPECT_EQ(rep.vocabulary_bytes + rep.tree_bytes + rep.place_words_bytes + rep.inverted_index_bytes, 0u);
  EXPECT_EQ(rep.patch_detectors, 3u + 4u + 5u);
  EXPECT_EQ(rep.patch_places, 3u);
  MapBundle b({32, 64, 64, 4, 8});
  ASSERT_TRUE(b.open(out.c_str(), kCalib).ok());
  EXPECT_EQ(b.header().patch_count, 12u);
  EXPECT_EQ(b.header().patch_place_count, 3u);
  EXPECT_EQ(b.header().max_node_patches, 5u);
  ASSERT_TRUE(b.verify_records().ok());
  ASSERT_TRUE(b.prefetch(12, Eigen::Isometry3d::Identity(), 30.0).ok());
  for (std::uint32_t i = 0; i < 25; ++i) {
    const CachedNode* c = b.node(i);
    ASSERT_NE(c, nullptr) << i;
    if (i == 24) {
      EXPECT_EQ(c->patch_place, bundle::kNoPlace);
      continue;
    }
    const std::uint32_t p = i < 5 ? 0 : i < 15 ? 10 : 20;
    ASSERT_EQ(c->patch_place, p) << i;  // bundle indices, in node id order
    expect_same_patches(c->patches, c->patch_count, place_patches(p, 3 + int(p) / 10));
    if (i == 0 || i == 10) {
      EXPECT_TRUE(c->T_node_place.isIdentity(0)) << "a place is its own place";
      continue;
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation().x() = double(p) - double(i);
    T.linear() = Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_EQ(c->T_node_place, T.matrix().topRows<3>().cast<float>()) << i;
  }
  {
    VocabularyView v;
    PlaceIndexView x;
    EXPECT_FALSE(b.place_recognition(v, x));
  }
  // With a vocabulary in the map: every node a place, its words those of its SURF landmarks.
  const mapstore::PlaceVocabulary vocab = test::synthetic_vocabulary(8, 2, 4);
  ASSERT_TRUE(db.put_vocabulary(vocab).ok);
  const Result with = export_bundle(db, out, rep);
  ASSERT_TRUE(with.ok) << with.message;
  const PlaceIndex truth = fixture_places(vocab, 25, 30);
  EXPECT_EQ(rep.vocabulary_words, vocab.vocabulary.word_count);
  EXPECT_EQ(rep.place_words, truth.place_words.size());
  EXPECT_EQ(rep.vocabulary_bytes, vocab.vocabulary.nodes.size() * sizeof(VocabNode));
  EXPECT_EQ(rep.tree_bytes, vocab.tree.size() * sizeof(ChowLiuNode));
  EXPECT_EQ(rep.place_words_bytes, (26 + truth.place_words.size()) * 4);
  EXPECT_EQ(rep.inverted_index_bytes, (vocab.vocabulary.word_count + 1 + truth.place_words.size()) * 4);
  {
    MapBundle pb({32, 64, 64, 4, 8});
    const BundleStatus s = pb.open(out.c_str(), kCalib);
    ASSERT_TRUE(s.ok()) << s.message;
    VocabularyView v;
    PlaceIndexView x;
    ASSERT_TRUE(pb.place_recognition(v, x));
    EXPECT_EQ(x.place_count, 25u);
    EXPECT_EQ(as_vector(x.place_begin, 26), truth.place_begin);
    EXPECT_EQ(as_vector(x.place_words, truth.place_words.size()), truth.place_words);
    EXPECT_EQ(as_vector(x.word_places, truth.word_places.size()), truth.word_places);
    EXPECT_EQ(rep.bytes, pb.header().file_bytes);
  }
  // A reference to a node without a bank (written behind MapDb's back) fails the export, named.
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db_path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, ("UPDATE patch_refs SET place = " + std::to_string(ids[3]) + " WHERE node = " +
                                 std::to_string(ids[4])).c_str(), nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(raw);
  }
  const Result bad = export_bundle(db, out + ".2", rep);
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.message.find("which holds no patch bank"), std::string::npos) << bad.message;
  EXPECT_FALSE(std::filesystem::exists(out + ".2"));
  for (const std::string& f : {db_path, db_path + "-wal", db_path + "-shm", out}) std::filesystem::remove(f);
}

// Issue 14: a corrupt node record is named in the fault report, the node and the check, once: the
// record is remembered and not read again, and the rest of the region still loads.
TEST(MapBundle, ACorruptRecordIsReportedOnceNamingTheNodeAndTheCheck) {
  Fixture fx;
  std::vector<char> bytes = read_all(fx.path);
  bundle::Header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  bundle::NodeEntry e;
  std::memcpy(&e, bytes.data() + h.node_table_offset + 105 * sizeof e, sizeof e);
  bytes[e.record_offset + e.record_bytes / 2] ^= 0x20;
  const std::string bad = temp_path("bad-record");
  write_all(bad, bytes);
  MapBundle b({64, 200, 512});
  ASSERT_TRUE(b.open(bad.c_str(), kCalib).ok()) << "records are checked when read, not at open";
  struct Seen {
    std::vector<std::uint32_t> nodes;
    std::vector<std::string> messages;
  } seen;
  b.set_record_fault_sink(
      [](void* ctx, std::uint32_t node, const BundleStatus& f) {
        static_cast<Seen*>(ctx)->nodes.push_back(node);
        static_cast<Seen*>(ctx)->messages.push_back(f.message);
      },
      &seen);
  BoundedVector<NodePose> region(512);
  for (int pass = 0; pass < 3; ++pass) {
    const BundleStatus s = b.prefetch(100, Eigen::Isometry3d::Identity(), 6.0, &region);
    if (pass == 0) EXPECT_EQ(s.error, BundleError::Checksum) << s.message;
    else EXPECT_TRUE(s.ok()) << "a known bad record is not read again: " << s.message;
  }
  ASSERT_EQ(seen.nodes.size(), 1u);
  EXPECT_EQ(seen.nodes[0], 105u);
  EXPECT_EQ(seen.messages[0], "node 105: record checksum mismatch");
  EXPECT_EQ(b.record_faults(), 1u);
  EXPECT_EQ(b.node(105), nullptr);
  EXPECT_NE(b.node(104), nullptr);
  EXPECT_NE(b.node(106), nullptr);
  std::filesystem::remove(bad);
}

// Issue 14: the bundle file truncated under an open bundle (a map "update" that rewrites the file in
// place). A read of the mapping past the new end raises SIGBUS: inside guarded() it becomes a damaged
// bundle naming the section and offset, and prefetch() finds the shrink by the file's size before
// reading. Nothing signals the process.
TEST(MapBundle, AFileTruncatedUnderTheMappingIsADamagedMapNotASignal) {
  Fixture fx;
  bundle::Header h;
  {
    const std::vector<char> bytes = read_all(fx.path);
    std::memcpy(&h, bytes.data(), sizeof h);
  }
  BoundedVector<NodePose> region(512);
  {  // SIGBUS in a guarded read of the graph
    MapBundle b({64, 200, 512});
    ASSERT_TRUE(b.open(fx.path.c_str(), kCalib).ok());
    ASSERT_TRUE(b.prefetch(100, Eigen::Isometry3d::Identity(), 6.0, &region).ok());
    std::filesystem::resize_file(fx.path, h.node_table_offset / 2);
    std::uint64_t sum = 0;
    const GraphView g = b.graph();
    const bool read = b.guarded([&] {
      for (std::uint32_t n = 0; n <= g.node_count; ++n) sum += g.offsets[n];
    });
    EXPECT_FALSE(read);
    EXPECT_TRUE(b.damaged());
    EXPECT_EQ(b.damage().error, BundleError::Truncated);
    EXPECT_NE(std::strstr(b.damage().message, "SIGBUS"), nullptr) << b.damage().message;
    EXPECT_NE(std::strstr(b.damage().message, "(graph)"), nullptr) << b.damage().message;
    EXPECT_FALSE(b.guarded([&] { sum += g.offsets[0]; })) << "a damaged bundle runs nothing";
    EXPECT_EQ(b.prefetch(100, Eigen::Isometry3d::Identity(), 6.0, &region).error, BundleError::Truncated);
    EXPECT_NE(b.node(100), nullptr) << "what was cached stays readable (it is not the mapping)";
    b.close();
    EXPECT_EQ(b.open(fx.path.c_str(), kCalib).error, BundleError::Truncated) << "and it is refused at the next open";
  }
  {  // prefetch sees the shrink first
    Fixture again;
    MapBundle b({64, 200, 512});
    ASSERT_TRUE(b.open(again.path.c_str(), kCalib).ok());
    std::filesystem::resize_file(again.path, h.file_bytes - 100);
    const BundleStatus s = b.prefetch(300, Eigen::Isometry3d::Identity(), 6.0, &region);
    EXPECT_EQ(s.error, BundleError::Truncated);
    EXPECT_NE(std::strstr(s.message, "shrank"), nullptr) << s.message;
    EXPECT_TRUE(b.damaged());
  }
}

// GCC says AddressSanitizer with __SANITIZE_ADDRESS__, clang 14 only through __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define DUB4_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DUB4_TEST_UNDER_ASAN 1
#endif
#endif

// A SIGBUS that is not a guarded read of a bundle's mapping is not swallowed: the process dies of it
// as it would without the handler (under AddressSanitizer, whose handler was there first, ASan
// reports it and exits 1).
TEST(MapBundleDeathTest, ASigbusOutsideAGuardStillEndsTheProcess) {
  GTEST_FLAG_SET(death_test_style, "fast");  // fork, no re-exec: under QEMU a re-exec needs binfmt
  Fixture fx;
  EXPECT_EXIT(
      {
        MapBundle b({64, 200, 512});
        if (!b.open(fx.path.c_str(), kCalib).ok()) std::exit(3);  // installs the handler
        const GraphView g = b.graph();
        std::filesystem::resize_file(fx.path, 100);
        volatile std::uint32_t x = g.offsets[g.node_count];  // unguarded
        (void)x;
        std::exit(0);
      },
#ifdef DUB4_TEST_UNDER_ASAN
      // ASan reports it, then exits 1 (gcc's default) or aborts (abort_on_error=1, scripts/sanitize.sh).
      [](int status) { return !(WIFEXITED(status) && WEXITSTATUS(status) == 0); }, "BUS");
#else
      testing::KilledBySignal(SIGBUS), "");
#endif
}
