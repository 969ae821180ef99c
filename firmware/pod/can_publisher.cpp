#include "firmware/pod/can_publisher.h"

#include <algorithm>
#include <cmath>

namespace dub4::pod {

void CanPublisher::send(const hal::CanFrame& f) {
  if (!bus_) return;
  if (bus_->send(f) == hal::CanError::ok) {
    written_.fetch_add(1, std::memory_order_relaxed);
    healthy_.store(true, std::memory_order_relaxed);
  } else {
    errors_.fetch_add(1, std::memory_order_relaxed);
    healthy_.store(false, std::memory_order_relaxed);
  }
}

namespace {
// dub4 axes -> message axes: flip Y and Z (a rotation by pi about X, its own inverse).
const Eigen::Matrix3d& flip() {
  static const Eigen::Matrix3d D = Eigen::Vector3d(1, -1, -1).asDiagonal();
  return D;
}
}  // namespace

can::PoseMessage message_pose(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d& D = flip();
  const Eigen::Matrix3d R = D * T.linear() * D;
  const Eigen::Vector3d t = D * T.translation();
  can::PoseMessage p;
  p.x_m = t.x(), p.y_m = t.y(), p.z_m = t.z();
  p.yaw_rad = std::atan2(R(1, 0), R(0, 0));
  p.pitch_rad = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  p.roll_rad = std::atan2(R(2, 1), R(2, 2));
  return p;
}

can::AccuracyMessage message_accuracy(const Eigen::Isometry3d& T, const Eigen::Matrix<double, 6, 6>& cov) {
  // T_live_node' = T(Delta) T_live_node gives T_node_live' = T_node_live T(Delta)^-1: to first order the
  // position moves by -R_node_live d and the attitude by -R_node_live phi, so both blocks turn by R.
  const Eigen::Matrix3d& R = T.linear();
  const Eigen::Matrix3d Ct = R * cov.topLeftCorner<3, 3>() * R.transpose();
  const Eigen::Matrix3d Cr = R * cov.bottomRightCorner<3, 3>() * R.transpose();
  can::AccuracyMessage a;
  a.sigma_x_m = std::sqrt(std::max(0.0, Ct(0, 0)));
  a.sigma_y_m = std::sqrt(std::max(0.0, Ct(1, 1)));
  a.sigma_z_m = std::sqrt(std::max(0.0, Ct(2, 2)));
  a.sigma_yaw_rad = std::sqrt(std::max(0.0, Cr(2, 2)));  // about Z (down; message z up: same axis)
  return a;
}

void CanPublisher::publish_pose(const can::PoseMessage& p, const can::AccuracyMessage& acc, const Eigen::Vector3d& v,
                                double yaw_rate) {
  can::VelocityMessage vel;
  const Eigen::Vector3d vm = flip() * v;
  vel.vx_mps = vm.x(), vel.vy_mps = vm.y(), vel.yaw_rate_radps = -yaw_rate;
  hal::CanFrame frames[can::kPoseFrames + 2];
  int n = 0;
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint8_t c = pose_counter_;
  pose_counter_ = can::next_counter(pose_counter_);
  can::encode_pose(p, c, frames, n);  // every frame of one pose carries the same counter
  can::encode_velocity(vel, c, frames[n++]);
  can::encode_accuracy(acc, c, frames[n++]);
  for (int k = 0; k < n; ++k) send(frames[k]);
  flush();
}

void CanPublisher::flush() {
  if (!bus_) return;
  if (bus_->flush() != hal::CanError::ok) {
    errors_.fetch_add(1, std::memory_order_relaxed);
    healthy_.store(false, std::memory_order_relaxed);
  }
}

void CanPublisher::publish_status(const can::StatusMessage& s) {
  hal::CanFrame f[2];
  std::lock_guard<std::mutex> lock(mutex_);
  can::encode_status(s, status_counter_, f[0]);
  can::encode_status_ext(s, status_counter_, f[1]);  // the heartbeat's second frame, same counter
  status_counter_ = can::next_counter(status_counter_);
  send(f[0]);
  send(f[1]);
  flush();
}

}  // namespace dub4::pod
