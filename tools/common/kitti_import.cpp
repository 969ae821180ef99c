#include "tools/common/kitti_import.h"

#include <cstdint>
#include <filesystem>
#include <vector>

#include "hal/log/stereo_log.h"
#include "hal/log/text_io.h"
#include "tools/common/png_io.h"

namespace dub4::host {
namespace {

namespace fs = std::filesystem;
using hal::Status;
using Poses = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

// The camera sits 1.65 m above the road (KITTI's mounting); the vehicle origin is on the road below it.
constexpr double kCameraHeightM = 1.65;

// P0 and P1, the rectified left and right projection matrices, 3x4 row-major. Lines may be labelled
// ("P0: ...", as KITTI ships them; other labels are ignored) or bare, numbered P0, P1, ... in order.
Status read_kitti_calib(const std::string& path, double (&P0)[12], double (&P1)[12]) {
  bool have_p0 = false, have_p1 = false;
  int bare_lines = 0;
  Status s = hal::for_each_data_line(path, [&](int line, const std::string& text) {
    const auto colon = text.find(':');
    const bool bare = colon == std::string::npos;
    std::string label = bare ? "" : text.substr(0, colon);
    label.erase(0, label.find_first_not_of(" \t"));
    const bool is_p0 = bare ? bare_lines == 0 : label == "P0";
    const bool is_p1 = bare ? bare_lines == 1 : label == "P1";
    bare_lines += bare;
    if (!is_p0 && !is_p1) return Status::success();
    if (!hal::parse_numbers(bare ? text : text.substr(colon + 1), is_p0 ? P0 : P1, 12))
      return Status::error("%s:%d: %s must be 12 numbers", path.c_str(), line, is_p0 ? "P0" : "P1");
    (is_p0 ? have_p0 : have_p1) = true;
    return Status::success();
  });
  if (s && !(have_p0 && have_p1)) return Status::error("%s: needs both P0 and P1", path.c_str());
  if (s && !(P1[0] > 0)) return Status::error("%s: P1 focal length is not positive", path.c_str());
  return s;
}

// poses.txt: one 3x4 row-major T_world_camera per line, world = the first camera frame.
Status read_kitti_poses(const std::string& path, Poses& out) {
  out.clear();
  return hal::for_each_data_line(path, [&](int line, const std::string& text) {
    double v[12];
    if (!hal::parse_numbers(text, v, 12)) return Status::error("%s:%d: expected 12 numbers", path.c_str(), line);
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    // The file's 7 digits leave R slightly off orthonormal; anything worse is not a pose.
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
      return Status::error("%s:%d: rotation is not orthonormal", path.c_str(), line);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[3], v[7], v[11]);
    out.push_back(T);
    return Status::success();
  });
}

// image_l/image_r as in the excerpt, else KITTI's own image_0/image_1.
void image_dirs(const fs::path& root, std::string& left, std::string& right) {
  const bool lr = fs::is_directory(root / "image_l");
  left = (root / (lr ? "image_l" : "image_0")).string();
  right = (root / (lr ? "image_r" : "image_1")).string();
}

}  // namespace

Status import_kitti(const std::string& kitti_dir, const std::string& out_log_dir,
                    const std::function<void(int done, int total)>& progress) {
  const fs::path root(kitti_dir);
  if (!fs::is_directory(root)) return Status::error("%s: missing directory", kitti_dir.c_str());
  double P0[12], P1[12];
  Status s = read_kitti_calib((root / "calib.txt").string(), P0, P1);
  if (!s) return s;

  const PngDecoder png;
  std::string left_dir, right_dir;
  image_dirs(root, left_dir, right_dir);
  std::vector<std::string> left_files, right_files;
  if (!(s = hal::list_frame_files(left_dir, &png, left_files))) return s;
  if (!(s = hal::list_frame_files(right_dir, &png, right_files))) return s;
  if (left_files.empty()) return Status::error("%s: no frames", left_dir.c_str());
  if (right_files.size() != left_files.size())
    return Status::error("%s: %zu frames, but %s has %zu", right_dir.c_str(), right_files.size(), left_dir.c_str(),
                         left_files.size());
  const std::size_t n = left_files.size();

  StereoCalib calib;
  int channels = 0;
  if (!(s = png.probe(left_files[0], calib.width, calib.height, channels))) return s;
  if (channels != 1) return Status::error("%s: expected a grayscale image", left_files[0].c_str());
  calib.fx = P0[0];
  calib.cx = P0[2];
  calib.fy = P0[5];
  calib.cy = P0[6];
  calib.baseline = -P1[3] / P1[0];
  // Vehicle X forward, Y right, Z down, origin on the road below the left camera.
  Eigen::Isometry3d T_vc = Eigen::Isometry3d::Identity();
  T_vc.linear() = camera_to_vehicle_axes();
  T_vc.translation() = Eigen::Vector3d(0, 0, -kCameraHeightM);
  calib.T_vehicle_camera = T_vc;
  // A gray camera has no channel wavelengths; the defaults keep the calibration well-formed.
  const auto& l = calib.channel_wavelength_nm;
  calib.invariance_alpha = invariance_alpha_from_wavelengths(l[2], l[1], l[0]);

  std::vector<double> times;
  const fs::path times_path = root / "times.txt";
  if (fs::exists(times_path)) {
    if (!(s = hal::read_times(times_path.string(), times))) return s;
  } else {
    for (std::size_t k = 0; k < n; ++k) times.push_back(0.1 * double(k));  // KITTI records at 10 Hz
  }
  if (times.size() != n) return Status::error("%s: %zu times for %zu frames", times_path.c_str(), times.size(), n);

  Poses poses;
  const fs::path poses_path = root / "poses.txt";
  if (fs::exists(poses_path)) {
    if (!(s = read_kitti_poses(poses_path.string(), poses))) return s;
    if (poses.size() != n) return Status::error("%s: %zu poses for %zu frames", poses_path.c_str(), poses.size(), n);
    // Camera poses in the first camera frame become vehicle poses in the first vehicle frame.
    for (Eigen::Isometry3d& P : poses) P = T_vc * P * T_vc.inverse();
  }

  hal::LogMeta meta;
  meta.condition = "real";
  meta.route = "kitti";
  meta.source = "kitti:" + fs::weakly_canonical(fs::absolute(root)).string();
  hal::StereoLogWriter writer;
  if (!(s = writer.open(out_log_dir, calib, meta))) return s;
  std::vector<std::uint8_t> left(std::size_t(calib.width) * calib.height), right(left.size());
  const ImageU8 left_view = make_view(left.data(), calib.width, calib.height);
  const ImageU8 right_view = make_view(right.data(), calib.width, calib.height);
  for (std::size_t k = 0; k < n; ++k) {
    if (!(s = png.decode(left_files[k], left_view))) return s;
    if (!(s = png.decode(right_files[k], right_view))) return s;
    s = writer.write_frame(times[k], as_const(left_view), as_const(right_view), poses.empty() ? nullptr : &poses[k]);
    if (!s) return s;
    if (progress) progress(int(k + 1), int(n));
  }
  return writer.commit();
}

}  // namespace dub4::host
