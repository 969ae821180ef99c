#pragma once
// Odometry drift against ground truth, as the KITTI benchmark measures it: for every start frame and
// segment length L, the relative-pose error over the first stretch of path at least L long,
// translational error in % of L and rotational error in deg/m, averaged over all segments.
#include <Eigen/Geometry>
#include <vector>

namespace dub4::host {

using PoseList = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

struct SegmentErrors {
  double translational_pct = 0, rotational_deg_per_m = 0;
  int segments = 0;
  std::vector<double> lengths, t_pct_by_length, r_deg_per_m_by_length;
  std::vector<int> segments_by_length;
};

// The lengths the issue names: 10-40 m for paths under 200 m, 100-800 m for longer ones.
std::vector<double> default_segment_lengths(double path_length_m);

// gt and est are poses of the same frames in their own world frames (T_world_vehicle); `step` is the
// spacing of start frames (KITTI uses 10).
SegmentErrors segment_errors(const PoseList& gt, const PoseList& est, const std::vector<double>& lengths, int step);

double path_length(const PoseList& poses);

}  // namespace dub4::host
