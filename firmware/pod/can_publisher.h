#pragma once
// Everything the pod says on CAN (docs/CAN.md) goes through here: the pose of each frame (4 frames
// sharing one alive counter), velocity and accuracy, and the status heartbeat from its own thread.
// Sends are serialised by a mutex held for a few frames' worth of work; write errors are counted and
// reported, never fatal. Converts from dub4's vehicle axes (X forward, Y right, Z down) to the
// message set's (x forward, y left, z up).
#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <mutex>

#include "firmware/can/dub4_messages.h"
#include "hal/can/can_bus.h"

namespace dub4::pod {

// T_node_robot (dub4 axes) as the pose message carries it: message axes, roll/pitch/yaw; node and
// map revision not set.
can::PoseMessage message_pose(const Eigen::Isometry3d& T_node_robot);

// The 1-sigma accuracy of T_node_robot in message axes, from the localiser's covariance (of
// T_node_robot^-1 in the solver's Delta coordinates, translation then rotation, perturbed on the left
// in the robot's frame; LocaliserOutput::covariance): rotated into the node's frame, whose axes the
// pose is given in. The axis flips to message axes keep the diagonal.
can::AccuracyMessage message_accuracy(const Eigen::Isometry3d& T_node_robot, const Eigen::Matrix<double, 6, 6>& cov);

class CanPublisher {
 public:
  explicit CanPublisher(hal::CanBus* bus) : bus_(bus) {}  // null: publish nowhere (--can none)

  // pose: message_pose() with node and map revision; accuracy: message_accuracy(), or all not
  // available; velocity in dub4 axes.
  void publish_pose(const can::PoseMessage& pose, const can::AccuracyMessage& accuracy,
                    const Eigen::Vector3d& velocity_mps, double yaw_rate_radps);
  void publish_status(const can::StatusMessage& s);

  std::uint64_t frames_written() const { return written_.load(); }
  std::uint64_t write_errors() const { return errors_.load(); }
  bool healthy() const { return healthy_.load(); }

 private:
  void send(const hal::CanFrame& f);
  void flush();  // with the mutex held
  hal::CanBus* bus_;
  std::mutex mutex_;
  std::uint8_t pose_counter_ = 0, status_counter_ = 0;
  std::atomic<std::uint64_t> written_{0}, errors_{0};
  std::atomic<bool> healthy_{true};
};

}  // namespace dub4::pod
