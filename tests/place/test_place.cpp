// FAB-MAP in core/place: the vocabulary tree, the Chow-Liu tree and the inverted-index query, each
// against a slow reference written here from the definitions (Nistér & Stewénius 2006; Chow & Liu
// 1968; Cummins & Newman 2008 and 2011).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>
#include <set>
#include <utility>
#include <vector>

#include "core/common/splitmix64.h"
#include "core/place/chow_liu.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"
#include "tests/vo/alloc_counter.h"

namespace dub4 {
namespace {

double uniform(SplitMix64& rng) { return double(rng.next() >> 11) * (1.0 / 9007199254740992.0); }

// ---------------------------------------------------------------------------------------------
// Vocabulary.

int ref_distance2(const SurfDescriptor& a, const SurfDescriptor& b) {
  int s = 0;
  for (int i = 0; i < 64; ++i) {
    const int d = int(a.v[std::size_t(i)]) - int(b.v[std::size_t(i)]);
    s += d * d;
  }
  return s;
}

// The descent, scalar: nearest child by squared L2, ties to the lower index.
std::uint32_t ref_quantise(const std::vector<VocabNode>& nodes, const SurfDescriptor& d) {
  std::size_t i = 0;
  while (nodes[i].children > 0) {
    std::size_t best = nodes[i].first_child;
    int best_d = ref_distance2(d, nodes[best].centre);
    for (std::size_t c = nodes[i].first_child + 1; c < nodes[i].first_child + nodes[i].children; ++c) {
      const int dc = ref_distance2(d, nodes[c].centre);
      if (dc < best_d) {
        best_d = dc;
        best = c;
      }
    }
    i = best;
  }
  return nodes[i].word;
}

SurfDescriptor random_descriptor(SplitMix64& rng) {
  SurfDescriptor d;
  for (auto& x : d.v) x = std::int8_t(int(rng.next() % 255) - 127);
  return d;
}

// n descriptors around each of the given centres, noise uniform in [-spread, spread], clamped.
std::vector<SurfDescriptor> around(const std::vector<SurfDescriptor>& centres, int n, int spread, SplitMix64& rng) {
  std::vector<SurfDescriptor> out;
  for (int i = 0; i < n; ++i)
    for (const SurfDescriptor& c : centres) {
      SurfDescriptor d;
      for (std::size_t j = 0; j < 64; ++j)
        d.v[j] = std::int8_t(std::clamp(int(c.v[j]) + int(rng.next() % std::uint64_t(2 * spread + 1)) - spread, -127, 127));
      out.push_back(d);
    }
  return out;
}

TEST(Vocabulary, QuantiseMatchesAScalarReferenceDescent) {
  SplitMix64 rng(7);
  std::vector<SurfDescriptor> train(6000);
  for (auto& d : train) d = random_descriptor(rng);
  VocabularyParams params;
  params.branching = 5;
  params.depth = 3;
  params.iterations = 4;
  const Vocabulary voc = train_vocabulary(train.data(), train.size(), params);
  ASSERT_EQ(check_vocabulary(voc.view()), nullptr);
  EXPECT_EQ(voc.word_count, 125u);
  for (int i = 0; i < 3000; ++i) {
    const SurfDescriptor d = random_descriptor(rng);
    ASSERT_EQ(voc.view().quantise(d), ref_quantise(voc.nodes, d)) << i;
  }
  // The training descriptors too (near the centres, where the nearest child matters most).
  for (std::size_t i = 0; i < train.size(); i += 7) ASSERT_EQ(voc.view().quantise(train[i]), ref_quantise(voc.nodes, train[i]));
}

TEST(Vocabulary, QuantiseBreaksTiesToTheLowerChild) {
  // Root with three leaves; the descriptor is equidistant from leaves 1 and 2 (words 1 and 0).
  alignas(16) VocabNode nodes[4];
  nodes[0].first_child = 1;
  nodes[0].children = 3;
  nodes[1].centre.v.fill(50);
  nodes[1].word = 2;
  nodes[2].centre.v.fill(10);
  nodes[2].word = 1;
  nodes[3].centre.v.fill(-10);
  nodes[3].word = 0;
  const VocabularyView v{nodes, 4, 3};
  ASSERT_EQ(check_vocabulary(v), nullptr);
  SurfDescriptor d;  // all zero: distance 6400 to both +10 and -10
  EXPECT_EQ(v.quantise(d), 1u);
  d.v.fill(-1);
  EXPECT_EQ(v.quantise(d), 0u);
  d.v.fill(40);
  EXPECT_EQ(v.quantise(d), 2u);
}

TEST(Vocabulary, QuantiseWordsIsSortedUniqueAndAllocatesNothing) {
  SplitMix64 rng(3);
  std::vector<SurfDescriptor> train(4000);
  for (auto& d : train) d = random_descriptor(rng);
  VocabularyParams params;
  params.branching = 4;
  params.depth = 3;
  const Vocabulary voc = train_vocabulary(train.data(), train.size(), params);
  ASSERT_EQ(check_vocabulary(voc.view()), nullptr);
  std::vector<SurfDescriptor> frame(600);
  for (auto& d : frame) d = random_descriptor(rng);
  std::vector<std::uint32_t> out(frame.size());
  const VocabularyView view = voc.view();
  int n = 0;
  {
    test::AllocationScope scope;
    n = quantise_words(view, frame.data(), int(frame.size()), out.data());
    EXPECT_EQ(scope.count(), 0);
  }
  std::set<std::uint32_t> expected;
  for (const auto& d : frame) expected.insert(ref_quantise(voc.nodes, d));
  ASSERT_EQ(std::size_t(n), expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), out.begin()));
  EXPECT_EQ(quantise_words(view, frame.data(), 0, out.data()), 0);
}

