#pragma once
// A small trained vocabulary for the mapstore tests: SURF descriptors drawn around branching^depth
// random centres, core's hierarchical k-means over them, and the Chow–Liu tree learnt from bags of
// words of random descriptor subsets. Deterministic for a seed.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "mapstore/vocabulary_file.h"

namespace dub4::test {

inline SurfDescriptor random_surf(std::mt19937& rng) {
  SurfDescriptor d;
  for (auto& v : d.v) v = std::int8_t(int(rng() % 255) - 127);
  return d;
}

inline mapstore::PlaceVocabulary synthetic_vocabulary(int branching, int depth, std::uint32_t seed) {
  std::mt19937 rng(seed);
  int centres = 1;
  for (int i = 0; i < depth; ++i) centres *= branching;
  std::vector<SurfDescriptor> c(std::size_t(centres), SurfDescriptor{}), d;
  for (auto& x : c) x = random_surf(rng);
  for (int i = 0; i < centres * 30; ++i) {
    SurfDescriptor s = c[std::size_t(i % centres)];
    for (auto& v : s.v) v = std::int8_t(std::clamp(int(v) + int(rng() % 21) - 10, -127, 127));
    d.push_back(s);
  }
  VocabularyParams p;
  p.branching = branching;
  p.depth = depth;
  p.iterations = 8;
  p.seed = seed;
  mapstore::PlaceVocabulary out;
  out.vocabulary = train_vocabulary(d.data(), d.size(), p);
  std::vector<std::vector<std::uint32_t>> bags(200);
  std::vector<std::uint32_t> words(40);
  for (auto& bag : bags) {
    std::vector<SurfDescriptor> pick;
    for (int k = 0; k < 40; ++k) pick.push_back(d[rng() % d.size()]);
    bag.assign(words.begin(), words.begin() + quantise_words(out.view(), pick.data(), int(pick.size()), words.data()));
  }
  out.tree = learn_chow_liu(bags, out.vocabulary.word_count);
  out.provenance = "synthetic test vocabulary, seed " + std::to_string(seed) + "\nsecond line";
  return out;
}

inline bool same_vocabulary(const mapstore::PlaceVocabulary& a, const mapstore::PlaceVocabulary& b) {
  if (a.vocabulary.word_count != b.vocabulary.word_count || a.vocabulary.nodes.size() != b.vocabulary.nodes.size() ||
      a.tree.size() != b.tree.size() || a.provenance != b.provenance)
    return false;
  for (std::size_t i = 0; i < a.vocabulary.nodes.size(); ++i) {
    const VocabNode &x = a.vocabulary.nodes[i], &y = b.vocabulary.nodes[i];
    if (x.centre.v != y.centre.v || x.first_child != y.first_child || x.children != y.children || x.word != y.word)
      return false;
  }
  for (std::size_t i = 0; i < a.tree.size(); ++i) {
    const ChowLiuNode &x = a.tree[i], &y = b.tree[i];
    if (x.parent != y.parent || x.p != y.p || x.p_given_parent != y.p_given_parent || x.p_given_no_parent != y.p_given_no_parent)
      return false;
  }
  return true;
}

}  // namespace dub4::test
