// The EuRoC importer on a synthetic mini sequence in the ASL layout (sensor.yaml, data.csv, PNG frames,
// ground truth), raw and --rectify, and its errors on bad inputs.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "core/camera/rectification.h"
#include "hal/camera/rectifying_source.h"
#include "hal/log/stereo_log.h"
#include "tests/hal/log_test_util.h"
#include "tests/hal/rectify_test_util.h"
#include "tools/common/euroc_import.h"
#include "tools/common/png_io.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using namespace test;

constexpr std::int64_t kStartNs = 1403636579763555584;  // EuRoC-sized timestamps need 64 bits
constexpr std::int64_t kFrameNs = 50'000'000;           // 20 Hz
constexpr std::int64_t kGtStepNs = 20'000'000;          // coarser than EuRoC's 200 Hz, so interpolation shows
const Eigen::Vector3d kVelocity(1.0, -0.5, 0.2);        // m/s
const Eigen::Vector3d kSpinAxis = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
constexpr double kSpinRate = 0.8;  // rad/s

std::string matrix_text(const Eigen::Matrix4d& T) {
  std::string s;
  char number[40];
  for (int i = 0; i < 16; ++i) {
    std::snprintf(number, sizeof(number), "%s%.17g", i == 0 ? "" : (i % 4 == 0 ? ",\n         " : ", "),
                  T(i / 4, i % 4));
    s += number;
  }
  return s;
}

// As EuRoC ships it: %YAML:1.0 header, comments, T_BS as a plain {cols, rows, data} map.
std::string sensor_yaml(const Eigen::Isometry3d& T_BS, int width, int height, const PinholeDistorted& c) {
  char text[2048];
  std::snprintf(text, sizeof(text),
                "%%YAML:1.0\n---\n# General sensor definitions.\nsensor_type: camera\ncomment: VI-Sensor (MT9M034)\n\n"
                "# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [%s]\n\n"
                "# Camera specific definitions.\nrate_hz: 20\nresolution: [%d, %d]\ncamera_model: pinhole\n"
                "intrinsics: [%.17g, %.17g, %.17g, %.17g] #fu, fv, cu, cv\ndistortion_model: radial-tangential\n"
                "distortion_coefficients: [%.17g, %.17g, %.17g, %.17g]\n",
                matrix_text(T_BS.matrix()).c_str(), width, height, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2);
  return text;
}

Eigen::Isometry3d body_pose(std::int64_t ns) {  // T_R_B: constant velocity and spin
  const double t = double(ns - kStartNs) * 1e-9;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(kSpinRate * t, kSpinAxis))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(4.0, -2.0, 1.0) + t * kVelocity;
  return T;
}

std::vector<std::uint8_t> frame_pixels(const RawStereoRig& rig, int camera, std::int64_t ns) {
  std::vector<std::uint8_t> p(std::size_t(rig.width) * rig.height);
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = std::uint8_t(i % rig.width * 7 + i / rig.width * 13 + ns / kFrameNs * 31 + camera * 101);
  return p;
}

struct MiniEuroc {
  TempDir tmp;
  RawStereoRig rig = euroc_like_rig(0.125);  // 94 x 60
  Eigen::Isometry3d T_BS0 = Eigen::Isometry3d::Identity(), T_BS1 = Eigen::Isometry3d::Identity();
  std::string root = tmp.path("MH_01"), mav0 = root + "/mav0", out = tmp.path("log");

  // cam0 frames 0..5, cam1 frames 1..6 (pairs 1..5); ground truth covers frames 1..4 only.
  MiniEuroc() {
    T_BS0.linear() << 0.0148655, -0.9998809, 0.0041403, 0.9995572, 0.0149672, 0.0257155, -0.0257744, 0.0037562,
        0.9996607;
    T_BS0.linear() = Eigen::Quaterniond(T_BS0.linear()).normalized().toRotationMatrix();
    T_BS0.translation() = Eigen::Vector3d(-0.0216, -0.0647, 0.0098);
    T_BS1 = T_BS0 * rig.T_right_left.inverse();
    rig.T_vehicle_left = T_BS0;
    for (int cam = 0; cam < 2; ++cam) {
      const std::string dir = mav0 + "/cam" + std::to_string(cam);
      fs::create_directories(dir + "/data");
      write_text(dir + "/sensor.yaml",
                 sensor_yaml(cam == 0 ? T_BS0 : T_BS1, rig.width, rig.height, cam == 0 ? rig.left : rig.right));
      std::string csv = "#timestamp [ns],filename\r\n";  // EuRoC's files end lines with CRLF
      for (int k = cam; k <= 5 + cam; ++k) {
        const std::int64_t ns = kStartNs + k * kFrameNs;
        const std::string name = std::to_string(ns) + ".png";
        csv += std::to_string(ns) + "," + name + "\r\n";
        const auto pixels = frame_pixels(rig, cam, ns);
        const Status s =
            host::write_png(dir + "/data/" + name, make_view<const std::uint8_t>(pixels.data(), rig.width, rig.height));
        EXPECT_TRUE(s.ok) << s.message;
      }
      write_text(dir + "/data.csv", csv);
    }
    fs::create_directories(mav0 + "/state_groundtruth_estimate0");
    std::string gt =
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
        "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
        "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
    // Samples 7 ms off the frame grid, from just before frame 1 to just after frame 4.
    for (std::int64_t ns = kStartNs + kFrameNs - 7'000'000; ns < kStartNs + 4 * kFrameNs + kGtStepNs; ns += kGtStepNs) {
      const Eigen::Isometry3d T = body_pose(ns);
      const Eigen::Quaterniond q(T.linear());
      char line[512];
      std::snprintf(line, sizeof(line), "%" PRId64 ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,0,0,0,0,0,0,0,0,0\n", ns,
                    T.translation().x(), T.translation().y(), T.translation().z(), q.w(), q.x(), q.y(), q.z());
      gt += line;
    }
    write_text(mav0 + "/state_groundtruth_estimate0/data.csv", gt);
  }

