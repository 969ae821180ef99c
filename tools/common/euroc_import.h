#pragma once
// Converts a EuRoC MAV sequence (ASL layout: mav0/cam0, mav0/cam1, optional ground truth) into a dub4
// stereo log. The vehicle frame is EuRoC's body (IMU) frame B; see docs/LOG_FORMAT.md.
#include <functional>
#include <string>

#include "hal/log/status.h"

namespace dub4::host {

struct EurocImportOptions {
  // false: copy the raw images and write a raw_stereo calib.yml (hal rectifies when reading);
  // true: write rectified images and a rectified calib.yml.
  bool rectify = false;
  std::function<void(int done, int total)> progress;  // after each stereo pair written (nullable)
};

struct EurocImportSummary {
  int frames = 0;                // stereo pairs written
  int unpaired = 0;              // images of one camera with no equal timestamp in the other
  int outside_ground_truth = 0;  // pairs dropped because they fall outside the ground-truth time span
  bool ground_truth = false;     // groundtruth.txt written
};

// euroc_dir is the sequence directory holding mav0/ (or mav0 itself). Writes out_log_dir atomically.
hal::Status import_euroc(const std::string& euroc_dir, const std::string& out_log_dir,
                         const EurocImportOptions& options = {}, EurocImportSummary* summary = nullptr);

}  // namespace dub4::host
