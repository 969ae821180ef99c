#include "core/vo/stereo_depth.h"

#include <cmath>

namespace dub4 {

void stereo_landmarks(ConstImageU8 left, ConstImageU8 right, ConstImageU8 smooth_left, ConstImageU8 smooth_right,
                      const IVector<Keypoint>& kps, const StereoDepthConfig& cfg, const StereoGeometry& g,
                      const Eigen::Isometry3d& T_vehicle_camera, IVector<StereoMatch>& scratch,
                      Eigen::Vector4d* landmark, float* disparity) {
  for (std::size_t i = 0; i < kps.size(); ++i) {
    landmark[i] = Eigen::Vector4d(0, 0, 0, 0);  // no depth until stereo says so
    if (disparity) disparity[i] = 0;
  }
  scratch.clear();
  match_stereo(left, right, kps, cfg.stereo, scratch);
  for (StereoMatch& m : scratch) {
    const Keypoint& k = kps[std::size_t(m.left_index)];
    // match_stereo works at the keypoint's nearest pixel; the disparity found there is that of the
    // keypoint's sub-pixel position too (depth is smooth over a pixel).
    const int tx = int(std::lround(k.x)), ty = int(std::lround(k.y));
    if (cfg.lk_alignment && m.right_y == float(ty)) {
      float xr = float(tx) - m.disparity;
      if (align_patch_1d(smooth_left, tx, ty, smooth_right, xr, ty, cfg.align) && float(tx) - xr > 0.1f)
        m.disparity = float(tx) - xr;
    }
    const Eigen::Vector3d pc = triangulate(g, k.x, k.y, m.disparity);
    const Eigen::Vector3d pv = T_vehicle_camera * pc;
    landmark[std::size_t(m.left_index)] = Eigen::Vector4d(pv.x(), pv.y(), pv.z(), 1.0);
    if (disparity) disparity[std::size_t(m.left_index)] = m.disparity;
  }
}

}  // namespace dub4
