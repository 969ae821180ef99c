#include "core/place/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/common/splitmix64.h"
#include "core/features/surf.h"

namespace dub4 {

namespace {

// The nearest of k centres at a fixed stride (squared L2 on the int8 values, surf_distance2's SIMD),
// ties to the lower index: the one rule the descent and the training's assignment step share.
template <typename Centre>
int nearest_centre(const SurfDescriptor& d, const Centre* centres, int k, int* best_distance = nullptr) {
  int best = 0, best_d = surf_distance2(d, centres[0].centre);
  for (int c = 1; c < k; ++c) {
    const int dc = surf_distance2(d, centres[c].centre);
    if (dc < best_d) {
      best_d = dc;
      best = c;
    }
  }
  if (best_distance != nullptr) *best_distance = best_d;
  return best;
}

}  // namespace

std::uint32_t VocabularyView::quantise(const SurfDescriptor& d) const {
  std::uint32_t i = 0;
  while (nodes[i].children != 0) {
    const VocabNode& n = nodes[i];
    i = n.first_child + std::uint32_t(nearest_centre(d, nodes + n.first_child, n.children));
  }
  return nodes[i].word;
}

int quantise_words(const VocabularyView& v, const SurfDescriptor* descriptors, int n, std::uint32_t* out) {
  if (n <= 0) return 0;
  for (int i = 0; i < n; ++i) out[i] = v.quantise(descriptors[i]);
  std::sort(out, out + n);
  return int(std::unique(out, out + n) - out);
}

const char* check_vocabulary(const VocabularyView& v) {
  if (v.node_count == 0 || v.nodes == nullptr) return "vocabulary: no nodes";
  if (reinterpret_cast<std::uintptr_t>(v.nodes) % alignof(VocabNode) != 0)
    return "vocabulary: nodes are not 16-byte aligned";
  if (v.word_count == 0) return "vocabulary: no words";
  if (v.word_count > v.node_count) return "vocabulary: more words than nodes";
  std::vector<std::uint8_t> reached(v.node_count, 0), word_seen(v.word_count, 0);
  reached[0] = 1;
  for (std::uint32_t i = 0; i < v.node_count; ++i) {
    const VocabNode& n = v.nodes[i];
    if (reached[i] != 1) return "vocabulary: a node is not reached from the root exactly once";
    if (n.children == 0) {
      if (n.word >= v.word_count) return "vocabulary: a leaf's word is not below word_count";
      if (word_seen[n.word] != 0) return "vocabulary: two leaves share a word";
      word_seen[n.word] = 1;
      continue;
    }
    if (n.first_child <= i) return "vocabulary: children must come after their parent";
    if (std::uint64_t(n.first_child) + n.children > v.node_count) return "vocabulary: children outside the array";
    for (std::uint32_t c = n.first_child; c < n.first_child + n.children; ++c) {
      if (reached[c] != 0) return "vocabulary: a node is not reached from the root exactly once";
      reached[c] = 1;
    }
  }
  return nullptr;
}

namespace {

struct Centre {
  SurfDescriptor centre;
};

// k-means++ seeding (Arthur & Vassilvitskii 2007) over the descriptors idx[0..n): the first centre
// uniformly at random, each further one with probability proportional to the squared distance to
// the nearest centre so far. Integer distances and a uint64 total keep it exact and deterministic.
// Returns how many distinct centres it found (fewer than k when the data has fewer distinct points).
int seed_centres(const SurfDescriptor* d, const std::uint32_t* idx, std::size_t n, int k, SplitMix64& rng,
                 Centre* centres, std::uint32_t* d2) {
  centres[0].centre = d[idx[std::size_t(rng.next() % n)]];
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < n; ++i) total += d2[i] = std::uint32_t(surf_distance2(d[idx[i]], centres[0].centre));
  int found = 1;
  while (found < k && total > 0) {
    const std::uint64_t r = rng.next() % total;
    std::uint64_t acc = 0;
    std::size_t pick = 0;
    for (std::size_t i = 0; i < n; ++i) {
      acc += d2[i];
      if (acc > r) {
        pick = i;
        break;
      }
    }
    centres[found].centre = d[idx[pick]];
    total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto dc = std::uint32_t(surf_distance2(d[idx[i]], centres[found].centre));
      if (dc < d2[i]) d2[i] = dc;
      total += d2[i];
    }
    ++found;
  }
  return found;
}

// The rounded mean (half away from zero) of a sum of count int8 vectors.
SurfDescriptor rounded_mean(const std::int64_t* sum, std::int64_t count) {
  SurfDescriptor m;
  for (int j = 0; j < 64; ++j) {
    const std::int64_t s = sum[j];
    const std::int64_t q = s >= 0 ? (2 * s + count) / (2 * count) : -((-2 * s + count) / (2 * count));
    m.v[std::size_t(j)] = std::int8_t(std::clamp<std::int64_t>(q, -128, 127));
  }
  return m;
}

}  // namespace