TEST(Vocabulary, TrainingRecoversSeparatedClustersAndIsDeterministic) {
  // Three well separated groups, each of three well separated sub-clusters: branching 3, depth 2
  // must find exactly those nine clusters, every descriptor of a cluster in one word.
  SplitMix64 rng(11);
  std::vector<SurfDescriptor> centres;
  for (int g = 0; g < 3; ++g)
    for (int s = 0; s < 3; ++s) {
      SurfDescriptor c;
      for (std::size_t j = 0; j < 64; ++j) c.v[j] = 0;
      // Groups differ by 90 in 8 dimensions; sub-clusters by 40 in 8 others.
      for (std::size_t j = 0; j < 8; ++j) c.v[8 * std::size_t(g) + j] = 90;
      for (std::size_t j = 0; j < 8; ++j) c.v[32 + 8 * std::size_t(s) + j] = 40;
      centres.push_back(c);
    }
  const std::vector<SurfDescriptor> train = around(centres, 300, 6, rng);
  VocabularyParams params;
  params.branching = 3;
  params.depth = 2;
  params.seed = 5;
  const Vocabulary voc = train_vocabulary(train.data(), train.size(), params);
  ASSERT_EQ(check_vocabulary(voc.view()), nullptr);
  ASSERT_EQ(voc.word_count, 9u);
  ASSERT_EQ(voc.nodes.size(), 13u);
  // BFS layout: root, three internal nodes, nine leaves with words 0..8 in node order.
  EXPECT_EQ(voc.nodes[0].first_child, 1u);
  for (std::uint32_t i = 1; i <= 3; ++i) {
    EXPECT_EQ(voc.nodes[i].children, 3);
    EXPECT_EQ(voc.nodes[i].first_child, 4 + 3 * (i - 1));
  }
  for (std::uint32_t i = 4; i < 13; ++i) {
    EXPECT_EQ(voc.nodes[i].children, 0);
    EXPECT_EQ(voc.nodes[i].word, i - 4);
  }
  std::map<int, std::set<std::uint32_t>> words_of_cluster;
  for (std::size_t i = 0; i < train.size(); ++i) words_of_cluster[int(i % 9)].insert(voc.view().quantise(train[i]));
  std::set<std::uint32_t> all;
  for (const auto& [c, w] : words_of_cluster) {
    ASSERT_EQ(w.size(), 1u) << "cluster " << c << " split across words";
    all.insert(*w.begin());
  }
  EXPECT_EQ(all.size(), 9u);
  // Each leaf centre is its cluster's centre to within the rounding of the noise's mean.
  for (int c = 0; c < 9; ++c) {
    const std::uint32_t w = *words_of_cluster[c].begin();
    const VocabNode& leaf = voc.nodes[4 + w];
    EXPECT_LE(ref_distance2(leaf.centre, centres[std::size_t(c)]), 64) << c;
  }
  // Deterministic: the same input and seed give the same bytes.
  const Vocabulary again = train_vocabulary(train.data(), train.size(), params);
  ASSERT_EQ(again.nodes.size(), voc.nodes.size());
  EXPECT_EQ(std::memcmp(again.nodes.data(), voc.nodes.data(), voc.nodes.size() * sizeof(VocabNode)), 0);
}

TEST(Vocabulary, TrainingStopsAtSmallClustersAndRejectsBadParams) {
  SplitMix64 rng(2);
  std::vector<SurfDescriptor> train(30);
  for (auto& d : train) d = random_descriptor(rng);
  VocabularyParams params;
  params.branching = 4;
  params.depth = 3;
  params.min_cluster = 2;  // a node needs 8 descriptors to split
  const Vocabulary voc = train_vocabulary(train.data(), train.size(), params);
  ASSERT_EQ(check_vocabulary(voc.view()), nullptr);
  EXPECT_GE(voc.word_count, 4u);
  EXPECT_LT(voc.word_count, 30u);
  // All identical descriptors: nothing to split, a single leaf.
  std::vector<SurfDescriptor> same(100, train[0]);
  const Vocabulary one = train_vocabulary(same.data(), same.size(), params);
  ASSERT_EQ(check_vocabulary(one.view()), nullptr);
  EXPECT_EQ(one.word_count, 1u);
  EXPECT_EQ(one.view().quantise(train[3]), 0u);

  VocabularyParams bad = params;
  bad.branching = 1;
  EXPECT_TRUE(train_vocabulary(train.data(), train.size(), bad).nodes.empty());
  bad = params;
  bad.iterations = 0;
  EXPECT_TRUE(train_vocabulary(train.data(), train.size(), bad).nodes.empty());
  EXPECT_TRUE(train_vocabulary(train.data(), 0, params).nodes.empty());
  EXPECT_NE(check_vocabulary(Vocabulary{}.view()), nullptr);
}

