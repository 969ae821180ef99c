// dub4-place's precision-recall on hand-made scores: every figure worked out by hand from the
// definitions in tools/place/precision_recall.h.
#include <gtest/gtest.h>

#include <cmath>

#include "tools/place/precision_recall.h"

using namespace dub4::place;

namespace {

QueryMatch m(int best, double score) { return {best, score, 0}; }

}  // namespace

TEST(PrecisionRecall, FiveQueriesByHand) {
  // Tolerance 0: query i is correct only at place i. Scores descending: correct, wrong, correct,
  // correct, wrong.
  const std::vector<QueryMatch> q = {m(0, 0.9), m(3, 0.8), m(2, 0.7), m(3, 0.6), m(0, 0.5)};
  const PrCurve c = precision_recall(q, 5, 0);
  EXPECT_EQ(c.queries, 5);
  EXPECT_EQ(c.with_true_match, 5);
  EXPECT_EQ(c.correct, 3);
  ASSERT_EQ(c.points.size(), 5u);
  const int accepted[] = {1, 2, 3, 4, 5}, correct[] = {1, 1, 2, 3, 3};
  const double precision[] = {1, 0.5, 2.0 / 3, 0.75, 0.6}, recall[] = {0.2, 0.2, 0.4, 0.6, 0.6};
  const double threshold[] = {0.9, 0.8, 0.7, 0.6, 0.5};
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(c.points[k].accepted, accepted[k]) << k;
    EXPECT_EQ(c.points[k].correct, correct[k]) << k;
    EXPECT_DOUBLE_EQ(c.points[k].precision, precision[k]) << k;
    EXPECT_DOUBLE_EQ(c.points[k].recall, recall[k]) << k;
    EXPECT_EQ(c.points[k].threshold, threshold[k]) << k;
  }
  // Average precision: 0.2 * 1 + 0 * 0.5 + 0.2 * 2/3 + 0.2 * 0.75 + 0 * 0.6.
  EXPECT_DOUBLE_EQ(c.auc, 0.2 + 0.2 * 2.0 / 3 + 0.2 * 0.75);
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 0.2);
  EXPECT_DOUBLE_EQ(c.recall_at_1, 0.6);
}

TEST(PrecisionRecall, ToleranceCountsNeighboursAsCorrect) {
  // Tolerance 1: queries 0 -> 1, 2 -> 3 and 3 -> 4 are correct (one image off), 1 -> 3 and 4 -> 0
  // are not; the same pattern as above, so the same figures.
  const std::vector<QueryMatch> q = {m(1, 0.9), m(3, 0.8), m(3, 0.7), m(4, 0.6), m(0, 0.5)};
  const PrCurve c = precision_recall(q, 5, 1);
  EXPECT_EQ(c.correct, 3);
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 0.2);
  EXPECT_DOUBLE_EQ(c.recall_at_1, 0.6);
  EXPECT_DOUBLE_EQ(c.auc, 0.2 * 1 + 0.2 * 2.0 / 3 + 0.2 * 0.75);
  EXPECT_TRUE(is_correct(4, 3, 1));
  EXPECT_FALSE(is_correct(4, 2, 1));
  EXPECT_FALSE(is_correct(0, -1, 1000));
}

TEST(PrecisionRecall, PerfectRankingReachesFullRecallAtFullPrecision) {
  const std::vector<QueryMatch> q = {m(0, 5), m(1, 4), m(2, 3), m(3, 2)};
  const PrCurve c = precision_recall(q, 4, 0);
  EXPECT_DOUBLE_EQ(c.auc, 1.0);
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 1.0);
  EXPECT_DOUBLE_EQ(c.recall_at_1, 1.0);
}

TEST(PrecisionRecall, MostConfidentWrongMeansNoRecallAtFullPrecision) {
  // The wrong match scores highest, then three correct ones.
  const std::vector<QueryMatch> q = {m(0, 2), m(3, 9), m(2, 1), m(3, 0)};
  const PrCurve c = precision_recall(q, 4, 0);
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 0.0);
  EXPECT_DOUBLE_EQ(c.recall_at_1, 0.75);
  // Points: (1 accepted, 0 correct), (2, 1), (3, 2), (4, 3): 0.25 * 1/2 + 0.25 * 2/3 + 0.25 * 3/4.
  EXPECT_DOUBLE_EQ(c.auc, 0.25 * (0.5 + 2.0 / 3 + 0.75));
}

TEST(PrecisionRecall, TiesAreAcceptedTogether) {
  // Queries 0..2 tie at the top: one of them is wrong, so the first point already has precision 2/3
  // whatever order the sort leaves them in.
  const std::vector<QueryMatch> q = {m(0, 1), m(0, 1), m(2, 1), m(3, 0.5)};
  const PrCurve c = precision_recall(q, 4, 0);
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_EQ(c.points[0].accepted, 3);
  EXPECT_EQ(c.points[0].correct, 2);
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 0.0);
  EXPECT_DOUBLE_EQ(c.auc, 0.5 * 2.0 / 3 + 0.25 * 0.75);
}

TEST(PrecisionRecall, QueriesBeyondTheReferenceHaveNoTrueMatch) {
  // Reference of 2 images, tolerance 1: queries 0..2 have a true match, query 3 does not (3 - 1 > 1).
  // Query 3's best place can only be a false positive; queries without a best place are never accepted.
  EXPECT_TRUE(has_true_match(2, 2, 1));
  EXPECT_FALSE(has_true_match(3, 2, 1));
  const std::vector<QueryMatch> q = {m(0, 4), m(-1, 9), m(1, 3), m(1, 2)};
  const PrCurve c = precision_recall(q, 2, 1);
  EXPECT_EQ(c.with_true_match, 3);
  EXPECT_EQ(c.correct, 2);
  ASSERT_EQ(c.points.size(), 3u);  // query 1 has no best place: no point of its own
  EXPECT_DOUBLE_EQ(c.recall_at_100_precision, 2.0 / 3);
  EXPECT_DOUBLE_EQ(c.recall_at_1, 2.0 / 3);
  EXPECT_DOUBLE_EQ(c.auc, 1.0 / 3 + 1.0 / 3);
  EXPECT_DOUBLE_EQ(c.points[2].precision, 2.0 / 3);
}

TEST(PrecisionRecall, EmptyAndNanScores) {
  const PrCurve e = precision_recall({}, 3, 1);
  EXPECT_EQ(e.points.size(), 0u);
  EXPECT_EQ(e.auc, 0);
  EXPECT_EQ(e.recall_at_1, 0);
  // A NaN score ranks last instead of breaking the sort.
  const std::vector<QueryMatch> q = {m(0, std::nan("")), m(1, 1), m(2, 2)};
  const PrCurve c = precision_recall(q, 3, 0);
  ASSERT_EQ(c.points.size(), 3u);
  EXPECT_EQ(c.points[0].threshold, 2);
  EXPECT_TRUE(std::isnan(c.points[2].threshold) || c.points[2].threshold < 0);
  EXPECT_DOUBLE_EQ(c.auc, 1.0);
}
