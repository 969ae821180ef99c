#pragma once
// The experience policy (thesis §4.3.3) as a decision per frame, shared by the pod (which streams into
// its journal) and dub4-eval (which writes the host map): while localisation fails, the traverse's own
// VO nodes make a new experience; it is anchored to the map node the robot left, through the prior at
// the first failing frame, and linked to the node where it localises again, through that match.
// Stretches shorter than min_length_m are abandoned: VO bridges them. Distances are the motion's (VO, or
// its constant-velocity stand-in), never ground truth: the policy decides on what the pod knows.
// No allocation.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/localise/localiser.h"

namespace dub4 {

// Where the policy's decisions go. `frame` marks the frame whose features become the node.
class ExperienceSink {
 public:
  virtual ~ExperienceSink() = default;
  // Covariances are in the solver's Delta coordinates (translation, rotation) of the edge's transform.
  // cov_anchor_first: the prior's (the last fix carried by the motions since); cov_last_resume: the
  // stretch's last odometry plus the resuming match's.
  virtual void begin(std::uint32_t anchor_node, const Eigen::Isometry3d& T_anchor_first,
                     const Eigen::Matrix<double, 6, 6>& cov_anchor_first, double time) = 0;
  virtual void add_node(double time, const Eigen::Isometry3d& T_prev_this, const Eigen::Matrix<double, 6, 6>& cov) = 0;
  virtual void end(bool resumed, std::uint32_t resume_node, const Eigen::Isometry3d& T_last_resume,
                   const Eigen::Matrix<double, 6, 6>& cov_last_resume, double length_m) = 0;
  virtual void abandon() = 0;
};

class ExperiencePolicy {
 public:
  ExperiencePolicy(ExperienceSink& sink, double min_length_m) : sink_(sink), min_length_m_(min_length_m) {}

  // motion: T_k_km1 given to the localiser, motion_cov its covariance; node_before / T_before /
  // cov_before: its node, prior pose and the prior's covariance at this frame before the attempts.
  void frame(double time, const Eigen::Isometry3d& motion, const Eigen::Matrix<double, 6, 6>& motion_cov, bool vo_new_node,
             const LocaliserOutput& out, std::uint32_t node_before, const Eigen::Isometry3d& T_before,
             const Eigen::Matrix<double, 6, 6>& cov_before);
  void finish();  // the run ends: a stretch long enough is kept without a resume link
  bool recording() const { return active_; }

 private:
  ExperienceSink& sink_;
  double min_length_m_;
  bool active_ = false;
  double length_m_ = 0;
  Eigen::Isometry3d T_last_k_ = Eigen::Isometry3d::Identity();  // live frame in the stretch's last node
  Eigen::Matrix<double, 6, 6> cov_ = Eigen::Matrix<double, 6, 6>::Zero();
};

}  // namespace dub4
