#include "core/localise/experience_policy.h"

namespace dub4 {

void ExperiencePolicy::frame(double time, const Eigen::Isometry3d& motion, const Eigen::Matrix<double, 6, 6>& vo_cov,
                             bool vo_new_node, const LocaliserOutput& out, std::uint32_t node_before,
                             const Eigen::Isometry3d& T_before, const Eigen::Matrix<double, 6, 6>& cov_before) {
  if (out.state == LocaliserState::Uninitialised) return;
  if (!out.localised) {
    if (!active_) {
      // The robot leaves the map here: this frame is the first node, placed by the prior (the last
      // fix carried by VO, or before any fix the configured start).
      active_ = true;
      length_m_ = 0;
      T_last_k_.setIdentity();
      cov_.setZero();
      sink_.begin(node_before, T_before, cov_before, time);
      sink_.add_node(time, Eigen::Isometry3d::Identity(), Eigen::Matrix<double, 6, 6>::Zero());
      return;
    }
    T_last_k_ = T_last_k_ * motion.inverse();
    cov_ += vo_cov;  // first order: per-frame uncertainties add along the chain
    length_m_ += motion.translation().norm();
    if (vo_new_node) {
      sink_.add_node(time, T_last_k_, cov_);
      T_last_k_.setIdentity();
      cov_.setZero();
    }
    return;
  }
  if (!active_) return;
  active_ = false;
  if (length_m_ < min_length_m_) {
    sink_.abandon();
    return;
  }
  // Localised again: the matched node seen from the stretch's last node.
  sink_.end(true, out.node, T_last_k_ * motion.inverse() * out.T_node_robot.inverse(), cov_ + vo_cov + out.covariance,
            length_m_);
}

void ExperiencePolicy::finish() {
  if (!active_) return;
  active_ = false;
  if (length_m_ >= min_length_m_)
    sink_.end(false, 0, Eigen::Isometry3d::Identity(), Eigen::Matrix<double, 6, 6>::Zero(), length_m_);
  else sink_.abandon();
}

}  // namespace dub4
