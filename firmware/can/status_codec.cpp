// Status / heartbeat: DUB4_Status and its extension DUB4_StatusExt, sent together at 10 Hz or more
// whether or not camera frames arrive.
#include "firmware/can/dub4_messages.h"
#include "firmware/can/frame_helpers.h"

namespace dub4::can {

using detail::blank_frame;
using detail::check_frame;

namespace {
// Counts are integers with -1 for "not available"; beyond the range they saturate (to_raw).
double count_or_nan(int c) { return c < 0 ? NAN : double(c); }
int nan_or_count(double v) { return std::isnan(v) ? kCountNotAvailable : int(v); }
}  // namespace

bool encode_status(const StatusMessage& s, std::uint8_t counter, CanFrame& out) {
  out = blank_frame(msg::status);
  const std::uint8_t state = std::uint8_t(s.state) <= std::uint8_t(PodState::fault) ? std::uint8_t(s.state)
                                                                                       : std::uint8_t(PodState::not_available);
  put_raw(out.data, sig::state, state);
  put_bits(out.data, sig::kPoseValidBit, 1, s.pose_valid);
  put_bits(out.data, sig::kVelocityValidBit, 1, s.velocity_valid);
  put_bits(out.data, sig::kAccuracyValidBit, 1, s.accuracy_valid);
  put_bits(out.data, sig::kFaultBit0, 5, s.faults & kAllFaults);
  put_physical(out.data, sig::inliers, count_or_nan(s.inlier_count));
  put_physical(out.data, sig::open_loop, s.open_loop_distance_m);
  put_physical(out.data, sig::pose_age, s.pose_age_s);
  put_physical(out.data, sig::deadline_misses, count_or_nan(s.deadline_misses));
  return e2e_protect(out, msg::status.data_id, counter);
}

DecodeResult decode_status(const CanFrame& f, StatusMessage& out, std::uint8_t& counter) {
  if (const DecodeResult r = check_frame(f, msg::status, counter); r != DecodeResult::ok) return r;
  const std::uint8_t state = std::uint8_t(get_raw(f.data, sig::state));
  out.state = state <= std::uint8_t(PodState::fault) ? PodState(state) : PodState::not_available;
  out.pose_valid = get_bits(f.data, sig::kPoseValidBit, 1) != 0;
  out.velocity_valid = get_bits(f.data, sig::kVelocityValidBit, 1) != 0;
  out.accuracy_valid = get_bits(f.data, sig::kAccuracyValidBit, 1) != 0;
  out.faults = std::uint8_t(get_bits(f.data, sig::kFaultBit0, 5));
  out.inlier_count = nan_or_count(get_physical(f.data, sig::inliers));
  out.open_loop_distance_m = get_physical(f.data, sig::open_loop);
  out.pose_age_s = get_physical(f.data, sig::pose_age);
  out.deadline_misses = nan_or_count(get_physical(f.data, sig::deadline_misses));
  return DecodeResult::ok;
}

bool encode_status_ext(const StatusMessage& s, std::uint8_t counter, CanFrame& out) {
  out = blank_frame(msg::status_ext);
  put_bits(out.data, sig::kBadFrameBit, 1, s.bad_frame);
  put_bits(out.data, sig::kConfigRefusedBit, 1, s.config_refused);
  put_physical(out.data, sig::bad_frames, count_or_nan(s.bad_frames));
  put_physical(out.data, sig::consecutive_bad_frames, count_or_nan(s.consecutive_bad_frames));
  put_physical(out.data, sig::map_record_faults, count_or_nan(s.map_record_faults));
  return e2e_protect(out, msg::status_ext.data_id, counter);
}

DecodeResult decode_status_ext(const CanFrame& f, StatusMessage& out, std::uint8_t& counter) {
  if (const DecodeResult r = check_frame(f, msg::status_ext, counter); r != DecodeResult::ok) return r;
  out.bad_frame = get_bits(f.data, sig::kBadFrameBit, 1) != 0;
  out.config_refused = get_bits(f.data, sig::kConfigRefusedBit, 1) != 0;
  out.bad_frames = nan_or_count(get_physical(f.data, sig::bad_frames));
  out.consecutive_bad_frames = nan_or_count(get_physical(f.data, sig::consecutive_bad_frames));
  out.map_record_faults = nan_or_count(get_physical(f.data, sig::map_record_faults));
  return DecodeResult::ok;
}

}  // namespace dub4::can
