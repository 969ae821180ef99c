#pragma once
// Converts a KITTI odometry sequence (grayscale rectified stereo) into a dub4 stereo log.
#include <functional>
#include <string>

#include "hal/log/status.h"

namespace dub4::host {

// kitti_dir holds calib.txt (P0 and P1, labelled "P0:" or as the first two unlabelled lines),
// image_l/ and image_r/ (or KITTI's own image_0/ and image_1/) with NNNNNN.png, and optionally
// poses.txt (3x4 left-camera poses) and times.txt. Writes out_log_dir with 1-channel PGM frames.
// progress(done, total) after each frame written (nullable).
hal::Status import_kitti(const std::string& kitti_dir, const std::string& out_log_dir,
                         const std::function<void(int done, int total)>& progress = {});

}  // namespace dub4::host
