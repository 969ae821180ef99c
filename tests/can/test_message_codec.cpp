// Encoding and decoding of every dub4 message: round trips within quantisation, Intel byte order,
// "not available" values, out-of-range rules.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "firmware/can/dub4_messages.h"

using namespace dub4::can;

namespace {
constexpr double kPi = std::numbers::pi;

PoseMessage random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-8000.0, 8000.0), ang(-kPi, kPi);
  std::uniform_int_distribution<std::uint32_t> node(0, 0xFFFFFFFE);
  std::uniform_int_distribution<int> rev(0, 0xFFFE);
  PoseMessage p;
  p.x_m = pos(rng);
  p.y_m = pos(rng);
  p.z_m = pos(rng) / 100;
  p.roll_rad = ang(rng) / 4;
  p.pitch_rad = ang(rng) / 4;
  p.yaw_rad = ang(rng);
  p.node_id = node(rng);
  p.map_revision = std::uint16_t(rev(rng));
  return p;
}

double angle_diff(double a, double b) { return std::remainder(a - b, 2 * kPi); }
}  // namespace

TEST(PoseCodec, RandomPosesRoundTripWithinQuantisation) {
  std::mt19937 rng(6);
  for (int i = 0; i < 20000; ++i) {
    const PoseMessage p = random_pose(rng);
    CanFrame frames[kPoseFrames];
    int n = 0;
    const std::uint8_t counter = std::uint8_t(i % 15);
    ASSERT_TRUE(encode_pose(p, counter, frames, n));
    ASSERT_EQ(n, kPoseFrames);
    PoseMessage q;
    std::uint8_t c = 0xFF;
    ASSERT_EQ(decode_pose(frames, n, q, c), DecodeResult::ok);
    EXPECT_EQ(c, counter);
    // Half a step of 1 mm and of 0.0001 rad, plus rounding slack.
    EXPECT_LE(std::abs(q.x_m - p.x_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(q.y_m - p.y_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(q.z_m - p.z_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(angle_diff(q.roll_rad, p.roll_rad)), 0.00005 + 1e-9);
    EXPECT_LE(std::abs(angle_diff(q.pitch_rad, p.pitch_rad)), 0.00005 + 1e-9);
    EXPECT_LE(std::abs(angle_diff(q.yaw_rad, p.yaw_rad)), 0.00005 + 1e-9);
    EXPECT_EQ(q.node_id, p.node_id);
    EXPECT_EQ(q.map_revision, p.map_revision);
    if (HasFailure()) FAIL() << "pose " << i;
  }
}

TEST(PoseCodec, IntelByteOrderAndFrameLayout) {
  PoseMessage p;
  p.x_m = 0x123456 * 0.001;     // raw 0x123456 at bit 16: bytes 2..4 = 56 34 12
  p.y_m = -0.001;               // raw -1: bytes 5..7 = FF FF FF
  p.z_m = 0;
  p.yaw_rad = 0.0001 * 0x0A0B;  // raw 0x0A0B at bit 40: bytes 5..6 = 0B 0A
  p.roll_rad = p.pitch_rad = 0;
  p.node_id = 0xA1B2C3D4;
  p.map_revision = 0x0102;
  CanFrame f[kPoseFrames];
  int n = 0;
  ASSERT_TRUE(encode_pose(p, 9, f, n));
  const std::uint32_t ids[kPoseFrames] = {0x310, 0x311, 0x312, 0x313};
  for (int i = 0; i < kPoseFrames; ++i) {
    EXPECT_EQ(f[i].id, ids[i]);
    EXPECT_FALSE(f[i].extended);
    EXPECT_FALSE(f[i].fd);
    EXPECT_EQ(f[i].len, 8);
    EXPECT_EQ(f[i].data[1], 0x09) << "counter in the low nibble, reserved high nibble zero";
  }
  EXPECT_EQ(f[0].data[2], 0x56);
  EXPECT_EQ(f[0].data[3], 0x34);
  EXPECT_EQ(f[0].data[4], 0x12);
  EXPECT_EQ(f[0].data[5], 0xFF);
  EXPECT_EQ(f[0].data[6], 0xFF);
  EXPECT_EQ(f[0].data[7], 0xFF);
  EXPECT_EQ(f[1].data[5], 0x0B);
  EXPECT_EQ(f[1].data[6], 0x0A);
  EXPECT_EQ(f[1].data[7], 0x00);
  const std::uint8_t node[6] = {0xD4, 0xC3, 0xB2, 0xA1, 0x02, 0x01};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f[3].data[2 + i], node[i]);
}

TEST(PoseCodec, NotAvailableAndOutOfRange) {
  PoseMessage unknown;  // all NaN / not-available constants
  CanFrame f[kPoseFrames];
  int n = 0;
  ASSERT_TRUE(encode_pose(unknown, 0, f, n));
  // Signed NA is the most negative value: X = 0x800000 at bit 16.
  EXPECT_EQ(f[0].data[2], 0x00);
  EXPECT_EQ(f[0].data[3], 0x00);
  EXPECT_EQ(f[0].data[4], 0x80);
  for (int i = 2; i < 8; ++i) EXPECT_EQ(f[3].data[i], 0xFF) << "node id and revision all ones";
  PoseMessage q;
  std::uint8_t c;
  ASSERT_EQ(decode_pose(f, n, q, c), DecodeResult::ok);
  EXPECT_TRUE(std::isnan(q.x_m) && std::isnan(q.y_m) && std::isnan(q.z_m));
  EXPECT_TRUE(std::isnan(q.roll_rad) && std::isnan(q.pitch_rad) && std::isnan(q.yaw_rad));
  EXPECT_EQ(q.node_id, kNodeIdNotAvailable);
  EXPECT_EQ(q.map_revision, kMapRevisionNotAvailable);

  // Beyond +-8388.607 m a position is not available rather than wrong; angles wrap.
  PoseMessage far;
  far.x_m = 9000;
  far.y_m = -8388.607;
  far.z_m = INFINITY;
  far.yaw_rad = 3 * kPi + 0.5;
  far.roll_rad = -2 * kPi - 0.25;
  far.pitch_rad = 0.1;
  ASSERT_TRUE(encode_pose(far, 1, f, n));
  ASSERT_EQ(decode_pose(f, n, q, c), DecodeResult::ok);
  EXPECT_TRUE(std::isnan(q.x_m));
  EXPECT_NEAR(q.y_m, -8388.607, 1e-9);
  EXPECT_TRUE(std::isnan(q.z_m));
  EXPECT_NEAR(q.yaw_rad, -kPi + 0.5, 0.00005 + 1e-12);
  EXPECT_NEAR(q.roll_rad, -0.25, 0.00005 + 1e-12);
  EXPECT_NEAR(q.pitch_rad, 0.1, 0.00005 + 1e-12);
}

TEST(MotionCodec, VelocityAndAccuracyRoundTrip) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> v(-327, 327), w(-3.27, 3.27), sd(0, 4.09), sy(0, 0.409);
  for (int i = 0; i < 5000; ++i) {
    const VelocityMessage vel{v(rng), v(rng), w(rng)};
    CanFrame f;
    ASSERT_TRUE(encode_velocity(vel, 4, f));
    EXPECT_EQ(f.id, 0x320u);
    VelocityMessage vq;
    std::uint8_t c;
    ASSERT_EQ(decode_velocity(f, vq, c), DecodeResult::ok);
    EXPECT_LE(std::abs(vq.vx_mps - vel.vx_mps), 0.005 + 1e-9);
    EXPECT_LE(std::abs(vq.vy_mps - vel.vy_mps), 0.005 + 1e-9);
    EXPECT_LE(std::abs(vq.yaw_rate_radps - vel.yaw_rate_radps), 0.00005 + 1e-9);

    const AccuracyMessage acc{sd(rng), sd(rng), sd(rng), sy(rng)};
    ASSERT_TRUE(encode_accuracy(acc, 5, f));
    EXPECT_EQ(f.id, 0x330u);
    AccuracyMessage aq;
    ASSERT_EQ(decode_accuracy(f, aq, c), DecodeResult::ok);
    EXPECT_LE(std::abs(aq.sigma_x_m - acc.sigma_x_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(aq.sigma_y_m - acc.sigma_y_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(aq.sigma_z_m - acc.sigma_z_m), 0.0005 + 1e-9);
    EXPECT_LE(std::abs(aq.sigma_yaw_rad - acc.sigma_yaw_rad), 0.00005 + 1e-9);
    if (HasFailure()) FAIL() << "sample " << i;
  }
}

TEST(MotionCodec, LargeSigmasSaturateAndNaNIsNotAvailable) {
  const AccuracyMessage acc{100.0, NAN, -1.0, 7.0};
  CanFrame f;
  ASSERT_TRUE(encode_accuracy(acc, 0, f));
  AccuracyMessage q;
  std::uint8_t c;
  ASSERT_EQ(decode_accuracy(f, q, c), DecodeResult::ok);
  EXPECT_NEAR(q.sigma_x_m, 4.094, 1e-9);  // "at least 4.094 m"
  EXPECT_TRUE(std::isnan(q.sigma_y_m));
  EXPECT_NEAR(q.sigma_z_m, 0.0, 1e-12);
  EXPECT_NEAR(q.sigma_yaw_rad, 0.4094, 1e-9);
  const VelocityMessage fast{400.0, NAN, -5.0};
  ASSERT_TRUE(encode_velocity(fast, 0, f));
  VelocityMessage v;
  ASSERT_EQ(decode_velocity(f, v, c), DecodeResult::ok);
  EXPECT_TRUE(std::isnan(v.vx_mps) && std::isnan(v.vy_mps) && std::isnan(v.yaw_rate_radps));
}

TEST(StatusCodec, EveryStateAndFlagRoundTrips) {
  const PodState states[] = {PodState::init, PodState::searching, PodState::tracking,
                             PodState::coasting, PodState::lost, PodState::fault};
  for (PodState st : states) {
    for (int faults = 0; faults <= kAllFaults; ++faults) {
      StatusMessage s;
      s.state = st;
      s.pose_valid = faults & 1;
      s.velocity_valid = faults & 2;
      s.accuracy_valid = faults & 4;
      s.faults = std::uint8_t(faults);
      s.inlier_count = faults * 31;
      s.open_loop_distance_m = faults * 12.3;
      s.pose_age_s = faults * 0.061;
      s.deadline_misses = faults * 7;
      CanFrame f;
      ASSERT_TRUE(encode_status(s, std::uint8_t(faults % 15), f));
      EXPECT_EQ(f.id, 0x300u);
      StatusMessage q;
      std::uint8_t c;
      ASSERT_EQ(decode_status(f, q, c), DecodeResult::ok);
      EXPECT_EQ(c, faults % 15);
      EXPECT_EQ(q.state, st);
      EXPECT_EQ(q.pose_valid, s.pose_valid);
      EXPECT_EQ(q.velocity_valid, s.velocity_valid);
      EXPECT_EQ(q.accuracy_valid, s.accuracy_valid);
      EXPECT_EQ(q.faults, s.faults);
      EXPECT_EQ(q.inlier_count, s.inlier_count);
      EXPECT_NEAR(q.open_loop_distance_m, s.open_loop_distance_m, 0.05 + 1e-9);
      EXPECT_NEAR(q.pose_age_s, s.pose_age_s, 0.001 + 1e-9);
      EXPECT_EQ(q.deadline_misses, s.deadline_misses);
    }
  }
}

TEST(StatusCodec, NotAvailableAndSaturation) {
  StatusMessage s;  // state and every value not available
  CanFrame f;
  ASSERT_TRUE(encode_status(s, 0, f));
  StatusMessage q;
  std::uint8_t c;
  ASSERT_EQ(decode_status(f, q, c), DecodeResult::ok);
  EXPECT_EQ(q.state, PodState::not_available);
  EXPECT_EQ(f.data[1] >> 4, 15) << "state NA is all ones";
  EXPECT_EQ(q.inlier_count, kCountNotAvailable);
  EXPECT_TRUE(std::isnan(q.open_loop_distance_m));
  EXPECT_TRUE(std::isnan(q.pose_age_s));
  EXPECT_EQ(q.deadline_misses, kCountNotAvailable);
  EXPECT_EQ(f.data[7], 0xFF);

  s.state = PodState(9);  // not a state: sent as not available
  s.inlier_count = 5000;
  s.open_loop_distance_m = 1e6;
  s.pose_age_s = 60;
  s.deadline_misses = 100000;
  s.faults = 0xFF;  // bits beyond the five faults are not sent
  ASSERT_TRUE(encode_status(s, 0, f));
  ASSERT_EQ(decode_status(f, q, c), DecodeResult::ok);
  EXPECT_EQ(q.state, PodState::not_available);
  EXPECT_EQ(q.inlier_count, 1022);
  EXPECT_NEAR(q.open_loop_distance_m, 409.4, 1e-9);
  EXPECT_NEAR(q.pose_age_s, 2.044, 1e-9);
  EXPECT_EQ(q.deadline_misses, 254);
  EXPECT_EQ(q.faults, kAllFaults);
}

// DUB4_StatusExt (issue 14): the bad-frame flag and counters, with the status message's counter.
TEST(StatusCodec, TheExtensionCarriesBadFramesAndMapRecordFaults) {
  for (int i = 0; i < 40; ++i) {
    StatusMessage s;
    s.bad_frame = i % 2;
    s.config_refused = i % 3 == 1;
    s.bad_frames = i * 1601;
    s.consecutive_bad_frames = i * 6;
    s.map_record_faults = i * 977;
    CanFrame f;
    ASSERT_TRUE(encode_status_ext(s, std::uint8_t(i % 15), f));
    EXPECT_EQ(f.id, 0x301u);
    EXPECT_EQ(f.data[1] >> 6, 0) << "bits 14..15 are reserved";
    EXPECT_EQ((f.data[1] >> 5) & 1, s.config_refused ? 1 : 0) << "bit 13: FaultConfigRefused";
    EXPECT_EQ(f.data[7], 0) << "bits 56..63 are reserved";
    StatusMessage q;
    std::uint8_t c = 0xFF;
    ASSERT_EQ(decode_status_ext(f, q, c), DecodeResult::ok);
    EXPECT_EQ(c, i % 15);
    EXPECT_EQ(q.bad_frame, s.bad_frame);
    EXPECT_EQ(q.config_refused, s.config_refused);
    EXPECT_EQ(q.bad_frames, s.bad_frames);
    EXPECT_EQ(q.consecutive_bad_frames, s.consecutive_bad_frames);
    EXPECT_EQ(q.map_record_faults, s.map_record_faults);
    EXPECT_EQ(q.state, PodState::not_available) << "the extension sets only its own fields";
    EXPECT_EQ(decode_status(f, q, c), DecodeResult::wrong_id);
  }
  StatusMessage na;  // counts not available: all ones
  CanFrame f;
  ASSERT_TRUE(encode_status_ext(na, 0, f));
  StatusMessage q;
  q.bad_frames = q.consecutive_bad_frames = q.map_record_faults = 7;
  std::uint8_t c;
  ASSERT_EQ(decode_status_ext(f, q, c), DecodeResult::ok);
  EXPECT_FALSE(q.bad_frame);
  EXPECT_FALSE(q.config_refused);
  EXPECT_EQ(q.bad_frames, kCountNotAvailable);
  EXPECT_EQ(q.consecutive_bad_frames, kCountNotAvailable);
  EXPECT_EQ(q.map_record_faults, kCountNotAvailable);
  StatusMessage big;
  big.bad_frames = 1 << 20, big.consecutive_bad_frames = 1000, big.map_record_faults = 1 << 20;
  ASSERT_TRUE(encode_status_ext(big, 0, f));
  ASSERT_EQ(decode_status_ext(f, q, c), DecodeResult::ok);
  EXPECT_EQ(q.bad_frames, 65534);
  EXPECT_EQ(q.consecutive_bad_frames, 254);
  EXPECT_EQ(q.map_record_faults, 65534);
  CanFrame status;
  ASSERT_TRUE(encode_status(big, 0, status));
  EXPECT_EQ(decode_status_ext(status, q, c), DecodeResult::wrong_id);
  status.id = 0x301;  // a status frame relabelled: the data id inside the CRC differs
  EXPECT_EQ(decode_status_ext(status, q, c), DecodeResult::crc_mismatch);
}

TEST(Decoders, RefuseOtherIdsLengthsAndCorruption) {
  StatusMessage s;
  s.state = PodState::lost;
  CanFrame f;
  ASSERT_TRUE(encode_status(s, 2, f));
  StatusMessage q;
  VelocityMessage v;
  std::uint8_t c;
  EXPECT_EQ(decode_velocity(f, v, c), DecodeResult::wrong_id);
  CanFrame ext = f;
  ext.extended = true;
  EXPECT_EQ(decode_status(ext, q, c), DecodeResult::wrong_id);
  CanFrame short_frame = f;
  short_frame.len = 7;
  EXPECT_EQ(decode_status(short_frame, q, c), DecodeResult::wrong_length);
  CanFrame corrupt = f;
  corrupt.data[5] ^= 0x40;
  EXPECT_EQ(decode_status(corrupt, q, c), DecodeResult::crc_mismatch);
  // A velocity frame relabelled as status fails on the data id inside the CRC.
  VelocityMessage vel{1, 2, 0.1};
  CanFrame vf;
  ASSERT_TRUE(encode_velocity(vel, 2, vf));
  vf.id = 0x300;
  EXPECT_EQ(decode_status(vf, q, c), DecodeResult::crc_mismatch);
}
