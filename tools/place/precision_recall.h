#pragma once
// Precision-recall of place recognition between two image sequences (dub4-place eval). Plain
// arithmetic on each query's best place and its confidence; the definitions, which
// docs/PLACE_RECOGNITION.md and `dub4-place eval --help` repeat:
//
// - Query i (0 .. Q-1) has a best place b_i (the reference image with the highest posterior; -1 when
//   it has none) and a score s_i, the confidence the threshold is swept on (dub4-place: the best
//   place's posterior on the logit scale, log p / (1 - p), which orders queries as p does but does not
//   round to 1.0 for confident ones).
// - Query i is correct when b_i >= 0 and |b_i - i| <= N (the tolerance). It has a true match when some
//   reference index j in [0, R) has |j - i| <= N, i.e. i - N <= R - 1. Queries without one can only
//   be false positives.
// - Threshold t accepts the queries with b_i >= 0 and s_i >= t. precision(t) = correct accepted /
//   accepted; recall(t) = correct accepted / queries with a true match.
// - The curve: one point per distinct score, from the highest down (queries with equal scores are
//   accepted together, so ties never split).
// - recall_at_100_precision: the highest recall of a point whose precision is exactly 1 (no false
//   positive accepted); 0 when the most confident query (or tie group) already holds a wrong match.
// - recall_at_1: the recall when every query is accepted: the share of the queries with a true match
//   whose best place is correct.
// - auc: the area under the curve as average precision, the sum over points k (in curve order) of
//   (recall_k - recall_{k-1}) * precision_k with recall_0 = 0 (a step curve, no interpolation).
#include <vector>

namespace dub4::place {

struct QueryMatch {
  int best = -1;           // best reference index; -1: none
  double score = 0;        // confidence the threshold sweeps (higher: more confident)
  double probability = 0;  // the best place's posterior, for reports
};

struct PrPoint {
  double threshold = 0;  // the score of this point's queries
  int accepted = 0, correct = 0;
  double precision = 1, recall = 0;
};

struct PrCurve {
  std::vector<PrPoint> points;  // highest threshold first
  int reference_count = 0, tolerance = 0;  // as given
  int queries = 0, with_true_match = 0, correct = 0;
  double auc = 0, recall_at_100_precision = 0, recall_at_1 = 0;
};

bool is_correct(int query, int best, int tolerance);
bool has_true_match(int query, int reference_count, int tolerance);

// matches[i] is query i's. reference_count >= 1, tolerance >= 0. Deterministic. A curve with no
// query that has a true match (only when there are no queries) has every figure 0.
PrCurve precision_recall(const std::vector<QueryMatch>& matches, int reference_count, int tolerance);

}  // namespace dub4::place