TEST(Vocabulary, CheckRejectsMalformedTrees) {
  alignas(16) VocabNode good[4];
  good[0].first_child = 1;
  good[0].children = 3;
  for (int i = 1; i < 4; ++i) good[i].word = std::uint32_t(i - 1);
  ASSERT_EQ(check_vocabulary({good, 4, 3}), nullptr);
  const auto broken = [&](auto edit, std::uint32_t nodes = 4, std::uint32_t words = 3) {
    alignas(16) VocabNode n[4];
    std::copy(good, good + 4, n);
    edit(n);
    return check_vocabulary({n, nodes, words});
  };
  EXPECT_NE(broken([](VocabNode*) {}, 4, 0), nullptr);                        // no words
  EXPECT_NE(broken([](VocabNode*) {}, 4, 5), nullptr);                        // more words than nodes
  EXPECT_NE(broken([](VocabNode*) {}, 3, 3), nullptr);                        // children outside
  EXPECT_NE(broken([](VocabNode* n) { n[3].word = 3; }), nullptr);            // word >= word_count
  EXPECT_NE(broken([](VocabNode* n) { n[3].word = 1; }), nullptr);            // duplicate word
  EXPECT_NE(broken([](VocabNode* n) { n[0].first_child = 0; }), nullptr);     // child before parent
  EXPECT_NE(broken([](VocabNode* n) { n[0].children = 2; }), nullptr);        // node 3 unreached
  EXPECT_NE(broken([](VocabNode* n) {                                        // node 3 reached twice
              n[0].children = 2;
              n[1].first_child = 3;
              n[1].children = 1;
              n[2].first_child = 3;
              n[2].children = 1;
            }),
            nullptr);
  EXPECT_NE(check_vocabulary({nullptr, 4, 3}), nullptr);
  // Misaligned nodes.
  alignas(16) unsigned char raw[sizeof(VocabNode) * 5];
  std::memcpy(raw + 8, good, sizeof(good));
  EXPECT_NE(check_vocabulary({reinterpret_cast<const VocabNode*>(raw + 8), 4, 3}), nullptr);
}

// ---------------------------------------------------------------------------------------------
// A tree-structured word model to sample bags from: parent[q] < q for every non-root word, so
// 0..W-1 is a topological order.

struct TreeModel {
  std::vector<std::uint32_t> parent;
  std::vector<double> p1, p0;  // p(z_q = 1 | z_parent = 1 / 0); a root's p1 is its marginal
  std::vector<std::uint32_t> sample(SplitMix64& rng) const {
    std::vector<std::uint8_t> z(parent.size());
    std::vector<std::uint32_t> bag;
    for (std::size_t q = 0; q < parent.size(); ++q) {
      const double p = parent[q] == q ? p1[q] : (z[parent[q]] ? p1[q] : p0[q]);
      z[q] = uniform(rng) < p;
      if (z[q]) bag.push_back(std::uint32_t(q));
    }
    return bag;
  }
};

std::set<std::pair<std::uint32_t, std::uint32_t>> edges(const std::vector<std::uint32_t>& parent) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> e;
  for (std::uint32_t q = 0; q < parent.size(); ++q)
    if (parent[q] != q) e.insert({std::min(q, parent[q]), std::max(q, parent[q])});
  return e;
}

TEST(ChowLiu, RecoversTheEdgesOfATreeItWasSampledFrom) {
  // 14 words, a branching tree with strong dependencies, one edge anti-correlated (the child
  // appears almost exactly when its parent does not: those two words rarely co-occur).
  TreeModel m;
  m.parent = {0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 5, 6, 6, 9};
  m.p1 = {0.4, 0.8, 0.7, 0.85, 0.75, 0.8, 0.9, 0.8, 0.7, 0.85, 0.8, 0.75, 0.05, 0.8};
  m.p0 = {0.4, 0.1, 0.15, 0.05, 0.1, 0.1, 0.05, 0.1, 0.1, 0.05, 0.1, 0.1, 0.9, 0.1};
  SplitMix64 rng(42);
  std::vector<std::vector<std::uint32_t>> bags(20000);
  for (auto& b : bags) b = m.sample(rng);
  // Duplicates and order must not matter.
  bags[5].push_back(bags[5].empty() ? 0 : bags[5][0]);
  std::reverse(bags[6].begin(), bags[6].end());
  const std::vector<ChowLiuNode> tree = learn_chow_liu(bags, 14);
  ASSERT_EQ(tree.size(), 14u);
  ASSERT_EQ(check_chow_liu(tree.data(), 14), nullptr);
  std::vector<std::uint32_t> learned(14);
  for (std::uint32_t q = 0; q < 14; ++q) learned[q] = tree[q].parent;
  EXPECT_EQ(edges(learned), edges(m.parent));
  EXPECT_EQ(tree[0].parent, 0u);  // rooted at word 0
  // Marginals and conditionals against the sample's own frequencies (smoothing 0.5 of 20000).
  std::vector<double> freq(14, 0);
  for (const auto& b : bags) {
    std::set<std::uint32_t> s(b.begin(), b.end());
    for (std::uint32_t w : s) freq[w] += 1.0 / double(bags.size());
  }
  for (std::uint32_t q = 0; q < 14; ++q) EXPECT_NEAR(tree[q].p, freq[q], 1e-4) << q;
  // Word 12 given word 6 (its true parent, recovered above): anti-correlated.
  EXPECT_LT(tree[12].p_given_parent, 0.1f);
  EXPECT_GT(tree[12].p_given_no_parent, 0.8f);
  // Deterministic.
  const std::vector<ChowLiuNode> again = learn_chow_liu(bags, 14);
  EXPECT_EQ(std::memcmp(again.data(), tree.data(), tree.size() * sizeof(ChowLiuNode)), 0);
}

TEST(ChowLiu, SmoothedProbabilitiesAndBadInput) {
  // Word 2 never appears, word 1 always: smoothing keeps everything inside (0, 1).
  std::vector<std::vector<std::uint32_t>> bags = {{0, 1}, {1}, {1, 0}, {1}};
  ChowLiuParams params;
  params.smoothing = 0.5;
  const auto tree = learn_chow_liu(bags, 3, params);
  ASSERT_EQ(tree.size(), 3u);
  ASSERT_EQ(check_chow_liu(tree.data(), 3), nullptr);
  EXPECT_FLOAT_EQ(tree[0].p, 2.5f / 5.0f);
  EXPECT_FLOAT_EQ(tree[1].p, 4.5f / 5.0f);
  EXPECT_FLOAT_EQ(tree[2].p, 0.5f / 5.0f);
  EXPECT_TRUE(learn_chow_liu({{0, 3}}, 3).empty());  // id >= word_count
  params.smoothing = 0;
  EXPECT_TRUE(learn_chow_liu(bags, 3, params).empty());
  EXPECT_TRUE(learn_chow_liu(bags, 0).empty());
  // No bags at all: still a tree, every probability 1/2.
  const auto empty = learn_chow_liu({}, 4);
  ASSERT_EQ(check_chow_liu(empty.data(), 4), nullptr);
  EXPECT_FLOAT_EQ(empty[3].p, 0.5f);
}

