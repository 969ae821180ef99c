#include "core/place/fabmap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace dub4 {

// ---------------------------------------------------------------------------------------------
// The index.

PlaceIndexView PlaceIndex::view() const {
  PlaceIndexView v;
  v.word_count = word_count;
  v.place_count = place_begin.empty() ? 0 : std::uint32_t(place_begin.size() - 1);
  v.tree = tree.empty() ? nullptr : tree.data();
  v.place_begin = place_begin.empty() ? nullptr : place_begin.data();
  v.place_words = place_words.empty() ? nullptr : place_words.data();
  v.word_begin = word_begin.empty() ? nullptr : word_begin.data();
  v.word_places = word_places.empty() ? nullptr : word_places.data();
  return v;
}

PlaceIndex build_place_index(const std::vector<ChowLiuNode>& tree, std::uint32_t word_count,
                             const std::vector<std::vector<std::uint32_t>>& place_words) {
  PlaceIndex index;
  if (word_count == 0 || tree.size() != word_count ||
      place_words.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
    return index;
  const std::size_t P = place_words.size();
  std::vector<std::uint32_t> begin(P + 1, 0), words;
  for (std::size_t p = 0; p < P; ++p) {
    const std::size_t at = words.size();
    for (std::uint32_t w : place_words[p]) {
      if (w >= word_count) return index;  // a word of another vocabulary: no index
      words.push_back(w);
    }
    std::sort(words.begin() + std::ptrdiff_t(at), words.end());
    words.erase(std::unique(words.begin() + std::ptrdiff_t(at), words.end()), words.end());
    if (words.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max())) return index;
    begin[p + 1] = std::uint32_t(words.size());
  }
  // The inverted index: a counting sort of the postings by word; places come out ascending.
  std::vector<std::uint32_t> word_begin(std::size_t(word_count) + 1, 0), word_places(words.size());
  for (std::uint32_t w : words) ++word_begin[std::size_t(w) + 1];
  for (std::size_t w = 0; w < word_count; ++w) word_begin[w + 1] += word_begin[w];
  {
    std::vector<std::uint32_t> pos(word_begin.begin(), word_begin.end() - 1);
    for (std::size_t p = 0; p < P; ++p)
      for (std::uint32_t i = begin[p]; i < begin[p + 1]; ++i) word_places[pos[words[i]]++] = std::uint32_t(p);
  }
  index.tree = tree;
  index.word_count = word_count;
  index.place_begin = std::move(begin);
  index.place_words = std::move(words);
  index.word_begin = std::move(word_begin);
  index.word_places = std::move(word_places);
  return index;
}