Vocabulary train_vocabulary(const SurfDescriptor* descriptors, std::size_t n, const VocabularyParams& params) {
  Vocabulary voc;
  if (descriptors == nullptr || n == 0 || n > std::numeric_limits<std::uint32_t>::max()) return voc;
  if (params.branching < 2 || params.branching > 65535 || params.depth < 0 || params.iterations < 1 ||
      params.min_cluster < 1)
    return voc;
  const int k_max = params.branching;

  // Each node owns the range [begin, end) of idx: its training descriptors.
  struct Work {
    std::size_t begin, end;
    int level;
  };
  std::vector<std::uint32_t> idx(n), scratch(n), d2(n);
  std::vector<std::uint16_t> label(n);
  for (std::size_t i = 0; i < n; ++i) idx[i] = std::uint32_t(i);
  std::vector<Work> work;
  std::vector<Centre> centres(static_cast<std::size_t>(k_max));
  std::vector<std::int64_t> sums(std::size_t(k_max) * 64);
  std::vector<std::size_t> counts(std::size_t(k_max) + 1);

  // The root: the mean of everything.
  {
    std::int64_t s[64] = {};
    for (std::size_t i = 0; i < n; ++i)
      for (int j = 0; j < 64; ++j) s[j] += descriptors[i].v[std::size_t(j)];
    VocabNode root;
    root.centre = rounded_mean(s, std::int64_t(n));
    voc.nodes.push_back(root);
    work.push_back({0, n, 0});
  }

  std::uint32_t words = 0;
  // Breadth first: node i's children are appended after every node already queued, so they are
  // consecutive and the array ends in BFS order.
  for (std::size_t node = 0; node < voc.nodes.size(); ++node) {
    const Work w = work[node];
    const std::size_t count = w.end - w.begin;
    int k = 0;
    if (w.level < params.depth && count >= std::size_t(k_max) * std::size_t(params.min_cluster)) {
      SplitMix64 rng(params.seed ^ (0x9E3779B97F4A7C15ull * (std::uint64_t(node) + 1)));
      const std::uint32_t* ids = idx.data() + w.begin;
      k = seed_centres(descriptors, ids, count, k_max, rng, centres.data(), d2.data());
      // Lloyd: assign every descriptor to its nearest centre, move each centre to the rounded mean
      // of its descriptors (an empty cluster keeps its centre); stop when no assignment changes.
      const auto assign = [&]() {
        bool changed = false;
        for (std::size_t i = 0; i < count; ++i) {
          const auto c = std::uint16_t(nearest_centre(descriptors[ids[i]], centres.data(), k));
          changed |= c != label[i];
          label[i] = c;
        }
        return changed;
      };
      const auto recentre = [&]() {
        std::fill(sums.begin(), sums.end(), 0);
        std::fill(counts.begin(), counts.end(), 0);
        for (std::size_t i = 0; i < count; ++i) {
          std::int64_t* sum = sums.data() + std::size_t(label[i]) * 64;
          const std::int8_t* v = descriptors[ids[i]].v.data();
          for (int j = 0; j < 64; ++j) sum[j] += v[j];
          ++counts[label[i]];
        }
        for (std::size_t c = 0; c < std::size_t(k); ++c)
          if (counts[c] > 0) centres[c].centre = rounded_mean(sums.data() + c * 64, std::int64_t(counts[c]));
      };
      if (k > 1) {
        for (int it = 0; it < params.iterations; ++it) {
          if (!assign() && it > 0) break;
          recentre();
        }
        // The final partition under the final centres (what the descent does), each child's centre
        // the mean of its part: its training descriptors.
        if (assign()) recentre();
        int nonempty = 0;
        for (std::size_t c = 0; c < std::size_t(k); ++c) nonempty += counts[c] > 0;
        if (nonempty < 2) k = 0;
      } else {
        k = 0;
      }
    }

    if (k == 0) {
      voc.nodes[node].children = 0;
      voc.nodes[node].word = words++;
      continue;
    }

    // Children: the non-empty clusters in centre order, each with its slice of idx (a stable
    // counting sort of the node's range by label).
    std::vector<std::size_t> start(std::size_t(k) + 1, 0);
    for (int c = 0; c < k; ++c) start[std::size_t(c) + 1] = start[std::size_t(c)] + counts[std::size_t(c)];
    {
      std::vector<std::size_t> pos(start.begin(), start.end() - 1);
      for (std::size_t i = 0; i < count; ++i) scratch[w.begin + pos[label[i]]++] = idx[w.begin + i];
      std::memcpy(idx.data() + w.begin, scratch.data() + w.begin, count * sizeof(std::uint32_t));
    }
    const auto first = std::uint32_t(voc.nodes.size());
    std::uint16_t made = 0;
    for (int c = 0; c < k; ++c) {
      if (counts[std::size_t(c)] == 0) continue;
      VocabNode child;
      child.centre = centres[std::size_t(c)].centre;
      voc.nodes.push_back(child);
      work.push_back({w.begin + start[std::size_t(c)], w.begin + start[std::size_t(c) + 1], w.level + 1});
      ++made;
    }
    voc.nodes[node].first_child = first;
    voc.nodes[node].children = made;
    voc.nodes[node].word = 0;
  }
  voc.word_count = words;
  return voc;
}

}  // namespace dub4
