#include "tools/common/odometry_error.h"

#include <algorithm>
#include <cmath>

namespace dub4::host {

std::vector<double> default_segment_lengths(double path_length_m) {
  if (path_length_m < 200) return {10, 20, 30, 40};
  return {100, 200, 300, 400, 500, 600, 700, 800};
}

double path_length(const PoseList& p) {
  double d = 0;
  for (std::size_t i = 1; i < p.size(); ++i) d += (p[i].translation() - p[i - 1].translation()).norm();
  return d;
}

SegmentErrors segment_errors(const PoseList& gt, const PoseList& est, const std::vector<double>& lengths, int step) {
  SegmentErrors out;
  out.lengths = lengths;
  out.t_pct_by_length.assign(lengths.size(), 0);
  out.r_deg_per_m_by_length.assign(lengths.size(), 0);
  out.segments_by_length.assign(lengths.size(), 0);
  const std::size_t n = std::min(gt.size(), est.size());
  std::vector<double> dist(n, 0);
  for (std::size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  double t_sum = 0, r_sum = 0;
  for (std::size_t first = 0; first < n; first += std::size_t(std::max(1, step))) {
    for (std::size_t k = 0; k < lengths.size(); ++k) {
      std::size_t last = first;
      while (last < n && dist[last] - dist[first] < lengths[k]) ++last;
      if (last >= n) continue;
      const Eigen::Isometry3d d_gt = gt[first].inverse() * gt[last];
      const Eigen::Isometry3d d_est = est[first].inverse() * est[last];
      const Eigen::Isometry3d e = d_est.inverse() * d_gt;
      const double t_err = e.translation().norm() / lengths[k];
      const double cos_a = std::clamp((e.linear().trace() - 1.0) / 2.0, -1.0, 1.0);
      const double r_err = std::acos(cos_a) * 180.0 / M_PI / lengths[k];
      out.t_pct_by_length[k] += 100 * t_err;
      out.r_deg_per_m_by_length[k] += r_err;
      ++out.segments_by_length[k];
      t_sum += 100 * t_err;
      r_sum += r_err;
      ++out.segments;
    }
  }
  for (std::size_t k = 0; k < lengths.size(); ++k)
    if (out.segments_by_length[k]) {
      out.t_pct_by_length[k] /= out.segments_by_length[k];
      out.r_deg_per_m_by_length[k] /= out.segments_by_length[k];
    }
  if (out.segments) {
    out.translational_pct = t_sum / out.segments;
    out.rotational_deg_per_m = r_sum / out.segments;
  }
  return out;
}

}  // namespace dub4::host
