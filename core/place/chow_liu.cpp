#include "core/place/chow_liu.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dub4 {

// Chow & Liu (1968): the tree maximising the sum of the pairwise mutual informations of its edges
// is the best tree approximation (in KL divergence) of the joint distribution. Mutual information
// of words u, v from counts over N bags (n_u, n_v bags with each, n_uv with both):
//   N * I(u; v) = sum_ab f(n_ab) - f(n_u) - f(N - n_u) - f(n_v) - f(N - n_v) + f(N),  f(n) = n ln n,
// the four cells n_11 = n_uv, n_10 = n_u - n_uv, n_01 = n_v - n_uv, n_00 = N - n_u - n_v + n_uv. Pairs
// that never co-occur have n_11 = 0 and their (usually small, negative-correlation) information all
// the same. f is a table over 0..N, so an edge weight costs four look-ups.
//
// Prim's algorithm over the complete graph, O(W^2) in time and O(W + N + sum |bag|) in memory:
// when word u joins the tree its co-occurrence counts with every word are accumulated from the bags
// that hold u (an inverted index), so no W x W matrix is stored. Sum over all steps: sum |bag|^2.
// Ties go to the lower word (the next word to join) and to the earlier tree word (a word's parent).
std::vector<ChowLiuNode> learn_chow_liu(const std::vector<std::vector<std::uint32_t>>& bags, std::uint32_t word_count,
                                        const ChowLiuParams& params) {
  const double alpha = params.smoothing;
  if (word_count == 0 || !(alpha > 0) || !std::isfinite(alpha)) return {};
  const std::size_t W = word_count, N = bags.size();

  // Bags deduplicated into one array (CSR), then the inverted index word -> bags.
  std::vector<std::size_t> bag_begin(N + 1, 0);
  std::vector<std::uint32_t> bag_words;
  for (std::size_t b = 0; b < N; ++b) {
    const std::size_t at = bag_words.size();
    for (std::uint32_t w : bags[b]) {
      if (w >= word_count) return {};
      bag_words.push_back(w);
    }
    std::sort(bag_words.begin() + std::ptrdiff_t(at), bag_words.end());
    bag_words.erase(std::unique(bag_words.begin() + std::ptrdiff_t(at), bag_words.end()), bag_words.end());
    bag_begin[b + 1] = bag_words.size();
  }
  std::vector<std::uint32_t> n(W, 0);
  for (std::uint32_t w : bag_words) ++n[w];
  std::vector<std::size_t> word_begin(W + 1, 0);
  for (std::size_t w = 0; w < W; ++w) word_begin[w + 1] = word_begin[w] + n[w];
  std::vector<std::uint32_t> word_bags(bag_words.size());
  {
    std::vector<std::size_t> pos(word_begin.begin(), word_begin.end() - 1);
    for (std::size_t b = 0; b < N; ++b)
      for (std::size_t i = bag_begin[b]; i < bag_begin[b + 1]; ++i) word_bags[pos[bag_words[i]]++] = std::uint32_t(b);
  }

  std::vector<double> f(N + 1);
  for (std::size_t i = 0; i <= N; ++i) f[i] = i == 0 ? 0.0 : double(i) * std::log(double(i));
  std::vector<double> h(W);  // f(n_w) + f(N - n_w)
  for (std::size_t w = 0; w < W; ++w) h[w] = f[n[w]] + f[N - n[w]];
  const double fN = f[N];

  std::vector<double> key(W, -std::numeric_limits<double>::infinity());
  std::vector<std::uint32_t> parent(W, 0), parent_co(W, 0), co(W, 0);
  std::vector<std::uint8_t> in_tree(W, 0);
  std::uint32_t u = 0;  // the root: word 0
  parent[0] = 0;
  for (std::size_t step = 0; step < W; ++step) {
    in_tree[u] = 1;
    // co[v] = bags holding both u and v.
    for (std::size_t i = word_begin[u]; i < word_begin[u + 1]; ++i) {
      const std::uint32_t b = word_bags[i];
      for (std::size_t j = bag_begin[b]; j < bag_begin[b + 1]; ++j) ++co[bag_words[j]];
    }
    const std::uint32_t nu = n[u];
    const double hu = h[u];
    std::uint32_t next = std::uint32_t(W);
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t v = 0; v < W; ++v) {
      if (in_tree[v]) continue;
      const std::uint32_t c = co[v], nv = n[v];
      const double mi = f[c] + f[nu - c] + f[nv - c] + f[N - nu - nv + c] - hu - h[v] + fN;
      if (mi > key[v]) {
        key[v] = mi;
        parent[v] = u;
        parent_co[v] = c;
      }
      if (key[v] > best) {
        best = key[v];
        next = std::uint32_t(v);
      }
    }
    for (std::size_t i = word_begin[u]; i < word_begin[u + 1]; ++i) {
      const std::uint32_t b = word_bags[i];
      for (std::size_t j = bag_begin[b]; j < bag_begin[b + 1]; ++j) co[bag_words[j]] = 0;
    }
    if (next == W) break;
    u = next;
  }

  // Smoothed marginals and conditionals (add-alpha on each binary outcome), kept strictly inside
  // (0, 1) in float too (a count of nearly N would otherwise round to 1.0f).
  const auto prob = [](double p) {
    return std::clamp(float(p), std::numeric_limits<float>::min(), std::nextafter(1.0f, 0.0f));
  };
  std::vector<ChowLiuNode> tree(W);
  const double Nd = double(N);
  for (std::size_t q = 0; q < W; ++q) {
    ChowLiuNode& t = tree[q];
    t.parent = parent[q];
    t.p = prob((n[q] + alpha) / (Nd + 2 * alpha));
    if (q == 0) {
      t.p_given_parent = t.p_given_no_parent = t.p;
      continue;
    }
    const double np = n[parent[q]], nqp = parent_co[q];
    t.p_given_parent = prob((nqp + alpha) / (np + 2 * alpha));
    t.p_given_no_parent = prob((n[q] - nqp + alpha) / (Nd - np + 2 * alpha));
  }
  return tree;
}

const char* check_chow_liu(const ChowLiuNode* tree, std::uint32_t word_count) {
  if (word_count == 0) return "chow-liu: no words";
  if (tree == nullptr) return "chow-liu: no tree";
  const auto inside = [](float p) { return std::isfinite(p) && p > 0.0f && p < 1.0f; };
  for (std::uint32_t q = 0; q < word_count; ++q) {
    const ChowLiuNode& t = tree[q];
    if (t.parent >= word_count) return "chow-liu: a parent is out of range";
    if (!inside(t.p) || !inside(t.p_given_parent) || !inside(t.p_given_no_parent))
      return "chow-liu: a probability is not inside (0, 1)";
  }
  // No cycles: walk up from every word; 1 = on the current walk, 2 = known to reach a root.
  std::vector<std::uint8_t> state(word_count, 0);
  for (std::uint32_t q = 0; q < word_count; ++q) {
    std::uint32_t w = q;
    while (state[w] == 0 && tree[w].parent != w) {
      state[w] = 1;
      w = tree[w].parent;
    }
    if (state[w] == 1) return "chow-liu: the parents form a cycle";
    for (std::uint32_t x = q; state[x] != 2;) {
      state[x] = 2;
      if (tree[x].parent == x) break;
      x = tree[x].parent;
    }
  }
  return nullptr;
}

}  // namespace dub4
