#pragma once
// A linear SVM (thesis §6.2.3): the host trains it with dual coordinate descent (Hsieh et al. 2008,
// the L2-regularised squared-hinge solver of LIBLINEAR), written here. The bias is learnt as the
// weight of a constant feature. Positives and negatives get their own C so that a handful of
// positives is not drowned by the negatives. Deterministic: the visiting order comes from the seed.
// Host side only (allocates); the pod scores with the quantised PatchDetector (patch_detector.h).
#include <cstdint>
#include <vector>

namespace dub4 {

struct SvmConfig {
  double C = 0.1;               // for the negatives
  double positive_weight = 0;   // C of the positives = C * this; 0: n_negative / n_positive (balanced)
  int max_epochs = 60;
  double tolerance = 0.05;      // stop when the projected-gradient spread falls below this
  double bias_feature = 1.0;    // the constant feature's value
  std::uint64_t seed = 1;
};

struct LinearSvm {
  std::vector<float> w;  // one weight per feature
  float bias = 0;        // decision: w . x + bias > 0 is the positive class
  int epochs = 0;        // how many passes the solver ran
  float score(const float* x) const;
};

// x: n rows of dim features, row-major; y: +1 or -1 per row. Returns an empty w when n or dim is 0 or
// a class is missing.
LinearSvm train_linear_svm(const float* x, const std::int8_t* y, int n, int dim, const SvmConfig& cfg);

}  // namespace dub4
