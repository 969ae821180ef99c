#pragma once
// Scratch directories, Status assertions and a small synthetic log shared by the hal tests.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "hal/log/stereo_log.h"

namespace dub4::test {

// A fresh directory under the system temp dir, unique per process and instance, removed afterwards.
class TempDir {
 public:
  TempDir() {
    static int instance = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("dub4-test-" + std::to_string(::getpid()) + "-" + std::to_string(instance++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string path(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// Passes if `s` is an error whose message contains every one of `parts`.
inline ::testing::AssertionResult fails_with(const hal::Status& s, std::initializer_list<const char*> parts) {
  if (s.ok) return ::testing::AssertionFailure() << "succeeded, but an error was expected";
  for (const char* part : parts)
    if (!std::strstr(s.message, part))
      return ::testing::AssertionFailure() << "error '" << s.message << "' does not mention '" << part << "'";
  return ::testing::AssertionSuccess();
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

constexpr int kWidth = 24, kHeight = 16;

inline StereoCalib test_calib() {
  StereoCalib c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = 21.25;
  c.fy = 20.75;
  c.cx = 11.5;
  c.cy = 7.25;
  c.baseline = 0.12;
  c.T_vehicle_camera.linear() = camera_to_vehicle_axes() * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()).matrix();
  c.T_vehicle_camera.translation() = Eigen::Vector3d(1.5, -0.25, -1.3);
  c.channel_wavelength_nm = {610.0, 535.0, 465.0};
  c.invariance_alpha = invariance_alpha_from_wavelengths(465.0, 535.0, 610.0);
  return c;
}

inline hal::LogMeta test_meta() {
  hal::LogMeta m;
  m.condition = "overcast";
  m.seed = 18446744073709551557ull;  // above 2^63: must survive YAML exactly
  m.world = 7;
  m.route = "town-loop-1000m";
  m.source = "dub4-sim 0.1: [town] #3";  // ':', '[' and '#' must stay text
  m.params_hash = "00ff17a9";
  m.lateral_s = {0.0, 12.5, 40.0};
  m.lateral_offset = {0.0, -0.4, 0.75};
  return m;
}

// A pattern that differs per pixel, channel, frame and camera, so swaps and offsets show.
inline std::vector<std::uint8_t> test_image(int frame, int camera, int channels) {
  std::vector<std::uint8_t> pixels(std::size_t(kWidth) * kHeight * channels);
  for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = std::uint8_t(i * 7 + frame * 31 + camera * 101);
  return pixels;
}

inline Eigen::Isometry3d test_pose(int frame) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.1 * frame, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).matrix();
  T.translation() = Eigen::Vector3d(2.0 * frame, 0.1 * frame, -0.01 * frame);
  return T;
}

inline double test_time(int frame) { return 100.0 + 0.05 * frame + 1e-4 * frame * frame; }

inline hal::Status write_test_frames(hal::StereoLogWriter& writer, int frames, int channels, bool with_gt) {
  for (int k = 0; k < frames; ++k) {
    const auto left = test_image(k, 0, channels), right = test_image(k, 1, channels);
    const Eigen::Isometry3d pose = test_pose(k);
    hal::Status s = writer.write_frame(test_time(k), make_view(left.data(), kWidth, kHeight, channels),
                                  make_view(right.data(), kWidth, kHeight, channels), with_gt ? &pose : nullptr);
    if (!s) return s;
  }
  return hal::Status::success();
}

// PPM/PGM frames (log format 1) by default: the tests of old logs, and of PNG frames put in their
// place; pass FrameFormat::kCompressed for the current format.
inline void write_test_log(const std::string& dir, int frames, int channels, bool with_gt,
                           hal::FrameFormat format = hal::FrameFormat::kPnm) {
  hal::StereoLogWriter writer;
  ASSERT_TRUE(writer.open(dir, test_calib(), test_meta(), format).ok);
  const hal::Status s = write_test_frames(writer, frames, channels, with_gt);
  ASSERT_TRUE(s.ok) << s.message;
  const hal::Status c = writer.commit();
  ASSERT_TRUE(c.ok) << c.message;
}

inline hal::Status open_log(const std::string& dir) {
  hal::StereoLogReader reader;
  return hal::StereoLogReader::open(dir, reader);
}

inline hal::Status read_frame(const std::string& dir, int frame, int channels) {
  hal::StereoLogReader reader;
  hal::Status s = hal::StereoLogReader::open(dir, reader);
  if (!s) return s;
  std::vector<std::uint8_t> left(std::size_t(kWidth) * kHeight * channels), right(left.size());
  return reader.read_frame(frame, make_view(left.data(), kWidth, kHeight, channels),
                           make_view(right.data(), kWidth, kHeight, channels));
}

}  // namespace dub4::test
