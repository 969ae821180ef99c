#pragma once
// The Chow–Liu tree of FAB-MAP (Cummins & Newman 2008, §3.2): the tree-structured Bayesian network
// over word presence that best approximates the joint distribution of the training observations.
// Mutual information between every pair of words is computed from their co-occurrence in training
// bags (one bag: the set of words seen in one image); the tree is the maximum-weight spanning tree of
// that complete graph, rooted at word 0's component roots. Each word then carries its marginal and its
// two conditionals given its parent, what FAB-MAP's likelihood needs.
#include <cstdint>
#include <vector>

namespace dub4 {

// One word of the tree (the stored record).
struct ChowLiuNode {
  std::uint32_t parent = 0;       // parent word; a root has parent == itself
  float p = 0;                    // p(z_q = 1): the word's marginal in training
  float p_given_parent = 0;       // p(z_q = 1 | z_parent = 1)
  float p_given_no_parent = 0;    // p(z_q = 1 | z_parent = 0)
};
static_assert(sizeof(ChowLiuNode) == 16, "the stored tree record");

struct ChowLiuParams {
  // Probabilities are estimated with this many pseudo-observations (add-alpha smoothing), so that no
  // conditional is 0 or 1.
  double smoothing = 0.5;
};

// bags: each bag's words (any order; duplicates are counted once), ids below word_count. Deterministic.
std::vector<ChowLiuNode> learn_chow_liu(const std::vector<std::vector<std::uint32_t>>& bags, std::uint32_t word_count,
                                        const ChowLiuParams& params = {});

// Null when the tree is well-formed (parents in range, no cycles, probabilities inside (0, 1)), else why.
const char* check_chow_liu(const ChowLiuNode* tree, std::uint32_t word_count);

}  // namespace dub4
