#pragma once
// The thesis's failure measure (§3.2.1, eq. 3.1): a traverse of length y is cut into the stretches d_i
// it drove without a successful localisation, and P(x > X) = sum_{d_i > X} d_i / y, the portion of the
// route driven open-loop for more than X metres. One implementation, for dub4-eval, its report and
// `dub4 bench`. It scores: feed it distances measured by ground truth, never the localiser's own.
#include <cstddef>
#include <vector>

namespace dub4 {

class OpenLoopStretches {
 public:
  // One frame: step_m driven since the previous one, and whether this frame localised.
  void frame(double step_m, bool localised) {
    driven_m_ += step_m;
    if (localised) close();
    else current_ += step_m;
  }
  // The traverse ended: a stretch still open counts as it is.
  void finish() { close(); }
  const std::vector<double>& stretches() const { return d_; }
  double driven_m() const { return driven_m_; }

 private:
  void close() {
    if (current_ > 0) d_.push_back(current_);
    current_ = 0;
  }
  std::vector<double> d_;
  double driven_m_ = 0, current_ = 0;
};

// P(x > X), strictly greater; 0 for a traverse of no length.
inline double p_open_loop(const double* d, std::size_t n, double driven_m, double X) {
  if (!(driven_m > 0)) return 0;
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += d[i] > X ? d[i] : 0;
  return sum / driven_m;
}
inline double p_open_loop(const std::vector<double>& d, double driven_m, double X) {
  return p_open_loop(d.data(), d.size(), driven_m, X);
}

}  // namespace dub4
