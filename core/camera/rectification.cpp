#include "core/camera/rectification.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace dub4 {
namespace {

// Newton on a monotonic radial model converges quadratically from the distorted point; 10 steps are
// far more than EuRoC-strength distortion needs, and a fixed count keeps the cost predictable.
constexpr int kUndistortIterations = 10;
// The raw outline used to choose K is inset by this much (pixels), so that sampling it at whole
// pixels cannot let a rectified pixel fall a hair outside the raw image.
constexpr double kOutlineInsetPx = 0.25;

const PinholeDistorted& camera(const RawStereoRig& rig, StereoSide side) {
  return side == StereoSide::left ? rig.left : rig.right;
}

bool is_rotation(const Eigen::Matrix3d& R) {
  return R.allFinite() && (R * R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0;
}

const char* validate_camera(const PinholeDistorted& c, int width, int height) {
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy)) return "focal length not positive";
  if (!(c.cx >= 0 && c.cx <= width && c.cy >= 0 && c.cy <= height)) return "principal point outside the image";
  for (double k : {c.k1, c.k2, c.p1, c.p2})
    if (!std::isfinite(k)) return "distortion coefficient not finite";
  return nullptr;
}

// The largest axis-aligned rectangle, in rectified normalized coordinates, inside the outline of one
// raw image. Each edge of the outline lies beyond its side of the rectangle, and the outline winds
// around the rectangle's interior point (the raw image centre), so the rectangle is inside.
struct Box {
  double x_min, x_max, y_min, y_max;
};

const char* inner_box(const PinholeDistorted& cam, const Eigen::Matrix3d& R_rect, int width, int height, Box& box) {
  box = {-1e300, 1e300, -1e300, 1e300};
  const double lo = kOutlineInsetPx, right = width - 1 - kOutlineInsetPx, bottom = height - 1 - kOutlineInsetPx;
  bool ok = true;
  auto sample = [&](double u, double v, double& n_x, double& n_y) {
    const Eigen::Vector2d d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy);
    const Eigen::Vector2d n = undistort_normalized(cam, d);
    // A model that folds over inside the image has no inverse there: no rectification.
    ok = ok && (distort_normalized(cam, n) - d).norm() < 1e-9;
    const Eigen::Vector3d p = R_rect * Eigen::Vector3d(n.x(), n.y(), 1.0);
    ok = ok && p.z() > 1e-6;
    n_x = p.x() / p.z();
    n_y = p.y() / p.z();
  };
  double x, y;
  for (double v = lo;; v = std::min(v + 1.0, bottom)) {  // left and right edges
    sample(lo, v, x, y);
    box.x_min = std::max(box.x_min, x);
    sample(right, v, x, y);
    box.x_max = std::min(box.x_max, x);
    if (v == bottom) break;
  }
  for (double u = lo;; u = std::min(u + 1.0, right)) {  // top and bottom edges
    sample(u, lo, x, y);
    box.y_min = std::max(box.y_min, y);
    sample(u, bottom, x, y);
    box.y_max = std::min(box.y_max, y);
    if (u == right) break;
  }
  double centre_x, centre_y;
  sample(0.5 * (width - 1), 0.5 * (height - 1), centre_x, centre_y);
  if (!ok) return "distortion not invertible inside the image";
  if (!(box.x_min < centre_x && centre_x < box.x_max && box.y_min < centre_y && centre_y < box.y_max))
    return "distortion or rotation too strong: no valid rectified region";
  return nullptr;
}

template <int C>
void remap_rows(ConstImageU8 src, const float* map_x, const float* map_y, ImageU8 dst) {
  const float max_x = float(src.width - 1), max_y = float(src.height - 1);
  const int last_x0 = src.width - 2, last_y0 = src.height - 2;
  for (int y = 0; y < dst.height; ++y) {
    const float* mx = map_x + std::ptrdiff_t(y) * dst.width;
    const float* my = map_y + std::ptrdiff_t(y) * dst.width;
    std::uint8_t* out = dst.row(y);
    for (int x = 0; x < dst.width; ++x) {
      // Branch-free: an outside (or NaN) sample reads pixel (0, 0) and is masked to 0 afterwards.
      const bool inside = mx[x] >= 0.0f && mx[x] <= max_x && my[x] >= 0.0f && my[x] <= max_y;
      const float sx = inside ? mx[x] : 0.0f, sy = inside ? my[x] : 0.0f;
      const int x0 = std::min(int(sx), last_x0), y0 = std::min(int(sy), last_y0);
      const float ax = sx - float(x0), ay = sy - float(y0);
      const std::uint8_t* p = src.row(y0) + x0 * C;
      const std::uint8_t* q = p + src.stride;
      for (int c = 0; c < C; ++c) {
        const float top = float(p[c]) + ax * float(int(p[c + C]) - int(p[c]));
        const float bot = float(q[c]) + ax * float(int(q[c + C]) - int(q[c]));
        const float v = top + ay * (bot - top);
        out[x * C + c] = inside ? std::uint8_t(v + 0.5f) : std::uint8_t(0);
      }
    }
  }
}

}  // namespace

