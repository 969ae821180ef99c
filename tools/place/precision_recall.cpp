#include "tools/place/precision_recall.h"

#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <limits>

namespace dub4::place {

bool is_correct(int query, int best, int tolerance) { return best >= 0 && std::abs(best - query) <= tolerance; }

bool has_true_match(int query, int reference_count, int tolerance) {
  return reference_count > 0 && query >= 0 && query - tolerance <= reference_count - 1;
}

namespace {
// A NaN score (never produced by dub4-place) would break the sort's ordering: it ranks last.
double key(const QueryMatch& m) { return std::isnan(m.score) ? -std::numeric_limits<double>::infinity() : m.score; }
}  // namespace

PrCurve precision_recall(const std::vector<QueryMatch>& matches, int reference_count, int tolerance) {
  PrCurve c;
  c.reference_count = reference_count;
  c.tolerance = tolerance;
  c.queries = int(matches.size());
  std::vector<int> order;
  for (int i = 0; i < c.queries; ++i) {
    const QueryMatch& m = matches[std::size_t(i)];
    if (has_true_match(i, reference_count, tolerance)) ++c.with_true_match;
    if (m.best >= 0) order.push_back(i);
  }
  // Highest score first; equal scores form one point, so their order among themselves is irrelevant
  // (the query index only makes the sort deterministic).
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const double sa = key(matches[std::size_t(a)]), sb = key(matches[std::size_t(b)]);
    return sa != sb ? sa > sb : a < b;
  });
  int accepted = 0, correct = 0;
  double previous_recall = 0;
  bool perfect = true;  // no false positive accepted so far
  for (std::size_t k = 0; k < order.size();) {
    const double t = key(matches[std::size_t(order[k])]);
    for (; k < order.size() && key(matches[std::size_t(order[k])]) == t; ++k) {
      const int i = order[k];
      ++accepted;
      if (is_correct(i, matches[std::size_t(i)].best, tolerance)) ++correct;
    }
    PrPoint p;
    p.threshold = t;
    p.accepted = accepted;
    p.correct = correct;
    p.precision = double(correct) / accepted;
    p.recall = c.with_true_match > 0 ? double(correct) / c.with_true_match : 0;
    perfect = perfect && correct == accepted;
    if (perfect) c.recall_at_100_precision = p.recall;
    c.auc += (p.recall - previous_recall) * p.precision;
    previous_recall = p.recall;
    c.points.push_back(p);
  }
  c.correct = correct;
  c.recall_at_1 = c.with_true_match > 0 ? double(correct) / c.with_true_match : 0;
  return c;
}

}  // namespace dub4::place