TEST(ChowLiu, CheckRejectsMalformedTrees) {
  std::vector<ChowLiuNode> t(4, ChowLiuNode{0, 0.3f, 0.5f, 0.2f});
  t[2].parent = 1;
  t[3].parent = 2;
  ASSERT_EQ(check_chow_liu(t.data(), 4), nullptr);
  auto bad = t;
  bad[3].parent = 4;
  EXPECT_NE(check_chow_liu(bad.data(), 4), nullptr);
  bad = t;
  bad[1].parent = 3;  // 1 -> 3 -> 2 -> 1
  EXPECT_NE(check_chow_liu(bad.data(), 4), nullptr);
  bad = t;
  bad[2].p = 0;
  EXPECT_NE(check_chow_liu(bad.data(), 4), nullptr);
  bad = t;
  bad[2].p_given_parent = 1;
  EXPECT_NE(check_chow_liu(bad.data(), 4), nullptr);
  bad = t;
  bad[2].p_given_no_parent = std::nanf("");
  EXPECT_NE(check_chow_liu(bad.data(), 4), nullptr);
  EXPECT_NE(check_chow_liu(nullptr, 4), nullptr);
  EXPECT_NE(check_chow_liu(t.data(), 0), nullptr);
  // A forest (two roots) is a valid tree set.
  bad = t;
  bad[2].parent = 2;
  EXPECT_EQ(check_chow_liu(bad.data(), 4), nullptr);
}

// ---------------------------------------------------------------------------------------------
// FAB-MAP: the exhaustive model, every word of every place.

struct Exhaustive {
  const std::vector<ChowLiuNode>& tree;
  FabMapConfig cfg;

  double pz_given_e(int z, int e) const {
    const double p = e ? cfg.p_detect : cfg.p_false;
    return z ? p : 1 - p;
  }
  // p(z_q | z_parent, L) with p(e_q = 1 | L) = a.
  double f(std::uint32_t q, int z, int zp, double a) const {
    const ChowLiuNode& t = tree[q];
    double sum = 0;
    for (int e = 0; e < 2; ++e) {
      double p;
      if (cfg.model == PlaceModel::NaiveBayes || t.parent == q) {
        p = pz_given_e(z, e);
      } else {
        // p(z | e, zp) proportional to p(z | e) p(z | zp) / p(z), normalised over z.
        const auto un = [&](int s) {
          const double c = zp ? t.p_given_parent : t.p_given_no_parent, marginal = t.p;
          const double pc = s ? c : 1 - c, pm = s ? marginal : 1 - marginal;
          return pz_given_e(s, e) * pc / pm;
        };
        p = un(z) / (un(0) + un(1));
      }
      sum += (e ? a : 1 - a) * p;
    }
    return sum;
  }
  // p(e_q = 1 | the place observed o once), prior the marginal.
  double appearance(std::uint32_t q, int o) const {
    const double pi = tree[q].p;
    const double yes = pz_given_e(o, 1) * pi, no = pz_given_e(o, 0) * (1 - pi);
    return yes / (yes + no);
  }
  // The unseen place: the appearance whose expected observation, p_detect e + p_false (1 - e), is
  // the word's training frequency (as near as [0, 1] allows).
  double new_place_appearance(std::uint32_t q) const {
    return std::clamp((double(tree[q].p) - cfg.p_false) / (cfg.p_detect - cfg.p_false), 0.0, 1.0);
  }
  double log_likelihood(const std::vector<std::uint8_t>& z, const std::vector<std::uint8_t>* place) const {
    double s = 0;
    for (std::uint32_t q = 0; q < tree.size(); ++q) {
      const int zp = tree[q].parent == q ? 0 : z[tree[q].parent];
      const double a = place ? appearance(q, (*place)[q]) : new_place_appearance(q);
      s += std::log(f(q, z[q], zp, a));
    }
    return s;
  }
};

std::vector<std::uint8_t> indicator(const std::vector<std::uint32_t>& words, std::size_t W) {
  std::vector<std::uint8_t> z(W, 0);
  for (std::uint32_t w : words)
    if (w < W) z[w] = 1;
  return z;
}

// A random tree model over W words with skewed marginals and real dependencies.
TreeModel random_model(std::uint32_t W, double mean_words, SplitMix64& rng) {
  TreeModel m;
  m.parent.resize(W);
  m.p1.resize(W);
  m.p0.resize(W);
  std::vector<double> marg(W);
  double total = 0;
  for (std::uint32_t q = 0; q < W; ++q) total += marg[q] = 1.0 / std::pow(double(q) + 3.0, 0.7);
  for (std::uint32_t q = 0; q < W; ++q) marg[q] = std::min(0.6, marg[q] * mean_words / total);
  for (std::uint32_t q = 0; q < W; ++q) {
    if (q == 0) {
      m.parent[q] = 0;
      m.p1[q] = m.p0[q] = marg[q];
      continue;
    }
    // Parents among the more frequent words, so p(child | parent) <= 1 stays consistent.
    const std::uint32_t p = std::uint32_t(rng.next() % std::min<std::uint64_t>(q, 1 + q / 2));
    m.parent[q] = p;
    const double r = 0.3 + 0.65 * uniform(rng);  // dependence strength
    m.p1[q] = std::min(0.95, r * marg[q] / marg[p] + (1 - r) * marg[q]);
    m.p0[q] = std::max(0.0005, (marg[q] - m.p1[q] * marg[p]) / (1 - marg[p]));
  }
  return m;
}