  Status run(bool rectify = false, host::EurocImportSummary* summary = nullptr) {
    host::EurocImportOptions options;
    options.rectify = rectify;
    return host::import_euroc(root, out, options, summary);
  }
  void replace_in(const std::string& path, const std::string& from, const std::string& to) {
    std::string text = read_text(path);
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
    write_text(path, text);
  }
  bool no_output() const { return !fs::exists(out) && !fs::exists(out + ".partial"); }
};

TEST(EurocImport, RawLogHasPairedFramesRawCalibAndInterpolatedGroundTruth) {
  MiniEuroc e;
  host::EurocImportSummary summary;
  Status s = e.run(false, &summary);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(summary.frames, 4);
  EXPECT_EQ(summary.unpaired, 2);
  EXPECT_EQ(summary.outside_ground_truth, 1);
  EXPECT_TRUE(summary.ground_truth);
  EXPECT_FALSE(fs::exists(e.out + ".partial"));

  hal::LogCalib lc;
  ASSERT_TRUE((s = hal::read_log_calib(e.out + "/calib.yml", lc)).ok) << s.message;
  EXPECT_TRUE(lc.raw);
  EXPECT_EQ(lc.rig.width, e.rig.width);
  EXPECT_NEAR(lc.rig.left.fx, e.rig.left.fx, 1e-12);
  EXPECT_NEAR(lc.rig.right.k1, e.rig.right.k1, 1e-15);
  EXPECT_LT((lc.rig.T_right_left.matrix() - e.rig.T_right_left.matrix()).norm(), 1e-9);
  EXPECT_LT((lc.rig.T_vehicle_left.matrix() - e.T_BS0.matrix()).norm(), 1e-9);

  hal::StereoLogReader log;
  ASSERT_TRUE((s = hal::StereoLogReader::open(e.out, log)).ok) << s.message;
  ASSERT_EQ(log.frame_count(), 4);
  EXPECT_EQ(log.meta().condition, "real");
  ASSERT_TRUE(log.has_ground_truth());
  std::vector<std::uint8_t> left(std::size_t(e.rig.width) * e.rig.height), right(left.size());
  for (int k = 0; k < 4; ++k) {
    const std::int64_t ns = kStartNs + (k + 1) * kFrameNs;  // frame 0 was unpaired
    EXPECT_NEAR(log.time(k), 0.05 * k, 1e-9);
    const Eigen::Isometry3d expected = body_pose(ns);
    EXPECT_LT((log.ground_truth(k).translation() - expected.translation()).norm(), 1e-6) << k;
    EXPECT_LT((log.ground_truth(k).linear() - expected.linear()).norm(), 1e-6) << k;
    ASSERT_TRUE(log.read_frame(k, make_view(left.data(), e.rig.width, e.rig.height),
                               make_view(right.data(), e.rig.width, e.rig.height))
                    .ok);
    EXPECT_EQ(left, frame_pixels(e.rig, 0, ns)) << "raw images are copied unchanged";
    EXPECT_EQ(right, frame_pixels(e.rig, 1, ns));
  }
  hal::RectifyingSource source;
  ASSERT_TRUE(hal::RectifyingSource::open(e.out, source).ok);
  EXPECT_TRUE(source.rectifying());
}

