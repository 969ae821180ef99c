#pragma once
// The dub4 CAN message set (docs/CAN.md, dub4.dbc): what the pod publishes, as physical values, and
// pure encoders/decoders between them and E2E-protected frames. No heap, no exceptions.
// "Not available": NaN in a double, the k...NotAvailable constant in an integer.
#include <cmath>
#include <cstdint>

#include "firmware/can/dub4_signals.h"
#include "firmware/can/e2e.h"
#include "hal/can/can_frame.h"

namespace dub4::can {

using hal::CanFrame;

constexpr std::uint32_t kNodeIdNotAvailable = 0xFFFFFFFF;
constexpr std::uint16_t kMapRevisionNotAvailable = 0xFFFF;
constexpr int kCountNotAvailable = -1;

// Pose of the vehicle in the frame of the current map node (x forward, y left, z up; radians).
// Angles are wrapped to [-pi, pi] when encoded.
struct PoseMessage {
  double x_m = NAN, y_m = NAN, z_m = NAN;
  double roll_rad = NAN, pitch_rad = NAN, yaw_rad = NAN;
  std::uint32_t node_id = kNodeIdNotAvailable;
  std::uint16_t map_revision = kMapRevisionNotAvailable;
};
constexpr int kPoseFrames = 4;  // DUB4_PoseXY, DUB4_PoseZYaw, DUB4_PoseRollPitch, DUB4_PoseNode

struct VelocityMessage {
  double vx_mps = NAN, vy_mps = NAN, yaw_rate_radps = NAN;
};

struct AccuracyMessage {
  double sigma_x_m = NAN, sigma_y_m = NAN, sigma_z_m = NAN, sigma_yaw_rad = NAN;
};

enum class PodState : std::uint8_t { init = 0, searching = 1, tracking = 2, coasting = 3, lost = 4, fault = 5,
                                     not_available = 15 };
enum Fault : std::uint8_t {
  kFaultSensorTimeout = 1 << 0,
  kFaultMapError = 1 << 1,
  kFaultCanError = 1 << 2,
  kFaultJournalError = 1 << 3,
  kFaultCalibrationError = 1 << 4,
};
constexpr std::uint8_t kAllFaults = 0x1F;

struct StatusMessage {
  PodState state = PodState::not_available;
  bool pose_valid = false, velocity_valid = false, accuracy_valid = false;
  std::uint8_t faults = 0;                    // Fault bits
  int inlier_count = kCountNotAvailable;      // of the last pose solve; saturates at 1022
  double open_loop_distance_m = NAN;          // travelled on VO alone since the last map fix
  double pose_age_s = NAN;                    // now minus the capture time of the last pose sent
  int deadline_misses = kCountNotAvailable;   // since start; saturates at 254
  // Carried by DUB4_StatusExt (encode_status_ext), sent with every DUB4_Status:
  bool bad_frame = false;                     // a camera frame was unreadable and skipped since the last heartbeat
  // The configuration (pod.yml, --set, a flag) or the camera's calibration was refused: the pod does
  // not run; it sends FAULT status until it exits (firmware/pod/refused_status.h).
  bool config_refused = false;
  int bad_frames = kCountNotAvailable;        // skipped since start; saturates at 65534
  int consecutive_bad_frames = kCountNotAvailable;  // the current run of them (0: the last frame was read); saturates at 254
  int map_record_faults = kCountNotAvailable; // map node records that failed their checks since start; saturates at 65534
};

// Encoders fill classic 8-byte frames (id, len, data; timestamp_us 0) and protect them with the
// given alive counter. They return false only if counter > kCounterMax.
bool encode_pose(const PoseMessage& pose, std::uint8_t counter, CanFrame out[], int& n);  // n = kPoseFrames
bool encode_velocity(const VelocityMessage& v, std::uint8_t counter, CanFrame& out);
bool encode_accuracy(const AccuracyMessage& a, std::uint8_t counter, CanFrame& out);
bool encode_status(const StatusMessage& s, std::uint8_t counter, CanFrame& out);
// DUB4_StatusExt: the fields of `s` DUB4_Status has no room for; sent after it with the same counter.
bool encode_status_ext(const StatusMessage& s, std::uint8_t counter, CanFrame& out);

enum class DecodeResult : std::uint8_t {
  ok,
  wrong_id,          // not the message asked for (or, for a pose, not one of its frames)
  wrong_length,      // not a classic 8-byte frame
  crc_mismatch,
  bad_counter,       // counter 15
  counter_mismatch,  // the frames of one pose carry different counters
  incomplete,        // a pose frame is missing
};
const char* to_string(DecodeResult r);

// Each checks id, length, CRC and counter; `counter` is the frame's alive counter on ok.
DecodeResult decode_velocity(const CanFrame& frame, VelocityMessage& out, std::uint8_t& counter);
DecodeResult decode_accuracy(const CanFrame& frame, AccuracyMessage& out, std::uint8_t& counter);
DecodeResult decode_status(const CanFrame& frame, StatusMessage& out, std::uint8_t& counter);
// Sets only the DUB4_StatusExt fields of `out` (bad_frame, config_refused, bad_frames,
// consecutive_bad_frames, map_record_faults).
DecodeResult decode_status_ext(const CanFrame& frame, StatusMessage& out, std::uint8_t& counter);
// The kPoseFrames frames of one pose, in any order.
DecodeResult decode_pose(const CanFrame frames[], int n, PoseMessage& out, std::uint8_t& counter);

// Collects pose frames as they arrive; a frame with a new counter starts a new pose.
class PoseAssembler {
 public:
  // ok when this frame completes a pose (then `out` and `counter` are set); incomplete while
  // waiting; an error for a frame that is not a valid pose frame (the partial pose is kept).
  DecodeResult add(const CanFrame& frame, PoseMessage& out, std::uint8_t& counter);

 private:
  CanFrame parts_[kPoseFrames];
  bool have_[kPoseFrames] = {};
  std::uint8_t counter_ = 0xFF;
};

}  // namespace dub4::can