const char* validate_raw_rig(const RawStereoRig& rig) {
  if (rig.width < 2 || rig.height < 2 || rig.width > 8192 || rig.height > 8192) return "image size out of range";
  if (const char* problem = validate_camera(rig.left, rig.width, rig.height)) return problem;
  if (const char* problem = validate_camera(rig.right, rig.width, rig.height)) return problem;
  if (!is_rotation(rig.T_right_left.linear()) || !rig.T_right_left.translation().allFinite())
    return "T_right_left is not a rigid transform";
  if (!is_rotation(rig.T_vehicle_left.linear()) || !rig.T_vehicle_left.translation().allFinite())
    return "T_vehicle_left is not a rigid transform";
  const double baseline = rig.T_right_left.translation().norm();
  if (!(baseline > 0 && baseline < 10)) return "baseline not in (0, 10) m";
  return nullptr;
}

Eigen::Vector2d distort_normalized(const PinholeDistorted& c, const Eigen::Vector2d& n) {
  const double x = n.x(), y = n.y(), r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (c.k1 + r2 * c.k2);
  return {x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x),
          y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y};
}

Eigen::Vector2d undistort_normalized(const PinholeDistorted& c, const Eigen::Vector2d& d) {
  Eigen::Vector2d n = d;
  for (int i = 0; i < kUndistortIterations; ++i) {
    const double x = n.x(), y = n.y(), r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (c.k1 + r2 * c.k2);
    const double dradial = 2.0 * (c.k1 + 2.0 * c.k2 * r2);  // d(radial)/d(r2) * 2
    // Jacobian of distort_normalized (symmetric).
    const double j_xx = radial + x * x * dradial + 2.0 * c.p1 * y + 6.0 * c.p2 * x;
    const double j_yy = radial + y * y * dradial + 6.0 * c.p1 * y + 2.0 * c.p2 * x;
    const double j_xy = x * y * dradial + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
    const double det = j_xx * j_yy - j_xy * j_xy;
    if (!(std::abs(det) > 1e-12)) break;  // folded model: no better estimate exists
    const Eigen::Vector2d e = distort_normalized(c, n) - d;
    n.x() -= (j_yy * e.x() - j_xy * e.y()) / det;
    n.y() -= (j_xx * e.y() - j_xy * e.x()) / det;
  }
  return n;
}