struct World {
  std::uint32_t W;
  TreeModel model;
  std::vector<ChowLiuNode> tree;
  std::vector<std::vector<std::uint32_t>> places;
  PlaceIndex index;
};

World make_world(std::uint32_t W, std::uint32_t P, double mean_words, std::uint64_t seed) {
  World w;
  w.W = W;
  SplitMix64 rng(seed);
  w.model = random_model(W, mean_words, rng);
  std::vector<std::vector<std::uint32_t>> train(3000);
  for (auto& b : train) b = w.model.sample(rng);
  w.tree = learn_chow_liu(train, W);
  for (std::uint32_t p = 0; p < P; ++p) w.places.push_back(w.model.sample(rng));
  w.index = build_place_index(w.tree, W, w.places);
  return w;
}

// The place re-observed: each word kept with probability keep, plus a few random extra words.
std::vector<std::uint32_t> reobserve(const std::vector<std::uint32_t>& words, double keep, int extra, std::uint32_t W,
                                     SplitMix64& rng) {
  std::vector<std::uint32_t> out;
  for (std::uint32_t w : words)
    if (uniform(rng) < keep) out.push_back(w);
  for (int i = 0; i < extra; ++i) out.push_back(std::uint32_t(rng.next() % W));
  return out;
}

void expect_matches_exhaustive(const World& w, const FabMapConfig& cfg, const std::vector<std::uint32_t>& query,
                               FabMapQuery& fm, const char* what) {
  const PlaceIndexView view = w.index.view();
  const std::uint32_t P = view.place_count;
  const Exhaustive ex{w.tree, cfg};
  const std::vector<std::uint8_t> z = indicator(query, w.W);
  std::vector<double> ll(P);
  for (std::uint32_t p = 0; p < P; ++p) {
    const std::vector<std::uint8_t> o = indicator(w.places[p], w.W);
    ll[p] = ex.log_likelihood(z, &o);
  }
  const double ll_new = ex.log_likelihood(z, nullptr);
  // The reference posterior.
  double top = ll_new + std::log(cfg.p_new_place);
  for (double l : ll) top = std::max(top, l + std::log((1 - cfg.p_new_place) / P));
  double sum = std::exp(ll_new + std::log(cfg.p_new_place) - top);
  for (double l : ll) sum += std::exp(l + std::log((1 - cfg.p_new_place) / P) - top);
  const double log_norm = top + std::log(sum);
  std::vector<std::uint32_t> rank(P);
  std::iota(rank.begin(), rank.end(), 0u);
  std::sort(rank.begin(), rank.end(), [&](std::uint32_t a, std::uint32_t b) { return ll[a] > ll[b] || (ll[a] == ll[b] && a < b); });

  std::vector<PlaceCandidate> out(P + 3);
  double p_new = -1;
  const int n = fm.query(view, cfg, query.data(), int(query.size()), out.data(), int(P + 3), &p_new);
  ASSERT_EQ(n, int(P)) << what;
  const double ref = ll[rank[0]];
  const double got = out[0].log_likelihood;
  std::set<std::uint32_t> seen;
  for (std::uint32_t i = 0; i < P; ++i) {
    seen.insert(out[i].place);
    // The same log-likelihood differences, and the same order (places whose exhaustive scores
    // differ by less than rounding may swap).
    EXPECT_NEAR(out[i].log_likelihood - got, ll[out[i].place] - ref, 1e-8) << what << " rank " << i;
    if (i + 1 < P) {
      EXPECT_GE(ll[out[i].place], ll[out[i + 1].place] - 1e-9) << what << " rank " << i;
    }
    EXPECT_NEAR(out[i].probability, std::exp(ll[out[i].place] + std::log((1 - cfg.p_new_place) / P) - log_norm), 1e-9)
        << what << " rank " << i;
  }
  EXPECT_EQ(seen.size(), std::size_t(P)) << what;
  if (P > 1 && ll[rank[0]] - ll[rank[1]] > 1e-9) {
    EXPECT_EQ(out[0].place, rank[0]) << what;
  }
  EXPECT_NEAR(p_new, std::exp(ll_new + std::log(cfg.p_new_place) - log_norm), 1e-9) << what;
  // New place against the best place: the same difference as in the exhaustive model, shown
  // through the posterior's ratio.
  if (out[0].probability > 1e-300 && p_new > 1e-300) {
    EXPECT_NEAR(std::log(p_new / out[0].probability), ll_new - ref + std::log(cfg.p_new_place * P / (1 - cfg.p_new_place)), 1e-7)
        << what;
  }
  // A short top-k is the head of the full ranking.
  std::vector<PlaceCandidate> head(5);
  const int nh = fm.query(view, cfg, query.data(), int(query.size()), head.data(), 5, nullptr);
  ASSERT_EQ(nh, std::min(5, int(P)));
  for (int i = 0; i < nh; ++i) {
    EXPECT_EQ(head[std::size_t(i)].place, out[std::size_t(i)].place) << what;
    EXPECT_EQ(head[std::size_t(i)].log_likelihood, out[std::size_t(i)].log_likelihood) << what;
  }
}

