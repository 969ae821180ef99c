// An independent decoder reads what we send: known messages are encoded by dub4, written as a
// candump log, and decoded by the npm package candied from firmware/can/dub4.dbc (node decode.js).
// Its physical values must match the inputs within quantisation, its raw values the "not available"
// ones where the input was not available, and its CRC and counter the bytes we sent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "can_test_util.h"
#include "firmware/can/dub4_messages.h"
#include "hal/can/candump_writer.h"

using namespace dub4;
using namespace dub4::can;

namespace {

struct Expected {
  double value = 0;  // physical value sent (before quantisation)
  double tolerance = 0;
  bool raw_only = false;  // compare the raw value instead (NA, CRC, counter)
  std::int64_t raw = 0;
};
struct ExpectedFrame {
  std::uint32_t id;
  std::map<std::string, Expected> signals;
};

struct Decoded {
  int line = 0;
  long id = -1;
  std::string message;
  std::map<std::string, std::pair<double, double>> signals;  // raw, value
};

// Reads one line of decode.js's output. The format is fixed (JSON.stringify of one known shape), so
// a scanner is enough: {"line":N,"id":N,"message":"S","signals":{"A":{"raw":R,"value":V},...}}
bool parse_decoded(const std::string& s, Decoded& d) {
  auto number_after = [&](const std::string& key, std::size_t from, double& out) {
    const std::size_t k = s.find(key, from);
    if (k == std::string::npos) return std::string::npos;
    char* end = nullptr;
    out = std::strtod(s.c_str() + k + key.size(), &end);
    return std::size_t(end - s.c_str());
  };
  double v = 0;
  if (number_after("\"line\":", 0, v) == std::string::npos) return false;
  d.line = int(v);
  if (number_after("\"id\":", 0, v) == std::string::npos) return false;
  d.id = long(v);
  const std::size_t m = s.find("\"message\":\"");
  if (m == std::string::npos) return false;
  d.message = s.substr(m + 11, s.find('"', m + 11) - (m + 11));
  std::size_t p = s.find("\"signals\":{");
  if (p == std::string::npos) return false;
  p += 11;
  while (p < s.size() && s[p] == '"') {
    const std::size_t name_end = s.find('"', p + 1);
    const std::string name = s.substr(p + 1, name_end - p - 1);
    double raw = 0, value = 0;
    std::size_t q = number_after("\"raw\":", name_end, raw);
    if (q == std::string::npos) return false;
    q = number_after("\"value\":", q, value);
    if (q == std::string::npos || q + 1 >= s.size()) return false;
    d.signals[name] = {raw, value};
    p = q + 1;  // past '}'
    if (s[p] == ',') ++p;
  }
  return true;
}

class Expectations {
 public:
  // Records what each encoded frame should decode to: its CRC and counter bytes, plus `values`.
  void add(const CanFrame& f, std::initializer_list<std::pair<const SignalSpec*, double>> values) {
    ExpectedFrame e{f.id, {}};
    e.signals["Crc"] = raw(f.data[0]);
    e.signals["AliveCounter"] = raw(f.data[1] & 0x0F);
    for (const auto& [spec, value] : values) {
      if (std::isnan(value))
        e.signals[spec->name] = raw(spec->raw_not_available());
      else
        e.signals[spec->name] = Expected{value, spec->factor / 2 + 1e-9, false, 0};
    }
    frames.push_back(e);
  }
  void add_flags(ExpectedFrame& e, const StatusMessage& s) {
    e.signals["State"] = raw(std::int64_t(s.state));
    const bool flags[8] = {s.pose_valid, s.velocity_valid, s.accuracy_valid, (s.faults & kFaultSensorTimeout) != 0,
                           (s.faults & kFaultMapError) != 0, (s.faults & kFaultCanError) != 0,
                           (s.faults & kFaultJournalError) != 0, (s.faults & kFaultCalibrationError) != 0};
    const char* names[8] = {"PoseValid", "VelocityValid", "AccuracyValid", "FaultSensorTimeout",
                            "FaultMapError", "FaultCanError", "FaultJournalError", "FaultCalibrationError"};
    for (int i = 0; i < 8; ++i) e.signals[names[i]] = raw(flags[i]);
  }
  static Expected raw(std::int64_t r) { return Expected{0, 0, true, r}; }
  std::vector<ExpectedFrame> frames;
};

double count_value(int c) { return c < 0 ? NAN : double(c); }

int run(const std::string& command) { return std::system(command.c_str()); }

}  // namespace

