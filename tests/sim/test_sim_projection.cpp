// A world point projected with the log's ground truth and calibration lands on its object (+-1 px):
// the pose, calib.yml and the renderer agree on every frame convention.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "hal/log/stereo_log.h"
#include "sim_test_util.h"
#include "tools/sim/render_log.h"

using namespace dub4::sim;

TEST(SimProjection, ObjectCentresProjectOntoTheirObjects) {
  RenderRequest req;
  req.condition = "overcast";
  req.length_m = 40;
  req.seed = 5;
  req.out_dir = simtest::temp_dir("projection");
  RenderResult res;
  ASSERT_TRUE(render_log(req, res));
  dub4::hal::StereoLogReader log;
  ASSERT_TRUE(dub4::hal::StereoLogReader::open(req.out_dir, log));
  ASSERT_TRUE(log.has_ground_truth());
  const dub4::StereoCalib& calib = log.calib();
  const World& world = simtest::default_world();
  int checked = 0, red_checked = 0;
  std::vector<std::uint8_t> img(std::size_t(calib.width) * calib.height * 3), img_r(img.size());
  for (int f = 0; f < log.frame_count(); f += 10) {
    const Eigen::Isometry3d T_wv = log.ground_truth(f);
    StereoRenderer renderer(world, *find_condition("overcast"), calib, req.seed);
    FrameDebug dbg;
    std::vector<std::uint8_t> l(img.size()), r(img.size());
    renderer.render(0, T_wv, dub4::make_view(l.data(), calib.width, calib.height, 3),
                    dub4::make_view(r.data(), calib.width, calib.height, 3), &dbg);
    ASSERT_TRUE(log.read_frame(f, dub4::make_view(img.data(), calib.width, calib.height, 3),
                               dub4::make_view(img_r.data(), calib.width, calib.height, 3)));
    // Projection from the files alone: T_world_camera = T_world_vehicle * T_vehicle_camera.
    const Eigen::Isometry3d T_cw = (T_wv * calib.T_vehicle_camera).inverse();
    for (std::uint32_t id = 1; id < world.objects.size(); ++id) {
      const ObjectInfo& o = world.objects[id];
      if (o.kind == ObjectKind::Skyline || o.kind == ObjectKind::Ground || o.kind == ObjectKind::Railing) continue;
      const Eigen::Vector3d pc = T_cw * o.centre;
      if (pc.z() < 2 || pc.z() > 40) continue;
      const double u = calib.fx * pc.x() / pc.z() + calib.cx, v = calib.fy * pc.y() / pc.z() + calib.cy;
      const int iu = int(std::lround(u)), iv = int(std::lround(v));
      if (iu < 1 || iv < 1 || iu >= calib.width - 1 || iv >= calib.height - 1) continue;
      bool hit = false, nearer = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const std::size_t i = std::size_t(iv + dy) * calib.width + iu + dx;
          hit |= dbg.object[i] == id;
          nearer |= dbg.depth[i] > 0 && dbg.depth[i] < pc.z() - 1.5;
        }
      if (!hit && nearer) continue;  // hidden behind something else: nothing to check
      EXPECT_TRUE(hit) << object_kind_name(o.kind) << " " << id << " frame " << f << " at (" << u << ", " << v << ")";
      ++checked;
      if (hit && o.kind == ObjectKind::PostBox) {  // and the log's own pixels show a red post box there
        const std::uint8_t* p = &img[(std::size_t(iv) * calib.width + iu) * 3];
        EXPECT_GT(p[0], 1.8 * p[1]) << "post box pixel not red";
        ++red_checked;
      }
    }
  }
  EXPECT_GE(checked, 20) << "too few visible objects to test the projection";
  std::filesystem::remove_all(req.out_dir);
}