TEST(EurocImport, RectifyWritesRectifiedFramesAndCalib) {
  MiniEuroc e;
  Status s = e.run(true);
  ASSERT_TRUE(s.ok) << s.message;
  hal::LogCalib lc;
  ASSERT_TRUE(hal::read_log_calib(e.out + "/calib.yml", lc).ok);
  EXPECT_FALSE(lc.raw);
  StereoRectification rect;
  ASSERT_EQ(compute_rectification(e.rig, rect), nullptr);
  EXPECT_NEAR(lc.calib.fx, rect.calib.fx, 1e-9);
  EXPECT_NEAR(lc.calib.baseline, 0.11, 1e-9);
  EXPECT_LT((lc.calib.T_vehicle_camera.matrix() - rect.calib.T_vehicle_camera.matrix()).norm(), 1e-9);

  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(e.out, log).ok);
  const int w = e.rig.width, h = e.rig.height;
  std::vector<std::uint8_t> left(std::size_t(w) * h), right(left.size()), expected(left.size());
  ASSERT_TRUE(log.read_frame(2, make_view(left.data(), w, h), make_view(right.data(), w, h)).ok);
  RectifyMaps maps;
  build_rectify_maps(e.rig, rect, StereoSide::right, maps);
  const auto raw = frame_pixels(e.rig, 1, kStartNs + 3 * kFrameNs);
  remap_bilinear(make_view<const std::uint8_t>(raw.data(), w, h), maps.map_x.data(), maps.map_y.data(),
                 make_view(expected.data(), w, h));
  EXPECT_EQ(right, expected);
}

TEST(EurocImport, WithoutGroundTruthKeepsEveryPair) {
  MiniEuroc e;
  fs::remove_all(e.mav0 + "/state_groundtruth_estimate0");
  host::EurocImportSummary summary;
  ASSERT_TRUE(e.run(false, &summary).ok);
  EXPECT_EQ(summary.frames, 5);
  EXPECT_FALSE(summary.ground_truth);
  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(e.out, log).ok);
  EXPECT_FALSE(log.has_ground_truth());
}

TEST(EurocImport, BadInputsAreErrorsNamingTheFile) {
  {
    MiniEuroc e;
    fs::remove(e.mav0 + "/cam1/sensor.yaml");
    EXPECT_TRUE(fails_with(e.run(), {"mav0/cam1/sensor.yaml", "missing"}));
    EXPECT_TRUE(e.no_output());
  }
  {
    MiniEuroc e;
    e.replace_in(e.mav0 + "/cam0/sensor.yaml", "radial-tangential", "equidistant");
    EXPECT_TRUE(fails_with(e.run(), {"mav0/cam0/sensor.yaml", "radial-tangential"}));
  }
  {
    MiniEuroc e;
    e.replace_in(e.mav0 + "/cam0/sensor.yaml", "rows: 4", "rows: 3");
    EXPECT_TRUE(fails_with(e.run(), {"mav0/cam0/sensor.yaml", "T_BS"}));
  }
  {
    MiniEuroc e;  // cam1 a nanosecond late throughout: nothing pairs
    std::string csv = "#timestamp [ns],filename\n";
    for (int k = 1; k <= 6; ++k) csv += std::to_string(kStartNs + k * kFrameNs + 1) + ",x.png\n";
    write_text(e.mav0 + "/cam1/data.csv", csv);
    EXPECT_TRUE(fails_with(e.run(), {"mav0/cam0/data.csv", "mav0/cam1/data.csv", "no timestamp appears in both"}));
    EXPECT_TRUE(e.no_output());
  }
  {
    MiniEuroc e;
    e.replace_in(e.mav0 + "/cam0/data.csv", std::to_string(kStartNs + kFrameNs) + ",", "14036365797635555xx,");
    EXPECT_TRUE(fails_with(e.run(), {"mav0/cam0/data.csv:3", "timestamp_ns,filename"}));
  }
  {
    MiniEuroc e;
    e.replace_in(e.mav0 + "/state_groundtruth_estimate0/data.csv",
                 std::to_string(kStartNs + kFrameNs - 7'000'000) + ",", "1e9,");
    EXPECT_TRUE(fails_with(e.run(), {"state_groundtruth_estimate0/data.csv:2"}));
  }
  {
    MiniEuroc e;  // a frame file listed but missing: the error names it, and no log is left behind
    fs::remove(e.mav0 + "/cam1/data/" + std::to_string(kStartNs + 3 * kFrameNs) + ".png");
    EXPECT_TRUE(fails_with(e.run(), {(std::to_string(kStartNs + 3 * kFrameNs) + ".png").c_str()}));
    EXPECT_TRUE(e.no_output());
  }
}

// Issue 14: YAML that hung (52 bytes), aborted (16 bytes) or overflowed the stack of OpenCV's reader,
// as sensor.yaml: an error naming the file and the line, and no log.
TEST(EurocImport, Issue14SensorYamlThatHungOrCrashedTheReaderIsRefused) {
  const std::string cases[] = {"%YAML:1.0\n a:d\n :", "%YAML:1.0\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n",
                               "%YAML:1.0\n---\nT_BS: " + std::string(40000, '[') + "\n"};
  for (const std::string& text : cases) {
    MiniEuroc e;
    write_text(e.mav0 + "/cam0/sensor.yaml", text);
    const hal::Status s = e.run();
    EXPECT_TRUE(fails_with(s, {"mav0/cam0/sensor.yaml"})) << text.substr(0, 40);
    EXPECT_TRUE(std::string(s.message).find("line ") != std::string::npos ||
                std::string(s.message).find("not a YAML map") != std::string::npos)
        << s.message;
    EXPECT_TRUE(e.no_output());
  }
}

}  // namespace
}  // namespace dub4
