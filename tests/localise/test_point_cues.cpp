// PointCues on real frames of the synthetic town: every cue finds features, their stereo landmarks
// reproject onto them, nothing is further than the range, a monochrome camera turns the invariant
// cues off, and extract() allocates nothing.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <vector>

#include "alloc_counter.h"
#include "core/geometry/pose_solver.h"
#include "core/image/grayscale.h"
#include "core/localise/point_cues.h"
#include "hal/camera/rectifying_source.h"
#include "tools/common/png_io.h"
#include "tools/sim/render_log.h"

namespace dub4 {
namespace {

struct Frames {
  StereoCalib calib;
  int channels = 0;
  std::vector<std::vector<std::uint8_t>> left, right;
  ConstImageU8 l(std::size_t i) const { return make_view(left[i].data(), calib.width, calib.height, channels); }
  ConstImageU8 r(std::size_t i) const { return make_view(right[i].data(), calib.width, calib.height, channels); }
};

const Frames& frames() {
  static Frames f = [] {
    Frames out;
    sim::RenderRequest req;  // a few metres of the town: six stereo frames
    req.length_m = 4;
    req.seed = 5;
    req.out_dir = (std::filesystem::temp_directory_path() / ("dub4_point_cues_" + std::to_string(::getpid()))).string();
    sim::RenderResult res;
    if (!sim::render_log(req, res)) return out;
    hal::RectifyingSource src;
    const host::PngDecoder png;
    if (!hal::RectifyingSource::open(req.out_dir, src, &png)) return out;
    out.calib = src.calib();
    out.channels = src.channels();
    for (int i = 0; i < 6 && i < src.frame_count(); ++i) {
      std::vector<std::uint8_t> l(std::size_t(out.calib.width) * out.calib.height * out.channels), r(l.size());
      if (!src.read_frame(i, make_view(l.data(), out.calib.width, out.calib.height, out.channels),
                          make_view(r.data(), out.calib.width, out.calib.height, out.channels)))
        return Frames{};
      out.left.push_back(std::move(l));
      out.right.push_back(std::move(r));
    }
    std::filesystem::remove_all(req.out_dir);
    return out;
  }();
  return f;
}

TEST(PointCues, EveryCueFindsFeaturesWhoseLandmarksReprojectOntoThem) {
  const Frames& f = frames();
  ASSERT_EQ(f.channels, 3) << "the test log did not render";
  ASSERT_GE(f.left.size(), 4u);
  VisualOdometry vo(f.calib, VoConfig{});
  PointCues cues(f.calib, PointCueConfig{}, 3);
  ASSERT_TRUE(cues.invariant_available());
  vo.process(f.l(0), f.r(0), 0);
  cues.extract(f.l(0), f.r(0), vo.last_frame());
  const CueFrameView v = cues.view();
  const MonoCamera cam = left_camera(f.calib);
  int with_depth[kPointCueCount] = {}, sum = 0;
  for (int t = 0; t < kPointCueCount; ++t) {
    EXPECT_TRUE(cues.active(FeatureType(t))) << t;
    EXPECT_GT(cues.count(FeatureType(t)), 50) << feature_type_name(FeatureType(t));
    EXPECT_LE(cues.count(FeatureType(t)), PointCueConfig{}.capacity[t]);
    sum += cues.count(FeatureType(t));
  }
  EXPECT_EQ(v.count, sum);
  for (int k = 0; k < v.count; ++k) {
    if (k > 0) {
      EXPECT_LE(v.live[k - 1].type, v.live[k].type) << "grouped by cue, in cue order";
    }
    const Eigen::Vector2f uv = v.live[k].uv;
    EXPECT_TRUE(uv.x() >= 0 && uv.y() >= 0 && uv.x() < f.calib.width && uv.y() < f.calib.height);
    const Eigen::Vector4f X = v.landmark[k];
    if (X.w() == 0) continue;
    ++with_depth[int(v.live[k].type)];
    EXPECT_LE(X.head<3>().norm(), PointCueConfig{}.max_landmark_range_m + 1e-3f);
    Eigen::Vector2d p;
    ASSERT_TRUE(project_to_image(cam, cam.T_camera_vehicle * X.head<3>().cast<double>(), p));
    EXPECT_LT((p - uv.cast<double>()).norm(), 0.05) << feature_type_name(v.live[k].type) << " landmark " << k;
  }
  for (int t = 0; t < kPointCueCount; ++t)
    EXPECT_GT(with_depth[t], 20) << feature_type_name(FeatureType(t)) << ": a node keeps only stereo points";
}

TEST(PointCues, MonochromeCameraTurnsTheInvariantCuesOff) {
  const Frames& f = frames();
  ASSERT_EQ(f.channels, 3);
  std::vector<std::uint8_t> gl(std::size_t(f.calib.width) * f.calib.height), gr(gl.size());
  rgb_to_gray(f.l(0), make_view(gl.data(), f.calib.width, f.calib.height));
  rgb_to_gray(f.r(0), make_view(gr.data(), f.calib.width, f.calib.height));
  const ConstImageU8 l = make_view<const std::uint8_t>(gl.data(), f.calib.width, f.calib.height);
  const ConstImageU8 r = make_view<const std::uint8_t>(gr.data(), f.calib.width, f.calib.height);
  VisualOdometry vo(f.calib, VoConfig{});
  PointCues cues(f.calib, PointCueConfig{}, 1);
  EXPECT_FALSE(cues.invariant_available());
  EXPECT_FALSE(cues.active(FeatureType::BriefInvariant));
  EXPECT_FALSE(cues.active(FeatureType::SurfInvariant));
  EXPECT_TRUE(cues.active(FeatureType::SurfGray));
  vo.process(l, r, 0);
  cues.extract(l, r, vo.last_frame());
  EXPECT_GT(cues.count(FeatureType::BriefGray), 50);
  EXPECT_GT(cues.count(FeatureType::SurfGray), 50);
  EXPECT_EQ(cues.count(FeatureType::BriefInvariant), 0);
  EXPECT_EQ(cues.count(FeatureType::SurfInvariant), 0);
  // The colour camera's grayscale SURF is the same: the cue does not depend on how gray was made.
  PointCues colour(f.calib, PointCueConfig{}, 3);
  VisualOdometry vo3(f.calib, VoConfig{});
  vo3.process(f.l(0), f.r(0), 0);
  colour.extract(f.l(0), f.r(0), vo3.last_frame());
  EXPECT_EQ(colour.count(FeatureType::SurfGray), cues.count(FeatureType::SurfGray));
}

TEST(PointCues, DisabledCuesAreNotExtractedAndCostNoMemory) {
  const Frames& f = frames();
  ASSERT_EQ(f.channels, 3);
  PointCueConfig only_gray;
  only_gray.enabled[1] = only_gray.enabled[2] = only_gray.enabled[3] = false;
  EXPECT_LT(PointCues::buffer_bytes(f.calib, only_gray, 3), PointCues::buffer_bytes(f.calib, PointCueConfig{}, 3) / 4);
  VisualOdometry vo(f.calib, VoConfig{});
  PointCues cues(f.calib, only_gray, 3);
  vo.process(f.l(0), f.r(0), 0);
  cues.extract(f.l(0), f.r(0), vo.last_frame());
  EXPECT_EQ(cues.view().count, cues.count(FeatureType::BriefGray));
  EXPECT_GT(cues.count(FeatureType::BriefGray), 50);
}

TEST(PointCues, ExtractAllocatesNothing) {
  const Frames& f = frames();
  ASSERT_EQ(f.channels, 3);
  VisualOdometry vo(f.calib, VoConfig{});
  PointCues cues(f.calib, PointCueConfig{}, 3);
  vo.process(f.l(0), f.r(0), 0);
  cues.extract(f.l(0), f.r(0), vo.last_frame());  // warm
  long allocations = 0;
  for (std::size_t i = 1; i < f.left.size(); ++i) {
    vo.process(f.l(i), f.r(i), i);
    test::AllocationScope scope;
    cues.extract(f.l(i), f.r(i), vo.last_frame());
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace dub4