TEST(FabMap, InvertedIndexEqualsTheExhaustiveModel) {
  World w = make_world(80, 60, 12, 1);
  ASSERT_EQ(check_place_index(w.index.view()), nullptr);
  // A place with no words and two identical places: defaults, ties and untouched places.
  w.places.push_back({});
  w.places.push_back(w.places[3]);
  w.index = build_place_index(w.tree, w.W, w.places);
  ASSERT_EQ(check_place_index(w.index.view()), nullptr);
  FabMapQuery fm(200, 100, 128);
  SplitMix64 rng(9);
  for (PlaceModel model : {PlaceModel::FabMap, PlaceModel::NaiveBayes})
    for (double pf : {0.005, 0.0, 0.05}) {
      FabMapConfig cfg;
      cfg.model = model;
      cfg.p_false = pf;
      cfg.p_detect = pf == 0.05 ? 0.6 : 0.39;
      cfg.p_new_place = pf == 0.0 ? 0.5 : 0.1;
      const std::string tag = std::string(model == PlaceModel::FabMap ? "fabmap" : "naive") + " pf " + std::to_string(pf);
      expect_matches_exhaustive(w, cfg, {}, fm, (tag + " empty query").c_str());
      for (int t = 0; t < 12; ++t) {
        std::vector<std::uint32_t> q = t < 6 ? reobserve(w.places[std::size_t(t * 7)], 0.7, 3, w.W, rng) : w.model.sample(rng);
        q.push_back(q.empty() ? 1 : q[0]);  // a duplicate
        q.push_back(w.W + 5);               // an id outside the vocabulary
        std::reverse(q.begin(), q.end());
        expect_matches_exhaustive(w, cfg, q, fm, (tag + " query " + std::to_string(t)).c_str());
      }
    }
  // Every word observed.
  std::vector<std::uint32_t> all(w.W);
  std::iota(all.begin(), all.end(), 0u);
  expect_matches_exhaustive(w, FabMapConfig{}, all, fm, "all words");
}

// Whether query() scores this query densely (postings of its words and their tree children >= places)
// or through the touched list: the rule fabmap.cpp uses, here only to make sure both paths are tested.
bool scored_densely(const World& w, const FabMapConfig& cfg, const std::vector<std::uint32_t>& query) {
  std::set<std::uint32_t> s;
  for (std::uint32_t q : query)
    if (q < w.W) s.insert(q);
  if (cfg.model == PlaceModel::FabMap)
    for (std::uint32_t c = 0; c < w.W; ++c)
      if (w.tree[c].parent != c && s.count(w.tree[c].parent)) s.insert(c);
  std::size_t visits = 0;
  for (std::uint32_t q : s) visits += w.index.word_begin[q + 1] - w.index.word_begin[q];
  return visits >= w.places.size();
}

TEST(FabMap, InvertedIndexEqualsTheExhaustiveModelOnSparseAndDenseQueries) {
  // Many places with few, mostly rare words: short queries touch a few places (the touched list,
  // untouched places reached through the default order), long ones most of them (dense scoring).
  World w = make_world(400, 300, 5, 21);
  ASSERT_EQ(check_place_index(w.index.view()), nullptr);
  FabMapQuery fm(300, 400, 400);
  SplitMix64 rng(13);
  int dense = 0, sparse = 0;
  for (PlaceModel model : {PlaceModel::FabMap, PlaceModel::NaiveBayes}) {
    FabMapConfig cfg;
    cfg.model = model;
    for (int t = 0; t < 30; ++t) {
      std::vector<std::uint32_t> q;
      if (t % 3 == 0) {
        for (int i = 0; i < 1 + t / 3; ++i) q.push_back(std::uint32_t(200 + rng.next() % 200));  // rare words
      } else if (t % 3 == 1) {
        q = reobserve(w.places[std::size_t(t * 9)], 0.8, 1, w.W, rng);
      } else {
        for (int i = 0; i < 8; ++i) {
          const auto more = w.model.sample(rng);
          q.insert(q.end(), more.begin(), more.end());
        }
      }
      (scored_densely(w, cfg, q) ? dense : sparse) += 1;
      expect_matches_exhaustive(w, cfg, q, fm, ("sparse/dense query " + std::to_string(t)).c_str());
    }
  }
  EXPECT_GE(dense, 10);
  EXPECT_GE(sparse, 10);
}

TEST(FabMap, QueryDoesNotDependOnWordOrderAndIsDeterministic) {
  const World w = make_world(200, 100, 25, 2);
  FabMapQuery a(100, 200, 64), b(100, 200, 64);
  SplitMix64 rng(4);
  std::vector<std::uint32_t> q = reobserve(w.places[10], 0.8, 2, w.W, rng);
  std::vector<std::uint32_t> r(q.rbegin(), q.rend());
  std::vector<PlaceCandidate> oa(10), ob(10);
  double na = 0, nb = 0;
  ASSERT_EQ(a.query(w.index.view(), FabMapConfig{}, q.data(), int(q.size()), oa.data(), 10, &na), 10);
  ASSERT_EQ(b.query(w.index.view(), FabMapConfig{}, r.data(), int(r.size()), ob.data(), 10, &nb), 10);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(oa[std::size_t(i)].place, ob[std::size_t(i)].place);
    EXPECT_EQ(oa[std::size_t(i)].log_likelihood, ob[std::size_t(i)].log_likelihood);
    EXPECT_EQ(oa[std::size_t(i)].probability, ob[std::size_t(i)].probability);
  }
  EXPECT_EQ(na, nb);
}

