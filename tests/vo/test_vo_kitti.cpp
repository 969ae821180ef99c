// VO on real data: the KITTI excerpt (51 stereo pairs), imported and run end to end. Drift is checked
// against the ground truth with the same segment measure dub4-vo reports.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "core/vo/visual_odometry.h"
#include "hal/log/stereo_log.h"
#include "tools/common/kitti_import.h"
#include "tools/common/odometry_error.h"

using namespace dub4;

TEST(VisualOdometryKitti, ExcerptDriftIsSmall) {
  const std::string out =
      (std::filesystem::temp_directory_path() / ("dub4_vo_kitti_" + std::to_string(::getpid()))).string();
  std::filesystem::remove_all(out);
  const hal::Status st = host::import_kitti(DUB4_TEST_DATA_DIR "/kitti-excerpt", out);
  ASSERT_TRUE(st.ok) << st.message;
  hal::StereoLogReader log;
  ASSERT_TRUE(hal::StereoLogReader::open(out, log).ok);
  const auto& c = log.calib();
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height), r(l.size());
  VisualOdometry vo(c, VoConfig{});
  host::PoseList est, gt;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < log.frame_count(); ++i) {
    ASSERT_TRUE(log.read_frame(i, make_view(l.data(), c.width, c.height, 1), make_view(r.data(), c.width, c.height, 1)).ok);
    const VoResult res = vo.process(as_const(make_view(l.data(), c.width, c.height, 1)),
                                    as_const(make_view(r.data(), c.width, c.height, 1)), std::uint64_t(i));
    if (i > 0) {
      ASSERT_EQ(res.status, VoStatus::Ok) << "frame " << i;
    }
    T = T * res.T_k_km1.inverse();
    est.push_back(T);
    gt.push_back(log.ground_truth(0).inverse() * log.ground_truth(i));
  }
  const auto e = host::segment_errors(gt, est, host::default_segment_lengths(host::path_length(gt)), 1);
  EXPECT_GT(e.segments, 100);
  EXPECT_LT(e.translational_pct, 1.2);
  EXPECT_LT(e.rotational_deg_per_m, 0.03);
  std::filesystem::remove_all(out);
}
