// calib.yml and meta.yml: read with the YAML subset reader (core/common/yaml_text.h), which is robust
// against untrusted text (issue 14: OpenCV's FileStorage reader hung, aborted or overflowed its stack
// on small crafted files); written with cv::FileStorage, whose output that reader accepts. Every key
// is checked for presence and type before it is trusted.
#include <Eigen/Core>  // before opencv2/core/eigen.hpp, which needs it
#include <algorithm>
#include <array>
#include <charconv>
#include <climits>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/common/yaml_text.h"
#include "hal/log/stereo_log.h"
#include "hal/log/text_io.h"

namespace dub4::hal {
namespace {

using yaml::Kind;
using yaml::Node;

// The parsed text and its root map; every reader below looks keys up in it.
struct YamlFile {
  yaml::Document doc;
  const Node* operator[](const char* key) const { return doc.find(doc.root(), key); }
};

bool read_number(const Node* node, double& out) {
  return node && yaml::as_number(*node, out) && std::isfinite(out);
}

bool read_int(const Node* node, int& out) {
  long long v = 0;
  if (!node || !yaml::as_integer(*node, v) || v < INT_MIN || v > INT_MAX) return false;
  out = int(v);
  return true;
}

// A string as OpenCV's reader has it: quoted, or plain and not a number.
bool read_string(const Node* node, std::string& out) {
  if (!node || node->kind != Kind::scalar || (!node->quoted && yaml::is_number(*node))) return false;
  out = node->text;
  return true;
}

bool read_numbers(const YamlFile& f, const Node* node, std::vector<double>& out) {
  if (!node || node->kind != Kind::seq) return false;
  out.clear();
  for (const Node* item = f.doc.first(*node); item; item = f.doc.next(*item)) {
    double v;
    if (!read_number(item, v)) return false;
    out.push_back(v);
  }
  return true;
}

// An opencv-matrix: a map of rows, cols, dt (one channel) and rows x cols finite numbers.
bool read_matrix(const YamlFile& f, const Node* node, int rows, int cols, cv::Mat& out) {
  if (!node || node->kind != Kind::map || (!node->tag.empty() && node->tag != "opencv-matrix")) return false;
  int r = 0, c = 0;
  std::string dt;
  std::vector<double> data;
  if (!read_int(f.doc.find(*node, "rows"), r) || !read_int(f.doc.find(*node, "cols"), c) ||
      !read_string(f.doc.find(*node, "dt"), dt) || !read_numbers(f, f.doc.find(*node, "data"), data))
    return false;
  if (r != rows || c != cols || dt.size() != 1 || std::string_view("ucwsifd").find(dt[0]) == std::string_view::npos ||
      data.size() != std::size_t(rows) * std::size_t(cols))
    return false;
  out = cv::Mat(rows, cols, CV_64F);
  std::copy(data.begin(), data.end(), out.ptr<double>());
  return true;
}

bool single_line(const std::string& s) { return s.find_first_of("\r\n") == std::string::npos; }

// What both reading and writing require of meta, so the writer never makes a log the reader rejects.
const char* validate_meta(const LogMeta& m) {
  for (const std::string* s : {&m.condition, &m.route, &m.source, &m.params_hash})
    if (!single_line(*s)) return "text fields must be single-line";
  if (m.lateral_s.size() != m.lateral_offset.size()) return "lateral_s and lateral_offset differ in length";
  for (const std::vector<double>* knots : {&m.lateral_s, &m.lateral_offset})
    for (double v : *knots)
      if (!std::isfinite(v)) return "lateral profile not finite";
  if (std::adjacent_find(m.lateral_s.begin(), m.lateral_s.end(), std::greater_equal<double>()) != m.lateral_s.end())
    return "lateral_s must be strictly increasing";
  return nullptr;
}

// FileStorage does not report a failed write (a full disk), so it writes to memory and write_file
// writes the file, checking every step.
Status write_yaml(const std::string& path, cv::FileStorage& fs) {
  const std::string text = fs.releaseAndGetString();
  return write_file(path, text.data(), text.size());
}

cv::FileStorage memory_yaml_writer() {
  return cv::FileStorage(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
}

// cv::FileStorage reports some write failures by throwing.
template <typename Fn>
Status yaml_guarded(const std::string& path, Fn&& fn) {
  try {
    return fn();
  } catch (const cv::Exception& e) {
    return Status::error("%s: YAML error: %s", path.c_str(), e.err.c_str());
  }
}

// The text as a YAML map, or an error naming `name` and the line and column.
Status parse_yaml_map(std::string_view text, const std::string& name, YamlFile& out) {
  std::string error;
  if (!yaml::parse(text, out.doc, error)) return Status::error("%s: malformed YAML: %s", name.c_str(), error.c_str());
  if (out.doc.root().kind != Kind::map) return Status::error("%s: not a YAML map", name.c_str());
  return Status::success();
}

Status read_yaml_file(const std::string& path, std::string& text) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return Status::error("%s: missing", path.c_str());
  return read_text_file(path, yaml::Limits{}.max_bytes, text);
}

// K as [fx 0 cx; 0 fy cy; 0 0 1]; false for anything else.
bool read_K(const YamlFile& f, const Node* node, double& fx, double& fy, double& cx, double& cy) {
  cv::Mat K;
  if (!read_matrix(f, node, 3, 3, K)) return false;
  if (K.at<double>(0, 1) != 0 || K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 || K.at<double>(2, 1) != 0 ||
      K.at<double>(2, 2) != 1)
    return false;
  fx = K.at<double>(0, 0);
  fy = K.at<double>(1, 1);
  cx = K.at<double>(0, 2);
  cy = K.at<double>(1, 2);
  return true;
}

// A finite 4x4 opencv-matrix with bottom row 0 0 0 1 (rotation checked later, by the validators).
bool read_transform(const YamlFile& f, const Node* node, Eigen::Isometry3d& out) {
  cv::Mat T;
  if (!read_matrix(f, node, 4, 4, T)) return false;
  if (T.at<double>(3, 0) != 0 || T.at<double>(3, 1) != 0 || T.at<double>(3, 2) != 0 || T.at<double>(3, 3) != 1)
    return false;
  cv::cv2eigen(T, out.matrix());
  return true;
}

// channel_wavelength_nm and invariance_alpha, shared by both models.
const char* read_channels(const YamlFile& fs, StereoCalib& c) {
  std::vector<double> wavelengths;
  if (!read_numbers(fs, fs["channel_wavelength_nm"], wavelengths) || wavelengths.size() != 3)
    return "channel_wavelength_nm must be 3 numbers (R, G, B)";
  std::copy(wavelengths.begin(), wavelengths.end(), c.channel_wavelength_nm.begin());
  if (!read_number(fs["invariance_alpha"], c.invariance_alpha)) return "invariance_alpha must be a number";
  return nullptr;
}

Status parse_calib(const std::string& path, const YamlFile& fs, StereoCalib& out) {
  auto fail = [&](const char* what) { return Status::error("%s: %s", path.c_str(), what); };
  StereoCalib c;
  if (!read_int(fs["image_width"], c.width) || !read_int(fs["image_height"], c.height))
    return fail("image_width and image_height must be integers");
  if (!read_K(fs, fs["K"], c.fx, c.fy, c.cx, c.cy))
    return fail("K must be a finite 3x3 opencv-matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  if (!read_number(fs["baseline"], c.baseline)) return fail("baseline must be a number (metres)");
  if (!read_transform(fs, fs["T_vehicle_camera"], c.T_vehicle_camera))
    return fail("T_vehicle_camera must be a finite 4x4 opencv-matrix with bottom row 0 0 0 1");
  if (const char* problem = read_channels(fs, c)) return fail(problem);
  if (const char* problem = validate_log_calib(c)) return fail(problem);
  out = c;
  return Status::success();
}

// left_/right_ K and distortion [k1, k2, p1, p2] of one raw camera.
const char* read_raw_camera(const YamlFile& fs, const char* K_key, const char* distortion_key,
                            PinholeDistorted& cam) {
  if (!read_K(fs, fs[K_key], cam.fx, cam.fy, cam.cx, cam.cy))
    return "left_K and right_K must be finite 3x3 opencv-matrices [fx 0 cx; 0 fy cy; 0 0 1]";
  std::vector<double> d;
  if (!read_numbers(fs, fs[distortion_key], d) || d.size() != 4)
    return "left_distortion and right_distortion must be 4 numbers [k1, k2, p1, p2]";
  cam.k1 = d[0];
  cam.k2 = d[1];
  cam.p1 = d[2];
  cam.p2 = d[3];
  return nullptr;
}

Status parse_raw_calib(const std::string& path, const YamlFile& fs, LogCalib& out) {
  auto fail = [&](const char* what) { return Status::error("%s: raw_stereo: %s", path.c_str(), what); };
  LogCalib lc;
  lc.raw = true;
  RawStereoRig& rig = lc.rig;
  if (!read_int(fs["image_width"], rig.width) || !read_int(fs["image_height"], rig.height))
    return fail("image_width and image_height must be integers");
  if (const char* problem = read_raw_camera(fs, "left_K", "left_distortion", rig.left)) return fail(problem);
  if (const char* problem = read_raw_camera(fs, "right_K", "right_distortion", rig.right)) return fail(problem);
  if (!read_transform(fs, fs["T_right_left"], rig.T_right_left) ||
      !read_transform(fs, fs["T_vehicle_left"], rig.T_vehicle_left))
    return fail("T_right_left and T_vehicle_left must be finite 4x4 opencv-matrices with bottom row 0 0 0 1");
  StereoRectification rect;
  if (const char* problem = compute_rectification(rig, rect)) return fail(problem);
  lc.calib = rect.calib;
  if (const char* problem = read_channels(fs, lc.calib)) return fail(problem);
  if (const char* problem = validate_log_calib(lc.calib)) return fail(problem);
  out = lc;
  return Status::success();
}

Status parse_log_calib(const std::string& path, const YamlFile& fs, LogCalib& out) {
  std::string model = "rectified";  // absent: the original, rectified model
  if (fs["model"] && !read_string(fs["model"], model))
    return Status::error("%s: model must be a string", path.c_str());
  if (model == "raw_stereo") return parse_raw_calib(path, fs, out);
  if (model != "rectified")
    return Status::error("%s: unknown model '%s' (rectified or raw_stereo)", path.c_str(), model.c_str());
  LogCalib lc;
  Status s = parse_calib(path, fs, lc.calib);
  if (s) out = lc;
  return s;
}

Status parse_meta(const std::string& path, const YamlFile& fs, LogMeta& out) {
  auto fail = [&](const char* what) { return Status::error("%s: %s", path.c_str(), what); };
  LogMeta m;
  if (!read_string(fs["condition"], m.condition)) return fail("condition must be a string");
  // seed is written as a string because FileStorage's writer keeps integers in 32 bits.
  std::string seed;
  if (!read_string(fs["seed"], seed)) return fail("seed must be a quoted decimal string");
  const auto [end, ec] = std::from_chars(seed.data(), seed.data() + seed.size(), m.seed);
  if (ec != std::errc() || end != seed.data() + seed.size()) return fail("seed is not a 64-bit unsigned integer");
  if (!read_int(fs["world"], m.world)) return fail("world must be an integer");
  if (!read_string(fs["route"], m.route) || !read_string(fs["source"], m.source) ||
      !read_string(fs["params_hash"], m.params_hash))
    return fail("route, source and params_hash must be strings");
  if (!read_numbers(fs, fs["lateral_s"], m.lateral_s) || !read_numbers(fs, fs["lateral_offset"], m.lateral_offset))
    return fail("lateral_s and lateral_offset must be sequences of numbers");
  m.log_format = 1;  // logs from before the key
  if (fs["log_format"] && (!read_int(fs["log_format"], m.log_format) || m.log_format < 1))
    return fail("log_format must be a positive integer");
  if (const char* problem = validate_meta(m)) return fail(problem);
  out = std::move(m);
  return Status::success();
}

void write_numbers(cv::FileStorage& fs, const char* key, const std::vector<double>& values) {
  fs << key << "[:";
  for (double v : values) fs << v;
  fs << "]";
}

}  // namespace

const char* validate_log_calib(const StereoCalib& c) {
  if (const char* problem = validate_calib(c)) return problem;
  std::array<double, 3> l = c.channel_wavelength_nm;
  std::sort(l.begin(), l.end());
  if (!(l[0] < l[1] && l[1] < l[2])) return "channel wavelengths must be distinct";
  const double alpha = invariance_alpha_from_wavelengths(l[0], l[1], l[2]);
  if (!(std::abs(alpha - c.invariance_alpha) <= 1e-3))
    return "invariance_alpha does not match channel_wavelength_nm (eq. 2.46)";
  return nullptr;
}

Status parse_calibration_text(std::string_view text, const std::string& name, LogCalib& out) {
  YamlFile f;
  Status s = parse_yaml_map(text, name, f);
  return s ? parse_log_calib(name, f, out) : s;
}

Status parse_meta_text(std::string_view text, const std::string& name, LogMeta& out) {
  YamlFile f;
  Status s = parse_yaml_map(text, name, f);
  return s ? parse_meta(name, f, out) : s;
}

Status read_log_calib(const std::string& path, LogCalib& out) {
  std::string text;
  Status s = read_yaml_file(path, text);
  return s ? parse_calibration_text(text, path, out) : s;
}

Status read_calib(const std::string& path, StereoCalib& out) {
  LogCalib lc;
  Status s = read_log_calib(path, lc);
  if (s) out = lc.calib;
  return s;
}

Status read_meta(const std::string& path, LogMeta& out) {
  std::string text;
  Status s = read_yaml_file(path, text);
  return s ? parse_meta_text(text, path, out) : s;
}

Status write_calib(const std::string& path, const StereoCalib& c) {
  if (const char* problem = validate_log_calib(c)) return Status::error("%s: not written: %s", path.c_str(), problem);
  return yaml_guarded(path, [&] {
    cv::Mat T;
    cv::eigen2cv(c.T_vehicle_camera.matrix(), T);
    cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    cv::FileStorage fs = memory_yaml_writer();
    fs << "image_width" << c.width << "image_height" << c.height << "K" << K << "baseline" << c.baseline;
    fs << "T_vehicle_camera" << T;
    write_numbers(fs, "channel_wavelength_nm", {c.channel_wavelength_nm.begin(), c.channel_wavelength_nm.end()});
    fs << "invariance_alpha" << c.invariance_alpha;
    return write_yaml(path, fs);
  });
}

Status write_raw_calib(const std::string& path, const RawStereoRig& rig,
                       const std::array<double, 3>& channel_wavelength_nm, double invariance_alpha) {
  StereoRectification rect;
  if (const char* problem = compute_rectification(rig, rect))
    return Status::error("%s: not written: %s", path.c_str(), problem);
  rect.calib.channel_wavelength_nm = channel_wavelength_nm;
  rect.calib.invariance_alpha = invariance_alpha;
  if (const char* problem = validate_log_calib(rect.calib))
    return Status::error("%s: not written: %s", path.c_str(), problem);
  return yaml_guarded(path, [&] {
    auto K = [](const PinholeDistorted& c) {
      cv::Mat k = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
      return k;
    };
    cv::Mat T_right_left, T_vehicle_left;
    cv::eigen2cv(Eigen::Matrix4d(rig.T_right_left.matrix()), T_right_left);
    cv::eigen2cv(Eigen::Matrix4d(rig.T_vehicle_left.matrix()), T_vehicle_left);
    cv::FileStorage fs = memory_yaml_writer();
    cv::write(fs, "model", std::string("raw_stereo"));
    fs << "image_width" << rig.width << "image_height" << rig.height;
    fs << "left_K" << K(rig.left);
    write_numbers(fs, "left_distortion", {rig.left.k1, rig.left.k2, rig.left.p1, rig.left.p2});
    fs << "right_K" << K(rig.right);
    write_numbers(fs, "right_distortion", {rig.right.k1, rig.right.k2, rig.right.p1, rig.right.p2});
    fs << "T_right_left" << T_right_left << "T_vehicle_left" << T_vehicle_left;
    write_numbers(fs, "channel_wavelength_nm", {channel_wavelength_nm.begin(), channel_wavelength_nm.end()});
    fs << "invariance_alpha" << invariance_alpha;
    return write_yaml(path, fs);
  });
}

Status write_meta(const std::string& path, const LogMeta& m) {
  if (const char* problem = validate_meta(m)) return Status::error("%s: not written: %s", path.c_str(), problem);
  return yaml_guarded(path, [&] {
    cv::FileStorage fs = memory_yaml_writer();
    // cv::write, not operator<<: the latter takes a value starting with '[' or '{' for a structure.
    cv::write(fs, "condition", m.condition);
    cv::write(fs, "seed", std::to_string(m.seed));
    cv::write(fs, "world", m.world);
    cv::write(fs, "route", m.route);
    cv::write(fs, "source", m.source);
    cv::write(fs, "params_hash", m.params_hash);
    write_numbers(fs, "lateral_s", m.lateral_s);
    write_numbers(fs, "lateral_offset", m.lateral_offset);
    cv::write(fs, "log_format", m.log_format);
    return write_yaml(path, fs);
  });
}

}  // namespace dub4::hal