TEST(DbcCandied, IndependentDecoderAgreesWithOurEncoder) {
  if (run("command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "node and npm are not on PATH: the independent DBC decoder (npm candied) cannot run";
  const std::string node_dir = std::string(DUB4_SOURCE_DIR) + "/tests/can/node";
  const std::string dbc = std::string(DUB4_SOURCE_DIR) + "/firmware/can/dub4.dbc";
  test::CanTempDir tmp;
  if (!std::filesystem::exists(node_dir + "/node_modules/candied/package.json")) {
    const std::string log = tmp.file("npm.log");
    // flock: the pod's decoder test may be installing the same package at the same time.
    const int rc = run("cd '" + node_dir + "' && flock /tmp/dub4-npm.lock sh -c 'test -f node_modules/candied/package.json || "
                       "npm ci --offline --no-audit --no-fund || npm ci --no-audit --no-fund' >'" + log + "' 2>&1");
    if (rc != 0)  // no registry and not in npm's cache: the machine cannot provide the independent decoder
      GTEST_SKIP() << "npm could not install candied in " << node_dir << ":\n" << test::read_text(log);
  }

  // Known messages: random poses, poses at the ends of the ranges, one with nothing available,
  // and velocity, accuracy and status frames of every state.
  Expectations ex;
  hal::CandumpWriter writer;
  const std::string log = tmp.file("dub4.log");
  ASSERT_TRUE(writer.open(log));
  std::int64_t t = 1700000000000000;
  auto send = [&](const CanFrame& f) {
    CanFrame stamped = f;
    stamped.timestamp_us = (t += 1000);
    ASSERT_EQ(writer.send(stamped), hal::CanError::ok) << writer.last_error();
  };
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> pos(-8388.0, 8388.0), ang(-std::numbers::pi, std::numbers::pi);
  std::vector<PoseMessage> poses;
  for (int i = 0; i < 60; ++i) {
    PoseMessage p;
    p.x_m = pos(rng), p.y_m = pos(rng), p.z_m = pos(rng) / 1000;
    p.roll_rad = ang(rng) / 8, p.pitch_rad = ang(rng) / 8, p.yaw_rad = ang(rng);
    p.node_id = std::uint32_t(rng()) % 0xFFFFFFFFu;
    p.map_revision = std::uint16_t(rng() % 0xFFFF);
    poses.push_back(p);
  }
  PoseMessage edge;
  edge.x_m = 8388.607, edge.y_m = -8388.607, edge.z_m = -0.0004;
  edge.roll_rad = -3.1415, edge.pitch_rad = 3.1415, edge.yaw_rad = 0;
  edge.node_id = 0xFFFFFFFE, edge.map_revision = 0;
  poses.push_back(edge);
  poses.push_back(PoseMessage{});  // nothing available
  PoseMessage partial = poses[0];
  partial.y_m = NAN, partial.pitch_rad = NAN;
  partial.map_revision = kMapRevisionNotAvailable;
  poses.push_back(partial);

  std::uint8_t counter = 0;
  for (const PoseMessage& p : poses) {
    CanFrame f[kPoseFrames];
    int n = 0;
    ASSERT_TRUE(encode_pose(p, counter, f, n));
    for (int i = 0; i < n; ++i) send(f[i]);
    ex.add(f[0], {{&sig::x, p.x_m}, {&sig::y, p.y_m}});
    ex.add(f[1], {{&sig::z, p.z_m}, {&sig::yaw, p.yaw_rad}});
    ex.add(f[2], {{&sig::roll, p.roll_rad}, {&sig::pitch, p.pitch_rad}});
    ex.add(f[3], {});
    ex.frames.back().signals["NodeId"] =
        p.node_id == kNodeIdNotAvailable ? Expectations::raw(0xFFFFFFFF) : Expected{double(p.node_id), 0, false, 0};
    ex.frames.back().signals["MapRevision"] = p.map_revision == kMapRevisionNotAvailable
                                                  ? Expectations::raw(0xFFFF)
                                                  : Expected{double(p.map_revision), 0, false, 0};
    counter = next_counter(counter);
  }
  std::uniform_real_distribution<double> v(-327.6, 327.6), w(-3.27, 3.27), sd(0, 4.09), sy(0, 0.409);
  for (int i = 0; i < 20; ++i) {
    VelocityMessage vel{v(rng), i == 3 ? NAN : v(rng), w(rng)};
    CanFrame f;
    ASSERT_TRUE(encode_velocity(vel, counter, f));
    send(f);
    ex.add(f, {{&sig::vx, vel.vx_mps}, {&sig::vy, vel.vy_mps}, {&sig::yaw_rate, vel.yaw_rate_radps}});
    AccuracyMessage acc{sd(rng), sd(rng), i == 5 ? NAN : sd(rng), sy(rng)};
    ASSERT_TRUE(encode_accuracy(acc, counter, f));
    send(f);
    ex.add(f, {{&sig::sigma_x, acc.sigma_x_m}, {&sig::sigma_y, acc.sigma_y_m}, {&sig::sigma_z, acc.sigma_z_m},
               {&sig::sigma_yaw, acc.sigma_yaw_rad}});
    counter = next_counter(counter);
  }
  for (int i = 0; i < 14; ++i) {
    StatusMessage s;
    s.state = i < 6 ? PodState(i) : (i == 6 ? PodState::not_available : PodState::tracking);
    s.pose_valid = i % 2, s.velocity_valid = i % 3 == 0, s.accuracy_valid = i % 5 == 0;
    s.faults = std::uint8_t((i * 7) & kAllFaults);
    s.inlier_count = i == 6 ? kCountNotAvailable : i * 70;
    s.open_loop_distance_m = i == 6 ? NAN : i * 29.3;
    s.pose_age_s = i == 6 ? NAN : i * 0.147;
    s.deadline_misses = i == 6 ? kCountNotAvailable : i * 18;
    CanFrame f;
    ASSERT_TRUE(encode_status(s, counter, f));
    send(f);
    ex.add(f, {{&sig::inliers, count_value(s.inlier_count)},
               {&sig::open_loop, s.open_loop_distance_m},
               {&sig::pose_age, s.pose_age_s},
               {&sig::deadline_misses, count_value(s.deadline_misses)}});
    ex.add_flags(ex.frames.back(), s);
    s.bad_frame = i % 3 == 1;
    s.config_refused = i % 4 == 2;
    s.bad_frames = i == 6 ? kCountNotAvailable : i * 5003;
    s.consecutive_bad_frames = i == 6 ? kCountNotAvailable : i * 19;
    s.map_record_faults = i == 6 ? kCountNotAvailable : i * 4999;
    ASSERT_TRUE(encode_status_ext(s, counter, f));
    send(f);
    ex.add(f, {{&sig::bad_frames, count_value(s.bad_frames)},
               {&sig::consecutive_bad_frames, count_value(s.consecutive_bad_frames)},
               {&sig::map_record_faults, count_value(s.map_record_faults)}});
    ex.frames.back().signals["BadFrame"] = Expectations::raw(s.bad_frame);
    ex.frames.back().signals["FaultConfigRefused"] = Expectations::raw(s.config_refused);
    counter = next_counter(counter);
  }
  ASSERT_EQ(writer.close(), hal::CanError::ok) << writer.last_error();

  const std::string out = tmp.file("decoded.jsonl"), err = tmp.file("decode.err");
  const int rc = run("node '" + node_dir + "/decode.js' '" + dbc + "' '" + log + "' >'" + out + "' 2>'" + err + "'");
  ASSERT_EQ(rc, 0) << "decode.js failed:\n" << test::read_text(err);

  std::ifstream in(out);
  std::string text;
  std::size_t i = 0;
  while (std::getline(in, text)) {
    ASSERT_LT(i, ex.frames.size()) << "more frames decoded than sent";
    Decoded d;
    ASSERT_TRUE(parse_decoded(text, d)) << text;
    const ExpectedFrame& e = ex.frames[i];
    EXPECT_EQ(d.line, int(i) + 1);
    EXPECT_EQ(d.id, long(e.id)) << text;
    EXPECT_EQ(d.signals.size(), e.signals.size()) << "the DBC and dub4_signals.h list different signals: " << text;
    for (const auto& [name, want] : e.signals) {
      const auto got = d.signals.find(name);
      ASSERT_NE(got, d.signals.end()) << d.message << " has no signal " << name;
      if (want.raw_only)
        EXPECT_EQ(std::int64_t(got->second.first), want.raw) << d.message << "." << name << " line " << d.line;
      else
        EXPECT_NEAR(got->second.second, want.value, want.tolerance) << d.message << "." << name << " line " << d.line;
    }
    ++i;
  }
  EXPECT_EQ(i, ex.frames.size()) << "frames sent but not decoded";
}
