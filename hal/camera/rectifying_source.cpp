#include "hal/camera/rectifying_source.h"

#include <filesystem>
#include <utility>

namespace dub4::hal {

Status RectifyingSource::open(const std::string& dir, RectifyingSource& out, const ImageDecoder* png) {
  RectifyingSource r;
  Status s = StereoLogReader::open(dir, r.log_, png);
  if (!s) return s;
  LogCalib lc;
  if (!(s = read_log_calib((std::filesystem::path(dir) / "calib.yml").string(), lc))) return s;
  r.raw_ = lc.raw;
  r.rect_.calib = r.log_.calib();  // for a raw log: already the rectified calibration
  if (r.raw_) {
    r.rig_ = lc.rig;
    // read_log_calib has rectified this rig already; failing now means calib.yml changed under us.
    const char* problem = compute_rectification(r.rig_, r.rect_);
    if (problem || r.rig_.width != r.log_.calib().width || r.rig_.height != r.log_.calib().height)
      return Status::error("%s/calib.yml: changed while opening the log", dir.c_str());
    r.rect_.calib = r.log_.calib();  // keeps the log's channel wavelengths and alpha
    build_rectify_maps(r.rig_, r.rect_, StereoSide::left, r.left_maps_);
    build_rectify_maps(r.rig_, r.rect_, StereoSide::right, r.right_maps_);
    const std::size_t size = std::size_t(r.rig_.width) * r.rig_.height * r.log_.channels();
    r.raw_left_.assign(size, 0);
    r.raw_right_.assign(size, 0);
  }
  out = std::move(r);
  return Status::success();
}

Status RectifyingSource::read_frame(int i, ImageU8 left, ImageU8 right) {
  if (!raw_) return log_.read_frame(i, left, right);
  const StereoCalib& c = rect_.calib;
  for (const ImageU8* image : {&left, &right})
    if (image->data == nullptr || image->width != c.width || image->height != c.height ||
        image->channels != log_.channels())
      return Status::error("%s: frame %d: buffer is %dx%dx%d, the rectified log is %dx%dx%d", log_.dir().c_str(), i,
                           image->width, image->height, image->channels, c.width, c.height, log_.channels());
  const int ch = log_.channels();
  const ImageU8 raw_left = make_view(raw_left_.data(), rig_.width, rig_.height, ch);
  const ImageU8 raw_right = make_view(raw_right_.data(), rig_.width, rig_.height, ch);
  Status s = log_.read_frame(i, raw_left, raw_right);
  if (!s) return s;
  remap_bilinear(as_const(raw_left), left_maps_.map_x.data(), left_maps_.map_y.data(), left);
  remap_bilinear(as_const(raw_right), right_maps_.map_x.data(), right_maps_.map_y.data(), right);
  return Status::success();
}

}  // namespace dub4::hal