TEST(FabMap, OwnWordsRankFirstAndUnseenPlacesAreNew) {
  const World w = make_world(1000, 400, 60, 3);
  ASSERT_EQ(check_place_index(w.index.view()), nullptr);
  FabMapQuery fm(400, 1000, 512);
  SplitMix64 rng(5);
  for (PlaceModel model : {PlaceModel::FabMap, PlaceModel::NaiveBayes}) {
    FabMapConfig cfg;
    cfg.model = model;
    int first = 0, first_noisy = 0, tried = 0;
    double worst_own_pnew = 0;
    std::vector<PlaceCandidate> out(3);
    double p_new = 0;
    for (std::uint32_t p = 0; p < 400; p += 4) {
      if (w.places[p].size() < 20) continue;
      ++tried;
      ASSERT_EQ(fm.query(w.index.view(), cfg, w.places[p].data(), int(w.places[p].size()), out.data(), 3, &p_new), 3);
      first += out[0].place == p;
      worst_own_pnew = std::max(worst_own_pnew, p_new);
      const auto noisy = reobserve(w.places[p], 0.6, 5, w.W, rng);
      ASSERT_EQ(fm.query(w.index.view(), cfg, noisy.data(), int(noisy.size()), out.data(), 3, &p_new), 3);
      first_noisy += out[0].place == p;
    }
    ASSERT_GT(tried, 50);
    EXPECT_EQ(first, tried);
    EXPECT_GE(first_noisy, tried * 9 / 10);
    EXPECT_LT(worst_own_pnew, 1e-3);
    // Fresh samples of the same world: places the map has never seen.
    int fresh_new = 0;
    for (int t = 0; t < 50; ++t) {
      const auto q = w.model.sample(rng);
      ASSERT_EQ(fm.query(w.index.view(), cfg, q.data(), int(q.size()), out.data(), 3, &p_new), 3);
      fresh_new += p_new > 0.9;
    }
    // Naive Bayes counts a wrong place's correlated common words as independent evidence, so it is
    // fooled more often (34 of 50 here against FAB-MAP's 48).
    EXPECT_GE(fresh_new, model == PlaceModel::FabMap ? 45 : 25) << (model == PlaceModel::FabMap ? "fabmap" : "naive");
  }
}

TEST(FabMap, NaiveBayesDiffersOnCorrelatedWords) {
  // Words 1..5 almost always appear with word 0 (one object seen as six words); words 6 and 7 are
  // independent of everything. Place 0 saw the correlated burst, place 1 the two independent
  // words. A query seeing all eight words: naive Bayes counts the burst as six pieces of evidence
  // and prefers place 0; the Chow-Liu tree knows 1..5 follow from 0 and prefers place 1.
  const std::uint32_t W = 10;
  std::vector<ChowLiuNode> tree(W);
  tree[0] = {0, 0.1f, 0.1f, 0.1f};
  for (std::uint32_t q = 1; q <= 5; ++q) tree[q] = {0, 0.1f * 0.98f + 0.9f * 0.002f, 0.98f, 0.002f};
  for (std::uint32_t q = 6; q < W; ++q) tree[q] = {9, 0.1f, 0.1f, 0.1f};
  tree[9] = {0, 0.1f, 0.1f, 0.1f};
  ASSERT_EQ(check_chow_liu(tree.data(), W), nullptr);
  const PlaceIndex index = build_place_index(tree, W, {{0, 1, 2, 3, 4, 5}, {6, 7}, {8}});
  ASSERT_EQ(check_place_index(index.view()), nullptr);
  const std::vector<std::uint32_t> q = {0, 1, 2, 3, 4, 5, 6, 7};
  FabMapQuery fm(3, W, 16);
  PlaceCandidate out[3];
  FabMapConfig cfg;
  cfg.model = PlaceModel::NaiveBayes;
  ASSERT_EQ(fm.query(index.view(), cfg, q.data(), 8, out, 3), 3);
  EXPECT_EQ(out[0].place, 0u);
  const double naive_gap = out[0].log_likelihood - out[1].log_likelihood;
  cfg.model = PlaceModel::FabMap;
  ASSERT_EQ(fm.query(index.view(), cfg, q.data(), 8, out, 3), 3);
  EXPECT_EQ(out[0].place, 1u);
  EXPECT_GT(naive_gap, 0);
}

TEST(FabMap, QueryAllocatesNothing) {
  const World w = make_world(500, 300, 40, 6);
  FabMapQuery fm(300, 500, 256);
  std::vector<PlaceCandidate> out(10);
  SplitMix64 rng(8);
  std::vector<std::vector<std::uint32_t>> queries;
  for (int i = 0; i < 20; ++i) queries.push_back(reobserve(w.places[std::size_t(i * 11)], 0.7, 4, w.W, rng));
  for (std::uint32_t i = 0; i < 5; ++i) queries.push_back({480 + i, 490 - i});  // rare words: the touched-list path
  int sparse = 0;
  for (const auto& q : queries) sparse += !scored_densely(w, FabMapConfig{}, q);
  EXPECT_GE(sparse, 3);
  FabMapConfig naive;
  naive.model = PlaceModel::NaiveBayes;
  test::AllocationScope scope;
  double p_new = 0;
  for (const auto& q : queries) {
    // The first query of each config prepares (per-place defaults, their order): also allocation-free.
    EXPECT_EQ(fm.query(w.index.view(), FabMapConfig{}, q.data(), int(q.size()), out.data(), 10, &p_new), 10);
    EXPECT_EQ(fm.query(w.index.view(), naive, q.data(), int(q.size()), out.data(), 10, &p_new), 10);
  }
  EXPECT_EQ(scope.count(), 0);
}

