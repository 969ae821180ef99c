#pragma once
// The visual vocabulary of place recognition (thesis §4.2, §7.2; Nistér & Stewénius 2006): a tree of
// SURF-descriptor centres built by hierarchical k-means, `branching` children per node and `depth`
// levels; its leaves are the words. A descriptor's word is found by descending from the root to the
// nearest child at each level (squared L2 on the int8 values, ties to the lower index), so quantising
// costs branching x depth distances and no allocation.
//
// The tree is a flat array of VocabNode in breadth-first order, node 0 the root: what the bundle maps
// and the host's vocabulary file stores, read through VocabularyView without copying.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/features/keypoint.h"

namespace dub4 {

struct VocabNode {
  SurfDescriptor centre;          // 64 int8: the mean of the node's training descriptors, rounded
  std::uint32_t first_child = 0;  // index of the first child; its children are consecutive
  std::uint16_t children = 0;     // 0: a leaf
  std::uint16_t reserved = 0;
  std::uint32_t word = 0;         // a leaf's word id, 0 .. word_count-1 (internal nodes: 0)
  std::uint32_t reserved2 = 0;
};
static_assert(sizeof(VocabNode) == 80, "the stored vocabulary record");

// A read-only vocabulary over caller-owned memory (the bundle's mapping, or a Vocabulary).
struct VocabularyView {
  const VocabNode* nodes = nullptr;
  std::uint32_t node_count = 0;
  std::uint32_t word_count = 0;

  bool empty() const { return node_count == 0; }
  // The descriptor's word (allocation-free). Requires a valid view (check_vocabulary).
  std::uint32_t quantise(const SurfDescriptor& d) const;
};

// The words of n descriptors, sorted and unique, into out (capacity >= n); returns how many.
// Allocation-free (what a place or a query is described by).
int quantise_words(const VocabularyView& v, const SurfDescriptor* descriptors, int n, std::uint32_t* out);

// Whether a view is a well-formed tree: children inside the array and after their parent, every leaf's
// word unique and below word_count, every node reached once. Null on success, else what is wrong.
const char* check_vocabulary(const VocabularyView& v);

struct VocabularyParams {
  int branching = 10;       // k of each k-means
  int depth = 4;            // levels below the root: up to branching^depth words
  int iterations = 12;      // Lloyd iterations per k-means
  int min_cluster = 2;      // a node with fewer training descriptors than branching * min_cluster is a leaf
  std::uint64_t seed = 1;   // k-means++ seeding
};

// The host's trained vocabulary (allocates; not for the pod's frame path).
struct Vocabulary {
  std::vector<VocabNode> nodes;
  std::uint32_t word_count = 0;
  VocabularyView view() const { return {nodes.data(), std::uint32_t(nodes.size()), word_count}; }
};

// Hierarchical k-means over n descriptors; deterministic for a given input order and seed.
Vocabulary train_vocabulary(const SurfDescriptor* descriptors, std::size_t n, const VocabularyParams& params);

}  // namespace dub4