Eigen::Vector2d project_distorted(const PinholeDistorted& c, const Eigen::Vector3d& p) {
  const Eigen::Vector2d d = distort_normalized(c, Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
  return {c.fx * d.x() + c.cx, c.fy * d.y() + c.cy};
}

Eigen::Vector3d unproject_distorted(const PinholeDistorted& c, const Eigen::Vector2d& raw) {
  const Eigen::Vector2d n = undistort_normalized(c, Eigen::Vector2d((raw.x() - c.cx) / c.fx, (raw.y() - c.cy) / c.fy));
  return {n.x(), n.y(), 1.0};
}

const char* compute_rectification(const RawStereoRig& rig, StereoRectification& out) {
  if (const char* problem = validate_raw_rig(rig)) return problem;
  // Half the relative rotation each: X'_l = H X_l, X'_r = H^T X_r gives X'_r = X'_l + H^T t.
  const Eigen::AngleAxisd relative(rig.T_right_left.linear());
  const Eigen::Matrix3d half = Eigen::AngleAxisd(0.5 * relative.angle(), relative.axis()).toRotationMatrix();
  const Eigen::Vector3d t_common = half.transpose() * rig.T_right_left.translation();
  // The right camera centre, -t_common, must end on +x: the smallest rotation that puts it there.
  const Eigen::Vector3d right_centre = -t_common.normalized();
  if (!(right_centre.x() > std::cos(M_PI / 4)))
    return "right camera is not to the right of the left one (baseline more than 45 deg off +x)";
  const Eigen::Matrix3d align =
      Eigen::Quaterniond::FromTwoVectors(right_centre, Eigen::Vector3d::UnitX()).toRotationMatrix();

  StereoRectification r;
  r.R_rect_left = align * half;
  r.R_rect_right = align * half.transpose();
  Box left_box, right_box;
  if (const char* problem = inner_box(rig.left, r.R_rect_left, rig.width, rig.height, left_box)) return problem;
  if (const char* problem = inner_box(rig.right, r.R_rect_right, rig.width, rig.height, right_box)) return problem;
  const Box box{std::max(left_box.x_min, right_box.x_min), std::min(left_box.x_max, right_box.x_max),
                std::max(left_box.y_min, right_box.y_min), std::min(left_box.y_max, right_box.y_max)};
  if (!(box.x_min < box.x_max && box.y_min < box.y_max)) return "the two cameras' valid regions do not overlap";

  // Pixel centres 0 .. width-1 span the box in the tighter direction; the other is centred in it.
  StereoCalib& c = r.calib;
  c.width = rig.width;
  c.height = rig.height;
  const double f = std::max((rig.width - 1) / (box.x_max - box.x_min), (rig.height - 1) / (box.y_max - box.y_min));
  c.fx = c.fy = f;
  c.cx = 0.5 * (rig.width - 1) - f * 0.5 * (box.x_min + box.x_max);
  c.cy = 0.5 * (rig.height - 1) - f * 0.5 * (box.y_min + box.y_max);
  c.baseline = rig.T_right_left.translation().norm();
  Eigen::Isometry3d rect_to_left = Eigen::Isometry3d::Identity();
  rect_to_left.linear() = r.R_rect_left.transpose();
  c.T_vehicle_camera = rig.T_vehicle_left * rect_to_left;
  const auto& l = c.channel_wavelength_nm;
  c.invariance_alpha = invariance_alpha_from_wavelengths(l[2], l[1], l[0]);
  if (const char* problem = validate_calib(c)) return problem;
  out = r;
  return nullptr;
}

Eigen::Vector2d rectify_point(const RawStereoRig& rig, const StereoRectification& rect, StereoSide side,
                              const Eigen::Vector2d& raw_pixel) {
  const Eigen::Vector3d p = rect.rotation(side) * unproject_distorted(camera(rig, side), raw_pixel);
  const StereoCalib& c = rect.calib;
  return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy};
}

void build_rectify_maps(const RawStereoRig& rig, const StereoRectification& rect, StereoSide side, RectifyMaps& out) {
  const PinholeDistorted& cam = camera(rig, side);
  const Eigen::Matrix3d raw_from_rect = rect.rotation(side).transpose();
  const StereoCalib& c = rect.calib;
  out.width = c.width;
  out.height = c.height;
  out.map_x.assign(std::size_t(c.width) * c.height, -1.0f);
  out.map_y.assign(out.map_x.size(), -1.0f);
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const Eigen::Vector3d ray = raw_from_rect * Eigen::Vector3d((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0);
      if (!(ray.z() > 1e-6)) continue;  // behind the raw camera: no sample
      // Far off-axis the polynomial can fold back into the image; only rays it maps one-to-one count.
      const Eigen::Vector2d n(ray.x() / ray.z(), ray.y() / ray.z());
      const Eigen::Vector2d d = distort_normalized(cam, n);
      if (!d.allFinite() || !((undistort_normalized(cam, d) - n).norm() < 1e-6)) continue;
      const Eigen::Vector2d raw(cam.fx * d.x() + cam.cx, cam.fy * d.y() + cam.cy);
      const std::size_t i = std::size_t(v) * c.width + u;
      out.map_x[i] = float(raw.x());
      out.map_y[i] = float(raw.y());
    }
  }
}

void remap_bilinear(ConstImageU8 src, const float* map_x, const float* map_y, ImageU8 dst) {
  if (src.channels != dst.channels || src.width < 2 || src.height < 2 || src.data == nullptr || dst.data == nullptr)
    return;
  if (src.channels == 1) remap_rows<1>(src, map_x, map_y, dst);
  if (src.channels == 3) remap_rows<3>(src, map_x, map_y, dst);
}

}  // namespace dub4