TEST(FabMap, CapacitiesAndConfigAreChecked) {
  const World w = make_world(100, 50, 10, 7);
  std::vector<PlaceCandidate> out(4);
  const std::vector<std::uint32_t> q = {1, 2, 3, 4, 5};
  FabMapQuery small_places(49, 100, 16), small_vocab(50, 99, 16), small_query(50, 100, 4), ok(50, 100, 5);
  EXPECT_EQ(small_places.query(w.index.view(), FabMapConfig{}, q.data(), 5, out.data(), 4), -1);
  EXPECT_EQ(small_vocab.query(w.index.view(), FabMapConfig{}, q.data(), 5, out.data(), 4), -1);
  EXPECT_EQ(small_query.query(w.index.view(), FabMapConfig{}, q.data(), 5, out.data(), 4), -1);
  EXPECT_EQ(ok.query(w.index.view(), FabMapConfig{}, q.data(), 5, out.data(), 4), 4);
  // Duplicates and foreign ids do not count against max_query_words.
  const std::vector<std::uint32_t> dup = {1, 1, 2, 3, 4, 5, 5, 500};
  EXPECT_EQ(ok.query(w.index.view(), FabMapConfig{}, dup.data(), 8, out.data(), 4), 4);
  EXPECT_EQ(ok.query(w.index.view(), FabMapConfig{}, q.data(), 5, out.data(), 0), 0);
  // After a failed query the next one still works (no marks left behind).
  std::vector<std::uint32_t> many(6);
  std::iota(many.begin(), many.end(), 10u);
  EXPECT_EQ(ok.query(w.index.view(), FabMapConfig{}, many.data(), 6, out.data(), 4), -1);
  PlaceCandidate again[4];
  EXPECT_EQ(ok.query(w.index.view(), FabMapConfig{}, q.data(), 5, again, 4), 4);
  FabMapQuery fresh(50, 100, 5);
  PlaceCandidate ref[4];
  EXPECT_EQ(fresh.query(w.index.view(), FabMapConfig{}, q.data(), 5, ref, 4), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(again[i].place, ref[i].place);
    EXPECT_EQ(again[i].log_likelihood, ref[i].log_likelihood);
  }

  for (const auto& edit : std::vector<void (*)(FabMapConfig&)>{
           [](FabMapConfig& c) { c.p_detect = 1; }, [](FabMapConfig& c) { c.p_false = -0.1; },
           [](FabMapConfig& c) { c.p_false = c.p_detect; }, [](FabMapConfig& c) { c.p_new_place = 1; },
           [](FabMapConfig& c) { c.p_new_place = std::nan(""); }, [](FabMapConfig& c) { c.model = PlaceModel(7); }}) {
    FabMapConfig c;
    edit(c);
    EXPECT_NE(check_fabmap_config(c), nullptr);
    EXPECT_EQ(ok.query(w.index.view(), c, q.data(), 5, out.data(), 4), -1);
  }
  EXPECT_EQ(check_fabmap_config(FabMapConfig{}), nullptr);

  // A map without places: everything is new.
  const PlaceIndex none = build_place_index(w.tree, w.W, {});
  ASSERT_EQ(check_place_index(none.view()), nullptr);
  double p_new = 0;
  EXPECT_EQ(ok.query(none.view(), FabMapConfig{}, q.data(), 5, out.data(), 4, &p_new), 0);
  EXPECT_EQ(p_new, 1.0);
}

TEST(FabMap, CheckRejectsMalformedIndexes) {
  const World w = make_world(50, 20, 8, 9);
  ASSERT_EQ(check_place_index(w.index.view()), nullptr);
  EXPECT_TRUE(build_place_index(w.tree, w.W, {{1, 2, 50}}).place_begin.empty());  // id >= word_count
  EXPECT_TRUE(build_place_index(w.tree, w.W + 1, {{1, 2}}).place_begin.empty());  // tree of another size
  EXPECT_NE(check_place_index(PlaceIndex{}.view()), nullptr);
  const auto broken = [&](auto edit) {
    PlaceIndex i = w.index;
    edit(i);
    return check_place_index(i.view());
  };
  ASSERT_GT(w.index.place_words.size(), 10u);
  EXPECT_NE(broken([](PlaceIndex& i) { std::swap(i.place_words[0], i.place_words[1]); }), nullptr);  // unsorted
  EXPECT_NE(broken([](PlaceIndex& i) {  // a place's word replaced: sorted, in range, but not posted
              for (std::size_t p = 0; p + 1 < i.place_begin.size(); ++p)
                if (i.place_begin[p + 1] > i.place_begin[p] && i.place_words[i.place_begin[p + 1] - 1] < 49) {
                  i.place_words[i.place_begin[p + 1] - 1] = 49;
                  return;
                }
              FAIL() << "no place to edit";
            }),
            nullptr);
  EXPECT_NE(broken([&](PlaceIndex& i) { i.place_words.back() = w.W; }), nullptr);                     // word out of range
  EXPECT_NE(broken([](PlaceIndex& i) { i.word_places[0] = 1000; }), nullptr);                          // place out of range
  EXPECT_NE(broken([](PlaceIndex& i) { i.word_begin.back() -= 1; }), nullptr);                         // sizes differ
  EXPECT_NE(broken([](PlaceIndex& i) { i.place_begin[0] = 1; }), nullptr);
  EXPECT_NE(broken([](PlaceIndex& i) { i.tree[3].parent = 3000; }), nullptr);                          // bad tree
  EXPECT_NE(broken([](PlaceIndex& i) { i.word_count = 0; }), nullptr);
  // A posting moved to another place: every size still right, but it is no longer the place's word.
  EXPECT_NE(broken([](PlaceIndex& i) {
              for (std::uint32_t w = 0; w < i.word_count; ++w)
                if (i.word_begin[w + 1] - i.word_begin[w] == 1) {
                  std::uint32_t& p = i.word_places[i.word_begin[w]];
                  p = p == 0 ? 1 : p - 1;
                  return;
                }
              FAIL() << "no word with a single posting";
            }),
            nullptr);
}

}  // namespace
}  // namespace dub4
