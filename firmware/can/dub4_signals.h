#pragma once
// Every dub4 CAN message and signal in one table; dub4.dbc and docs/CAN.md describe the same.
// All frames: classic CAN, standard 11-bit id, 8 bytes, Intel byte order. Bits 0..7 are the E2E
// CRC and bits 8..11 the alive counter (e2e.h) in every message; the signals start at bit 12.
#include <cstdint>

#include "firmware/can/signal_codec.h"

namespace dub4::can {

struct MessageSpec {
  const char* name;      // as in dub4.dbc
  std::uint32_t id;      // CAN id
  std::uint16_t data_id; // E2E data id (0xD000 | id), never sent
};

namespace msg {
inline constexpr MessageSpec status{"DUB4_Status", 0x300, 0xD300};
inline constexpr MessageSpec status_ext{"DUB4_StatusExt", 0x301, 0xD301};  // sent with every DUB4_Status
inline constexpr MessageSpec pose_xy{"DUB4_PoseXY", 0x310, 0xD310};
inline constexpr MessageSpec pose_z_yaw{"DUB4_PoseZYaw", 0x311, 0xD311};
inline constexpr MessageSpec pose_roll_pitch{"DUB4_PoseRollPitch", 0x312, 0xD312};
inline constexpr MessageSpec pose_node{"DUB4_PoseNode", 0x313, 0xD313};
inline constexpr MessageSpec velocity{"DUB4_Velocity", 0x320, 0xD320};
inline constexpr MessageSpec accuracy{"DUB4_Accuracy", 0x330, 0xD330};
inline constexpr MessageSpec all[] = {status, status_ext, pose_xy, pose_z_yaw, pose_roll_pitch, pose_node, velocity, accuracy};
}  // namespace msg

constexpr int kFrameLen = 8;

namespace sig {
using R = OutOfRange;
// Pose of the vehicle in the frame of the current map node.
inline constexpr SignalSpec x{"X", 16, 24, true, 0.001, 0, R::not_available, "m"};
inline constexpr SignalSpec y{"Y", 40, 24, true, 0.001, 0, R::not_available, "m"};
inline constexpr SignalSpec z{"Z", 16, 24, true, 0.001, 0, R::not_available, "m"};
inline constexpr SignalSpec yaw{"Yaw", 40, 16, true, 0.0001, 0, R::not_available, "rad"};
inline constexpr SignalSpec roll{"Roll", 16, 16, true, 0.0001, 0, R::not_available, "rad"};
inline constexpr SignalSpec pitch{"Pitch", 32, 16, true, 0.0001, 0, R::not_available, "rad"};
inline constexpr SignalSpec node_id{"NodeId", 16, 32, false, 1, 0, R::not_available, ""};
inline constexpr SignalSpec map_revision{"MapRevision", 48, 16, false, 1, 0, R::not_available, ""};
// Velocity of the vehicle in its own frame (x forward, y left), from visual odometry.
inline constexpr SignalSpec vx{"Vx", 16, 16, true, 0.01, 0, R::not_available, "m/s"};
inline constexpr SignalSpec vy{"Vy", 32, 16, true, 0.01, 0, R::not_available, "m/s"};
inline constexpr SignalSpec yaw_rate{"YawRate", 48, 16, true, 0.0001, 0, R::not_available, "rad/s"};
// 1-sigma accuracies from the pose solver's covariance; larger ones are sent as the maximum.
inline constexpr SignalSpec sigma_x{"SigmaX", 16, 12, false, 0.001, 0, R::saturate, "m"};
inline constexpr SignalSpec sigma_y{"SigmaY", 28, 12, false, 0.001, 0, R::saturate, "m"};
inline constexpr SignalSpec sigma_z{"SigmaZ", 40, 12, false, 0.001, 0, R::saturate, "m"};
inline constexpr SignalSpec sigma_yaw{"SigmaYaw", 52, 12, false, 0.0001, 0, R::saturate, "rad"};
// Status / heartbeat. The 1-bit flags have no "not available" value: a flag is set or it is not.
inline constexpr SignalSpec state{"State", 12, 4, false, 1, 0, R::not_available, ""};
inline constexpr int kPoseValidBit = 16, kVelocityValidBit = 17, kAccuracyValidBit = 18;
inline constexpr int kFaultBit0 = 19;  // five fault flags, bits 19..23, in the order of Fault
inline constexpr SignalSpec inliers{"InlierCount", 24, 10, false, 1, 0, R::saturate, ""};
inline constexpr SignalSpec open_loop{"OpenLoopDistance", 34, 12, false, 0.1, 0, R::saturate, "m"};
inline constexpr SignalSpec pose_age{"PoseAge", 46, 10, false, 0.002, 0, R::saturate, "s"};
inline constexpr SignalSpec deadline_misses{"DeadlineMisses", 56, 8, false, 1, 0, R::saturate, ""};
// Status extension (DUB4_Status has no free bit): camera frames the pod could not read and skipped,
// node records of the map that failed their checks, a refused configuration. Bits 14..15 and 56..63
// are reserved, sent as 0.
inline constexpr int kBadFrameBit = 12;
inline constexpr int kConfigRefusedBit = 13;
inline constexpr SignalSpec bad_frames{"BadFrames", 16, 16, false, 1, 0, R::saturate, ""};
inline constexpr SignalSpec consecutive_bad_frames{"ConsecutiveBadFrames", 32, 8, false, 1, 0, R::saturate, ""};
inline constexpr SignalSpec map_record_faults{"MapRecordFaults", 40, 16, false, 1, 0, R::saturate, ""};
}  // namespace sig

}  // namespace dub4::can
