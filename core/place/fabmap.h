#pragma once
// FAB-MAP place recognition (Cummins & Newman 2008; FAB-MAP 2.0, 2011) over the experience graph's
// nodes (thesis §4.2, §7.2): every node of every experience is a place, described by the set of
// vocabulary words its landmarks quantise to. A query (the live frame's words) gets each place's
// log-likelihood under the generative model: the place's appearance e_q (word q exists there) is
// inferred from its observation through the detector model p(z | e), and the query's observation is
// scored through the Chow–Liu tree (each word conditioned on its parent's observation). The
// new-place term is the same model with the training marginals as the place's appearance (the mean
// field approximation of an unseen place): its appearance e_q is the one whose expected observation
// p_detect e_q + p_false (1 - e_q) equals the word's training frequency p(z_q), clamped to [0, 1].
// (Taking e_q = p(z_q) itself, as openFABMAP's mean field does, makes the unseen place expect every
// word p_detect times less often than training saw it, and any map place sharing a few common words
// beats it: on sampled worlds 48 of 50 unseen places get p_new > 0.9 this way, 1 of 50 that way.)
//
// FAB-MAP 2.0's inverted index makes the cost grow with the query's words and their postings, not
// with the whole map. Log-likelihoods are taken relative to a place that observed nothing (that
// reference is shared by all places and the new place, so it cancels). Words that neither the query
// nor the place has observed contribute the same to every place and are left out. Every place then
// starts from its default, the score it would get from a query that observed nothing: a sum over its
// own words, which depends on the index and the detector model only and is computed once per index
// (prepare()). Only the places posted under the query's words, and under the words whose tree parent
// the query observed (their term changes too), are corrected; every other place keeps its default,
// and the top-k and the posterior's normaliser reach them through a precomputed order and sum. When
// those postings outnumber the places (queries of common words), all places are scored densely
// instead, which then costs less than the postings: a query costs O(its words + their postings).
//
// PlaceIndexView is read-only over caller-owned arrays (the bundle's mapping or a PlaceIndex);
// FabMapQuery owns its buffers, allocated at construction, and query() allocates nothing.
#include <cstdint>
#include <vector>

#include "core/place/chow_liu.h"

namespace dub4 {

struct PlaceIndexView {
  std::uint32_t word_count = 0, place_count = 0;
  const ChowLiuNode* tree = nullptr;      // word_count records
  // The places' words, sorted and unique per place: place p's are place_words[place_begin[p] ..
  // place_begin[p + 1]) (place_begin has place_count + 1 entries).
  const std::uint32_t* place_begin = nullptr;
  const std::uint32_t* place_words = nullptr;
  // The inverted index: word w's places, ascending, are word_places[word_begin[w] .. word_begin[w + 1]).
  const std::uint32_t* word_begin = nullptr;
  const std::uint32_t* word_places = nullptr;
};

// Null when the view is consistent (sizes, sortedness, every posting matches a place's word), else why.
const char* check_place_index(const PlaceIndexView& v);

// The host's index (allocates): built from each place's words (any order, duplicates allowed).
struct PlaceIndex {
  std::vector<ChowLiuNode> tree;
  std::vector<std::uint32_t> place_begin, place_words, word_begin, word_places;
  std::uint32_t word_count = 0;
  PlaceIndexView view() const;
};
PlaceIndex build_place_index(const std::vector<ChowLiuNode>& tree, std::uint32_t word_count,
                             const std::vector<std::vector<std::uint32_t>>& place_words);

enum class PlaceModel : std::uint8_t {
  FabMap,      // Chow–Liu tree: each word conditioned on its parent
  NaiveBayes,  // the baseline: words independent (the tree's marginals only)
};

struct FabMapConfig {
  PlaceModel model = PlaceModel::FabMap;
  // The detector model: p(z = 1 | e = 1) and p(z = 1 | e = 0) (Cummins & Newman's 0.39 and 0).
  double p_detect = 0.39, p_false = 0.005;
  // Prior probability that a query comes from a place not in the map.
  double p_new_place = 0.1;
};

// Null when 0 <= p_false < p_detect < 1 and 0 <= p_new_place < 1, else what is wrong.
const char* check_fabmap_config(const FabMapConfig& cfg);

struct PlaceCandidate {
  std::uint32_t place = 0;
  double log_likelihood = 0;  // log p(Z | L_place), up to a constant shared by all places and the new place
  double probability = 0;     // posterior p(L_place | Z) among the map's places and the new place
};

class FabMapQuery {
 public:
  // Capacities: places in the largest map, words of the largest vocabulary, words in one query.
  FabMapQuery(std::uint32_t max_places, std::uint32_t max_vocabulary_words, std::uint32_t max_query_words);

  // words: the query's words (any order, duplicates ignored, ids >= word_count ignored). Writes the
  // best min(k, places) candidates to out, best first (ties to the lower place id), and the
  // new-place posterior to *p_new (nullable; 1 for a map without places). Returns how many were
  // written; -1 when the index is larger than the capacities, the query has more distinct words than
  // max_query_words, or cfg is invalid (check_fabmap_config). The index must be valid
  // (check_place_index, once when it is loaded). Deterministic; allocation-free. Calls prepare()
  // itself when the index or cfg differs from the last one.
  int query(const PlaceIndexView& index, const FabMapConfig& cfg, const std::uint32_t* words, int n_words,
            PlaceCandidate* out, int k, double* p_new = nullptr);

  // Computes what depends on the index and cfg only (per-word terms, per-place defaults and their
  // order), O(words + postings + places log places), allocation-free; the pod calls it once after
  // loading so that the first query costs no more than the others. The index is recognised by its
  // view (pointers and sizes): after rewriting the arrays behind a view in place, call prepare()
  // again. False when the index is larger than the capacities or cfg is invalid.
  bool prepare(const PlaceIndexView& index, const FabMapConfig& cfg);

  // What the constructor allocates (the pod's memory budget).
  static std::size_t buffer_bytes(std::uint32_t max_places, std::uint32_t max_vocabulary_words,
                                  std::uint32_t max_query_words);

 private:
  // Per place.
  std::vector<double> score_;       // the corrected score, valid where place_mark_ is set
  std::vector<double> default_;     // the score of a query that observed nothing
  std::vector<std::uint32_t> order_, touched_;  // places by default (best first); this query's places
  std::vector<std::uint8_t> place_mark_;
  // Per word: terms_[8q + 2z + zp] for z, zp in {0, 1}: [0..4) the correction of a place that
  // observed q ([0] holds the default's term instead), [4..8) the new place's term.
  std::vector<double> terms_;
  std::vector<std::uint32_t> child_begin_, children_, active_;  // the tree's children (CSR); the words to score
  std::vector<std::uint8_t> in_query_, mark_;
  std::vector<std::uint32_t> query_;
  std::uint32_t max_places_, max_vocabulary_, max_words_;
  // What prepare() computed for.
  PlaceIndexView prepared_{};
  FabMapConfig prepared_cfg_{};
  bool ready_ = false;
  double new_default_ = 0;            // the new place's score for a query that observed nothing
  double default_max_ = 0, default_sum_ = 0;  // max default; sum of exp(default - max) over all places
};

}  // namespace dub4
