#include "tools/common/euroc_import.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/camera/rectification.h"
#include "core/common/yaml_text.h"
#include "hal/log/stereo_log.h"
#include "hal/log/text_io.h"
#include "tools/common/png_io.h"

namespace dub4::host {
namespace {

namespace fs = std::filesystem;
using hal::Status;

struct EurocCamera {
  int width = 0, height = 0;
  PinholeDistorted intrinsics;
  Eigen::Isometry3d T_BS = Eigen::Isometry3d::Identity();  // sensor (camera) coords -> body coords
};

struct ImageEntry {
  std::int64_t ns = 0;
  std::string file;
};

struct GroundTruthSample {
  std::int64_t ns = 0;
  Eigen::Vector3d p_RS;
  Eigen::Quaterniond q_RS;
};
using GroundTruth = std::vector<GroundTruthSample, Eigen::aligned_allocator<GroundTruthSample>>;

// sensor.yaml is read with the YAML subset reader (core/common/yaml_text.h), which is robust against
// untrusted text (issue 14: OpenCV's FileStorage reader could hang or crash on crafted files).
bool read_numbers(const yaml::Document& doc, const yaml::Node* node, std::size_t n, double* out) {
  if (!node || node->kind != yaml::Kind::seq || node->size != n) return false;
  std::size_t i = 0;
  for (const yaml::Node* item = doc.first(*node); item; item = doc.next(*item)) {
    if (!yaml::as_number(*item, out[i]) || !std::isfinite(out[i])) return false;
    ++i;
  }
  return true;
}

bool read_int(const yaml::Node* node, long long& out) { return node && yaml::as_integer(*node, out); }

bool is_string(const yaml::Node* node, std::string_view value) {
  return node && node->kind == yaml::Kind::scalar && node->text == value;
}

// EuRoC writes T_BS as a plain map {cols: 4, rows: 4, data: [16 numbers]}, not an opencv-matrix, so
// it is read by hand (which also accepts an opencv-matrix: the same keys plus dt).
const char* read_T_BS(const yaml::Document& doc, const yaml::Node* node, Eigen::Isometry3d& out) {
  double data[16];
  long long rows = 0, cols = 0;
  if (!node || node->kind != yaml::Kind::map || !read_int(doc.find(*node, "rows"), rows) ||
      !read_int(doc.find(*node, "cols"), cols) || rows != 4 || cols != 4 ||
      !read_numbers(doc, doc.find(*node, "data"), 16, data))
    return "T_BS must be {rows: 4, cols: 4, data: [16 numbers]}";
  const Eigen::Matrix4d T = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(data);
  if (T.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) return "T_BS bottom row must be 0 0 0 1";
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  // The file's 12 digits leave R slightly off orthonormal; anything worse is not a pose.
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
    return "T_BS rotation is not orthonormal";
  out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  out.translation() = T.topRightCorner<3, 1>();
  return nullptr;
}

const char* parse_sensor_yaml(const yaml::Document& doc, EurocCamera& cam) {
  const yaml::Node& root = doc.root();
  if (root.kind != yaml::Kind::map) return "not a YAML map";
  if (const char* problem = read_T_BS(doc, doc.find(root, "T_BS"), cam.T_BS)) return problem;
  double resolution[2], k[4], d[4];
  if (!read_numbers(doc, doc.find(root, "resolution"), 2, resolution)) return "resolution must be [width, height]";
  if (!(resolution[0] >= 1 && resolution[0] <= 65535 && resolution[1] >= 1 && resolution[1] <= 65535))
    return "resolution must be [width, height] in [1, 65535]";
  cam.width = int(resolution[0]);
  cam.height = int(resolution[1]);
  if (cam.width != resolution[0] || cam.height != resolution[1]) return "resolution must be integers";
  const yaml::Node* model = doc.find(root, "camera_model");
  if (model && !is_string(model, "pinhole")) return "camera_model must be pinhole";
  if (!is_string(doc.find(root, "distortion_model"), "radial-tangential"))
    return "distortion_model must be radial-tangential (the only model dub4 rectifies)";
  if (!read_numbers(doc, doc.find(root, "intrinsics"), 4, k)) return "intrinsics must be [fu, fv, cu, cv]";
  if (!read_numbers(doc, doc.find(root, "distortion_coefficients"), 4, d))
    return "distortion_coefficients must be [k1, k2, p1, p2]";
  cam.intrinsics = {k[0], k[1], k[2], k[3], d[0], d[1], d[2], d[3]};
  return nullptr;
}

Status read_sensor_yaml(const std::string& path, EurocCamera& cam) {
  if (!fs::is_regular_file(path)) return Status::error("%s: missing", path.c_str());
  std::string text;
  Status s = hal::read_text_file(path, yaml::Limits{}.max_bytes, text);
  if (!s) return s;
  yaml::Document doc;
  std::string error;
  if (!yaml::parse(text, doc, error)) return Status::error("%s: malformed YAML: %s", path.c_str(), error.c_str());
  if (const char* problem = parse_sensor_yaml(doc, cam)) return Status::error("%s: %s", path.c_str(), problem);
  return Status::success();
}

// Comma-separated fields of one line, spaces and a trailing '\r' (the files have CRLF ends) trimmed.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    std::string f = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto first = f.find_first_not_of(" \t\r");
    const auto last = f.find_last_not_of(" \t\r");
    fields.push_back(first == std::string::npos ? "" : f.substr(first, last - first + 1));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

template <typename T>
bool parse_field(const std::string& s, T& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && !s.empty();
}

// cam*/data.csv: "#timestamp [ns],filename", timestamps strictly increasing.
Status read_image_list(const std::string& path, std::vector<ImageEntry>& out) {
  out.clear();
  return hal::for_each_data_line(path, [&](int line, const std::string& text) {
    const std::vector<std::string> f = split_csv(text);
    ImageEntry e;
    if (f.size() != 2 || !parse_field(f[0], e.ns) || f[1].empty() || f[1].find('/') != std::string::npos)
      return Status::error("%s:%d: expected 'timestamp_ns,filename'", path.c_str(), line);
    e.file = f[1];
    if (!out.empty() && e.ns <= out.back().ns)
      return Status::error("%s:%d: timestamp is not after the previous one", path.c_str(), line);
    out.push_back(std::move(e));
    return Status::success();
  });
}

// state_groundtruth_estimate0/data.csv: timestamp, p_RS_R xyz, q_RS wxyz, then velocities and biases.
Status read_ground_truth(const std::string& path, GroundTruth& out) {
  out.clear();
  return hal::for_each_data_line(path, [&](int line, const std::string& text) {
    const std::vector<std::string> f = split_csv(text);
    GroundTruthSample g;
    double v[7];
    bool ok = f.size() >= 8 && parse_field(f[0], g.ns);
    for (int i = 0; ok && i < 7; ++i) ok = parse_field(f[1 + i], v[i]) && std::isfinite(v[i]);
    if (!ok)
      return Status::error("%s:%d: expected 'timestamp_ns, px, py, pz, qw, qx, qy, qz, ...'", path.c_str(), line);
    g.p_RS = Eigen::Vector3d(v[0], v[1], v[2]);
    g.q_RS = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
    if (!(std::abs(g.q_RS.norm() - 1.0) <= 1e-2))
      return Status::error("%s:%d: quaternion is not unit", path.c_str(), line);
    g.q_RS.normalize();
    if (!out.empty() && g.ns <= out.back().ns)
      return Status::error("%s:%d: timestamp is not after the previous one", path.c_str(), line);
    out.push_back(g);
    return Status::success();
  });
}

// T_R_B at time ns, linear in position and slerp in rotation between the two samples around it.
// False outside the ground truth's time span.
bool interpolate(const GroundTruth& gt, std::int64_t ns, Eigen::Isometry3d& out) {
  if (gt.empty() || ns < gt.front().ns || ns > gt.back().ns) return false;
  auto after =
      std::upper_bound(gt.begin(), gt.end(), ns, [](std::int64_t t, const GroundTruthSample& g) { return t < g.ns; });
  if (after == gt.end()) --after;  // ns == last sample
  const auto before = after == gt.begin() ? after : after - 1;
  const double s = after == before ? 0.0 : double(ns - before->ns) / double(after->ns - before->ns);
  out = Eigen::Isometry3d::Identity();
  out.linear() = before->q_RS.slerp(s, after->q_RS).toRotationMatrix();
  out.translation() = (1.0 - s) * before->p_RS + s * after->p_RS;
  return true;
}

struct Pair {
  std::int64_t ns;
  std::string left, right;  // image paths
  Eigen::Isometry3d T_world_vehicle = Eigen::Isometry3d::Identity();
};

// mav0/ inside the sequence directory, or the directory itself if it is mav0.
fs::path find_mav0(const fs::path& root) {
  return fs::is_directory(root / "mav0") || !fs::is_directory(root / "cam0") ? root / "mav0" : root;
}

std::string log_dir_name(std::string d) {
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  return d;
}

}  // namespace

Status import_euroc(const std::string& euroc_dir, const std::string& out_log_dir, const EurocImportOptions& options,
                    EurocImportSummary* summary) {
  const fs::path mav0 = find_mav0(fs::path(euroc_dir));
  if (!fs::is_directory(mav0)) return Status::error("%s: missing directory", mav0.c_str());
  const std::string yaml0 = (mav0 / "cam0" / "sensor.yaml").string(), yaml1 = (mav0 / "cam1" / "sensor.yaml").string();
  const std::string csv0 = (mav0 / "cam0" / "data.csv").string(), csv1 = (mav0 / "cam1" / "data.csv").string();
  EurocCamera cam0, cam1;
  Status s = read_sensor_yaml(yaml0, cam0);
  if (s) s = read_sensor_yaml(yaml1, cam1);
  if (!s) return s;
  if (cam0.width != cam1.width || cam0.height != cam1.height)
    return Status::error("%s: resolution %dx%d differs from %s", yaml1.c_str(), cam1.width, cam1.height, yaml0.c_str());

  // Vehicle := body frame B; the left camera is cam0.
  RawStereoRig rig;
  rig.width = cam0.width;
  rig.height = cam0.height;
  rig.left = cam0.intrinsics;
  rig.right = cam1.intrinsics;
  rig.T_vehicle_left = cam0.T_BS;
  rig.T_right_left = cam1.T_BS.inverse() * cam0.T_BS;
  StereoRectification rect;
  if (const char* problem = compute_rectification(rig, rect))
    return Status::error("%s, %s: cannot rectify: %s", yaml0.c_str(), yaml1.c_str(), problem);

  std::vector<ImageEntry> list0, list1;
  if (!(s = read_image_list(csv0, list0)) || !(s = read_image_list(csv1, list1))) return s;
  std::vector<Pair> pairs;
  for (std::size_t i = 0, j = 0; i < list0.size() && j < list1.size();) {  // both lists are sorted
    if (list0[i].ns < list1[j].ns) {
      ++i;
    } else if (list1[j].ns < list0[i].ns) {
      ++j;
    } else {
      pairs.push_back({list0[i].ns, (mav0 / "cam0" / "data" / list0[i].file).string(),
                       (mav0 / "cam1" / "data" / list1[j].file).string()});
      ++i, ++j;
    }
  }
  EurocImportSummary sum;
  sum.unpaired = int(list0.size() + list1.size() - 2 * pairs.size());
  if (pairs.empty()) return Status::error("%s, %s: no timestamp appears in both", csv0.c_str(), csv1.c_str());

  const fs::path gt_path = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (fs::exists(gt_path)) {
    GroundTruth gt;
    if (!(s = read_ground_truth(gt_path.string(), gt))) return s;
    // Every frame of a log has a pose or none has: pairs outside the ground truth's span are dropped.
    std::vector<Pair> kept;
    for (Pair& p : pairs)
      if (interpolate(gt, p.ns, p.T_world_vehicle)) kept.push_back(std::move(p));
    sum.outside_ground_truth = int(pairs.size() - kept.size());
    if (kept.empty()) return Status::error("%s: no image time inside its time span", gt_path.c_str());
    pairs = std::move(kept);
    sum.ground_truth = true;
  }

  const PngDecoder png;
  int width = 0, height = 0, channels = 0;
  if (!(s = png.probe(pairs[0].left, width, height, channels))) return s;
  if (width != rig.width || height != rig.height)
    return Status::error("%s: image is %dx%d, %s says %dx%d", pairs[0].left.c_str(), width, height, yaml0.c_str(),
                         rig.width, rig.height);

  hal::LogMeta meta;
  meta.condition = "real";
  meta.route = "euroc";
  meta.source = "euroc:" + fs::weakly_canonical(fs::absolute(mav0)).string() + (options.rectify ? " (rectified)" : "");
  hal::StereoLogWriter writer;
  if (!(s = writer.open(out_log_dir, rect.calib, meta))) return s;
  if (!options.rectify) {
    // The writer wrote the rectified calib into DIR.partial (docs/LOG_FORMAT.md); the raw frames need the
    // raw model, written there before commit so the published log is never half-raw.
    const auto& l = rect.calib.channel_wavelength_nm;
    s = hal::write_raw_calib(log_dir_name(out_log_dir) + ".partial/calib.yml", rig, l, rect.calib.invariance_alpha);
    if (!s) return s;  // the writer's destructor removes DIR.partial
  }

  RectifyMaps maps[2];
  if (options.rectify) {
    build_rectify_maps(rig, rect, StereoSide::left, maps[0]);
    build_rectify_maps(rig, rect, StereoSide::right, maps[1]);
  }
  const std::size_t size = std::size_t(width) * height * channels;
  std::vector<std::uint8_t> raw[2] = {std::vector<std::uint8_t>(size), std::vector<std::uint8_t>(size)};
  std::vector<std::uint8_t> rectified[2] = {std::vector<std::uint8_t>(size), std::vector<std::uint8_t>(size)};
  for (const Pair& p : pairs) {
    ImageU8 out[2];
    for (int side = 0; side < 2; ++side) {
      const ImageU8 raw_view = make_view(raw[side].data(), width, height, channels);
      if (!(s = png.decode(side == 0 ? p.left : p.right, raw_view))) return s;
      out[side] = raw_view;
      if (options.rectify) {
        out[side] = make_view(rectified[side].data(), width, height, channels);
        remap_bilinear(as_const(raw_view), maps[side].map_x.data(), maps[side].map_y.data(), out[side]);
      }
    }
    const double t = double(p.ns - pairs[0].ns) * 1e-9;  // seconds since the first frame
    s = writer.write_frame(t, as_const(out[0]), as_const(out[1]), sum.ground_truth ? &p.T_world_vehicle : nullptr);
    if (!s) return s;
    if (options.progress) options.progress(int(&p - pairs.data()) + 1, int(pairs.size()));
  }
  if (!(s = writer.commit())) return s;
  sum.frames = int(pairs.size());
  if (summary) *summary = sum;
  return Status::success();
}

}  // namespace dub4::host