const char* check_place_index(const PlaceIndexView& v) {
  if (v.word_count == 0) return "place index: no words";
  if (const char* e = check_chow_liu(v.tree, v.word_count)) return e;
  if (v.place_begin == nullptr) return "place index: no place_begin";
  if (v.word_begin == nullptr) return "place index: no word_begin";
  if (v.place_begin[0] != 0) return "place index: place_begin[0] is not 0";
  if (v.word_begin[0] != 0) return "place index: word_begin[0] is not 0";
  for (std::uint32_t p = 0; p < v.place_count; ++p)
    if (v.place_begin[p + 1] < v.place_begin[p]) return "place index: place_begin decreases";
  for (std::uint32_t w = 0; w < v.word_count; ++w)
    if (v.word_begin[w + 1] < v.word_begin[w]) return "place index: word_begin decreases";
  const std::uint32_t postings = v.place_begin[v.place_count];
  if (v.word_begin[v.word_count] != postings) return "place index: the inverted index and the places differ in size";
  if (postings > 0 && (v.place_words == nullptr || v.word_places == nullptr)) return "place index: no postings arrays";
  for (std::uint32_t p = 0; p < v.place_count; ++p)
    for (std::uint32_t i = v.place_begin[p]; i < v.place_begin[p + 1]; ++i) {
      if (v.place_words[i] >= v.word_count) return "place index: a place's word is not below word_count";
      if (i > v.place_begin[p] && v.place_words[i] <= v.place_words[i - 1])
        return "place index: a place's words are not sorted and unique";
    }
  // Same size, each posting distinct (ascending per word) and each one a word of its place: the
  // inverted index is exactly the places' words.
  for (std::uint32_t w = 0; w < v.word_count; ++w)
    for (std::uint32_t i = v.word_begin[w]; i < v.word_begin[w + 1]; ++i) {
      const std::uint32_t p = v.word_places[i];
      if (p >= v.place_count) return "place index: a posting's place is out of range";
      if (i > v.word_begin[w] && p <= v.word_places[i - 1]) return "place index: a word's places are not ascending";
      const std::uint32_t* b = v.place_words + v.place_begin[p];
      const std::uint32_t* e = v.place_words + v.place_begin[p + 1];
      if (!std::binary_search(b, e, w)) return "place index: a posting is not one of its place's words";
    }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// The model (Cummins & Newman 2008, §3-4).
//
// Detector: p(z = 1 | e = 1) = p_detect, p(z = 1 | e = 0) = p_false. A place that observed word q
// once (o = 1) or not (o = 0) believes in it with p(e_q = 1 | o) by Bayes, the prior being the
// word's training marginal p(z_q); the new place (mean field) with the appearance whose expected
// observation is that marginal, e = (p(z_q) - p_false) / (p_detect - p_false) clamped to [0, 1].
// The query's word q scores f(z_q | z_parent, L) = sum_e p(z_q | e_q, z_parent) p(e_q | L), with
//   p(z_q = s | e_q, z_p) = beta / (alpha + beta), beta = p(z_q = !s) p(z = s | e_q) p(z_q = s | z_p),
//                                                 alpha = p(z_q = s) p(z = !s | e_q) p(z_q = !s | z_p)
// (the paper's combination of the detector model and the tree's conditional). A root (parent ==
// itself) and every word of the naive-Bayes baseline score f(z_q | L) = sum_e p(z_q | e_q) p(e_q | L).

const char* check_fabmap_config(const FabMapConfig& cfg) {
  if (cfg.model != PlaceModel::FabMap && cfg.model != PlaceModel::NaiveBayes) return "fabmap: unknown model";
  if (!(cfg.p_false >= 0) || !(cfg.p_false < cfg.p_detect) || !(cfg.p_detect < 1))
    return "fabmap: the detector model needs 0 <= p_false < p_detect < 1";
  if (!(cfg.p_new_place >= 0) || !(cfg.p_new_place < 1)) return "fabmap: p_new_place must be in [0, 1)";
  return nullptr;
}

namespace {

struct WordModel {
  double marginal, given_parent, given_no_parent;
  bool independent;  // a root, or the naive-Bayes model
};

// p(z = s | e) of the detector.
double detector(int s, int e, double pd, double pf) {
  const double p1 = e ? pd : pf;
  return s ? p1 : 1 - p1;
}

// log f(z | z_parent, L) for a place believing in the word with probability a.
double log_term(const WordModel& m, int z, int zp, double a, double pd, double pf) {
  double f = 0;
  for (int e = 0; e < 2; ++e) {
    const double pe = e ? a : 1 - a;
    double pz;
    if (m.independent) {
      pz = detector(z, e, pd, pf);
    } else {
      const double c1 = zp ? m.given_parent : m.given_no_parent;  // p(z_q = 1 | z_p)
      const double cs = z ? c1 : 1 - c1, cn = z ? 1 - c1 : c1;
      const double ms = z ? m.marginal : 1 - m.marginal, mn = z ? 1 - m.marginal : m.marginal;
      const double beta = mn * detector(z, e, pd, pf) * cs;
      const double alpha = ms * detector(1 - z, e, pd, pf) * cn;
      pz = beta / (alpha + beta);
    }
    f += pe * pz;
  }
  return std::log(f);
}

bool better(const PlaceCandidate& a, const PlaceCandidate& b) {
  return a.log_likelihood > b.log_likelihood || (a.log_likelihood == b.log_likelihood && a.place < b.place);
}

bool same_view(const PlaceIndexView& a, const PlaceIndexView& b) {
  return a.word_count == b.word_count && a.place_count == b.place_count && a.tree == b.tree &&
         a.place_begin == b.place_begin && a.place_words == b.place_words && a.word_begin == b.word_begin &&
         a.word_places == b.word_places;
}

bool same_config(const FabMapConfig& a, const FabMapConfig& b) {
  return a.model == b.model && a.p_detect == b.p_detect && a.p_false == b.p_false && a.p_new_place == b.p_new_place;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The query.

FabMapQuery::FabMapQuery(std::uint32_t max_places, std::uint32_t max_vocabulary_words, std::uint32_t max_query_words)
    : score_(max_places),
      default_(max_places),
      order_(max_places),
      touched_(max_places),
      place_mark_(max_places, 0),
      terms_(std::size_t(max_vocabulary_words) * 8),
      child_begin_(std::size_t(max_vocabulary_words) + 1),
      children_(max_vocabulary_words),
      active_(max_vocabulary_words),
      in_query_(max_vocabulary_words, 0),
      mark_(max_vocabulary_words, 0),
      query_(max_query_words),
      max_places_(max_places),
      max_vocabulary_(max_vocabulary_words),
      max_words_(max_query_words) {}

std::size_t FabMapQuery::buffer_bytes(std::uint32_t max_places, std::uint32_t max_vocabulary_words,
                                      std::uint32_t max_query_words) {
  const std::size_t P = max_places, W = max_vocabulary_words, Q = max_query_words;
  return P * (2 * sizeof(double) + 2 * sizeof(std::uint32_t) + 1) +
         W * (8 * sizeof(double) + 3 * sizeof(std::uint32_t) + 2) + sizeof(std::uint32_t) + Q * sizeof(std::uint32_t);
}

bool FabMapQuery::prepare(const PlaceIndexView& index, const FabMapConfig& cfg) {
  ready_ = false;
  if (check_fabmap_config(cfg) != nullptr) return false;
  if (index.place_count > max_places_ || index.word_count > max_vocabulary_) return false;
  const std::uint32_t W = index.word_count, P = index.place_count;
  const double pd = cfg.p_detect, pf = cfg.p_false;
  const bool naive = cfg.model == PlaceModel::NaiveBayes;

  // Per-word terms, relative to a place that did not observe the word (o = 0).
  new_default_ = 0;
  for (std::uint32_t q = 0; q < W; ++q) {
    const ChowLiuNode& t = index.tree[q];
    const WordModel m{t.p, t.p_given_parent, t.p_given_no_parent, naive || t.parent == q};
    const double pi = t.p;
    const double a1 = pd * pi / (pd * pi + pf * (1 - pi));
    const double a0 = (1 - pd) * pi / ((1 - pd) * pi + (1 - pf) * (1 - pi));
    const double a_new = std::clamp((pi - pf) / (pd - pf), 0.0, 1.0);
    double* out = terms_.data() + std::size_t(q) * 8;
    double seen[4], unseen[4], fresh[4];
    for (int z = 0; z < 2; ++z)
      for (int zp = 0; zp < 2; ++zp) {
        const int i = 2 * z + zp;
        seen[i] = log_term(m, z, zp, a1, pd, pf);
        unseen[i] = log_term(m, z, zp, a0, pd, pf);
        fresh[i] = log_term(m, z, zp, a_new, pd, pf);
      }
    const double delta = seen[0] - unseen[0];
    out[0] = delta;
    for (int i = 1; i < 4; ++i) out[i] = (seen[i] - unseen[i]) - delta;
    for (int i = 0; i < 4; ++i) out[4 + i] = fresh[i] - unseen[i];
    new_default_ += out[4];
  }

  // The tree's children, each parent's ascending (CSR).
  std::fill(child_begin_.begin(), child_begin_.begin() + W + 1, 0u);
  for (std::uint32_t q = 0; q < W; ++q)
    if (index.tree[q].parent != q) ++child_begin_[index.tree[q].parent + 1];
  for (std::uint32_t q = 0; q < W; ++q) child_begin_[q + 1] += child_begin_[q];
  for (std::uint32_t q = 0; q < W; ++q)
    if (index.tree[q].parent != q) children_[child_begin_[index.tree[q].parent]++] = q;
  for (std::uint32_t q = W; q > 0; --q) child_begin_[q] = child_begin_[q - 1];
  child_begin_[0] = 0;

  // Per-place defaults, their order (best first, ties to the lower place) and their sum.
  default_max_ = -std::numeric_limits<double>::infinity();
  for (std::uint32_t p = 0; p < P; ++p) {
    double s = 0;
    for (std::uint32_t i = index.place_begin[p]; i < index.place_begin[p + 1]; ++i)
      s += terms_[std::size_t(index.place_words[i]) * 8];
    default_[p] = s;
    default_max_ = std::max(default_max_, s);
    order_[p] = p;
  }
  std::sort(order_.begin(), order_.begin() + P, [this](std::uint32_t a, std::uint32_t b) {
    return default_[a] > default_[b] || (default_[a] == default_[b] && a < b);
  });
  default_sum_ = 0;
  for (std::uint32_t p = 0; p < P; ++p) default_sum_ += std::exp(default_[p] - default_max_);

  prepared_ = index;
  prepared_cfg_ = cfg;
  ready_ = true;
  return true;
}

int FabMapQuery::query(const PlaceIndexView& index, const FabMapConfig& cfg, const std::uint32_t* words, int n_words,
                       PlaceCandidate* out, int k, double* p_new) {
  if (!ready_ || !same_view(index, prepared_) || !same_config(cfg, prepared_cfg_))
    if (!prepare(index, cfg)) return -1;
  const std::uint32_t W = index.word_count, P = index.place_count;
  const bool naive = cfg.model == PlaceModel::NaiveBayes;

  // The query's distinct words, ascending (so that the sums below do not depend on the input order).
  std::uint32_t nq = 0;
  bool overflow = false;
  for (int i = 0; i < n_words && !overflow; ++i) {
    const std::uint32_t w = words[i];
    if (w >= W || in_query_[w]) continue;
    if (nq == max_words_) {
      overflow = true;
      break;
    }
    in_query_[w] = 1;
    query_[nq++] = w;
  }
  if (overflow) {
    for (std::uint32_t i = 0; i < nq; ++i) in_query_[query_[i]] = 0;
    return -1;
  }
  std::sort(query_.begin(), query_.begin() + nq);

  // The words whose term differs from the nothing-observed default: the query's words and, in the
  // tree model, their children (z_q = 0 but z_parent = 1).
  std::uint32_t na = 0;
  for (std::uint32_t i = 0; i < nq; ++i) {
    mark_[query_[i]] = 1;
    active_[na++] = query_[i];
  }
  if (!naive)
    for (std::uint32_t i = 0; i < nq; ++i)
      for (std::uint32_t c = child_begin_[query_[i]]; c < child_begin_[query_[i] + 1]; ++c)
        if (!mark_[children_[c]]) {
          mark_[children_[c]] = 1;
          active_[na++] = children_[c];
        }

  // Corrections through the inverted index. When the postings to visit outnumber the places (common
  // words: most places get touched anyway), every place is scored densely: no touched bookkeeping
  // per posting, and the scans below run over all places, which costs less than the postings did.
  std::size_t visits = 0;
  for (std::uint32_t i = 0; i < na; ++i) visits += index.word_begin[active_[i] + 1] - index.word_begin[active_[i]];
  const bool dense = visits >= P;
  if (dense) std::copy(default_.begin(), default_.begin() + P, score_.begin());
  double new_ll = new_default_;
  std::uint32_t nt = 0;
  for (std::uint32_t i = 0; i < na; ++i) {
    const std::uint32_t q = active_[i];
    const std::uint32_t parent = index.tree[q].parent;
    const int z = in_query_[q], zp = (!naive && parent != q) ? in_query_[parent] : 0;
    const double* t = terms_.data() + std::size_t(q) * 8;
    new_ll += t[4 + 2 * z + zp] - t[4];
    const double c = t[2 * z + zp];
    const std::uint32_t* b = index.word_places + index.word_begin[q];
    const std::uint32_t* e = index.word_places + index.word_begin[q + 1];
    if (dense) {
      for (; b != e; ++b) score_[*b] += c;
      continue;
    }
    for (; b != e; ++b) {
      const std::uint32_t p = *b;
      if (!place_mark_[p]) {
        place_mark_[p] = 1;
        touched_[nt++] = p;
        score_[p] = default_[p];
      }
      score_[p] += c;
    }
  }
  const std::uint32_t scored = dense ? P : nt;
  const auto scored_place = [&](std::uint32_t i) { return dense ? i : touched_[i]; };

  // Top-k: a heap in out (its front the worst kept), first over the scored places, then (sparse) over
  // the others in default order until one cannot enter.
  const int m = P == 0 ? 0 : int(std::min<std::uint32_t>(std::uint32_t(std::max(k, 0)), P));
  int kept = 0;
  const auto offer = [&](const PlaceCandidate& c) {
    if (kept < m) {
      out[kept++] = c;
      std::push_heap(out, out + kept, better);
      return true;
    }
    if (m == 0 || !better(c, out[0])) return false;
    std::pop_heap(out, out + kept, better);
    out[kept - 1] = c;
    std::push_heap(out, out + kept, better);
    return true;
  };
  double scored_max = -std::numeric_limits<double>::infinity(), touched_default_sum = 0;
  for (std::uint32_t i = 0; i < scored; ++i) {
    const std::uint32_t p = scored_place(i);
    scored_max = std::max(scored_max, score_[p]);
    offer({p, score_[p], 0});
  }
  if (!dense) {
    for (std::uint32_t i = 0; i < nt; ++i) touched_default_sum += std::exp(default_[touched_[i]] - default_max_);
    if (m > 0)
      for (std::uint32_t i = 0; i < P; ++i) {
        const std::uint32_t p = order_[i];
        if (place_mark_[p]) continue;
        if (!offer({p, default_[p], 0})) break;
      }
  }
  std::sort_heap(out, out + kept, better);

  // The posterior over the map's places (uniform prior 1 - p_new_place) and the new place.
  double pnew = 1;
  if (P > 0) {
    const double lp_place = std::log((1 - cfg.p_new_place) / double(P));
    const double lp_new = cfg.p_new_place > 0 ? std::log(cfg.p_new_place) : -std::numeric_limits<double>::infinity();
    // The places never scored (sparse only) all sit at their defaults: their sum is the precomputed
    // sum of every default less the scored ones'.
    const double untouched = scored == P ? 0.0 : std::max(0.0, default_sum_ - touched_default_sum);
    double top = std::max(scored_max, untouched > 0 ? default_max_ : scored_max) + lp_place;
    if (cfg.p_new_place > 0) top = std::max(top, new_ll + lp_new);
    double sum = 0;
    for (std::uint32_t i = 0; i < scored; ++i) sum += std::exp(score_[scored_place(i)] + lp_place - top);
    if (untouched > 0) sum += untouched * std::exp(default_max_ + lp_place - top);
    if (cfg.p_new_place > 0) sum += std::exp(new_ll + lp_new - top);
    const double log_norm = top + std::log(sum);
    for (int i = 0; i < kept; ++i) out[i].probability = std::exp(out[i].log_likelihood + lp_place - log_norm);
    pnew = cfg.p_new_place > 0 ? std::exp(new_ll + lp_new - log_norm) : 0.0;
  }
  if (p_new != nullptr) *p_new = pnew;

  for (std::uint32_t i = 0; i < nt; ++i) place_mark_[touched_[i]] = 0;
  for (std::uint32_t i = 0; i < na; ++i) mark_[active_[i]] = 0;
  for (std::uint32_t i = 0; i < nq; ++i) in_query_[query_[i]] = 0;
  return kept;
}

}  // namespace dub4
