#include "firmware/pipeline/frame_pipeline.h"

#include "core/geometry/euler.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dub4::pipeline {

class FramePipeline::BundleLandmarks final : public NodeLandmarkSource {
 public:
  explicit BundleLandmarks(const mapstore::MapBundle& b) : b_(b) {}
  bool landmarks(std::uint32_t node, const MapLandmark*& out, std::uint32_t& count) const override {
    const mapstore::CachedNode* c = b_.node(node);
    if (!c) return false;
    out = c->landmarks;
    count = c->count;
    return true;
  }
  bool patches(std::uint32_t node, const PatchLandmark*& bank, std::uint32_t& count,
               Eigen::Isometry3d& T_node_place) const override {
    const mapstore::CachedNode* c = b_.node(node);  // patches: its place's bank, when cached
    if (!c || !c->patches || c->patch_count == 0) return false;
    bank = c->patches;
    count = c->patch_count;
    T_node_place.matrix().topRows<3>() = c->T_node_place.cast<double>();
    T_node_place.matrix().row(3) << 0, 0, 0, 1;
    return true;
  }

 private:
  const mapstore::MapBundle& b_;
};

LocaliserConfig FramePipeline::fitted(LocaliserConfig c, const runtime::PoolConfig& pool, std::uint32_t max_nodes) {
  c.max_workers = std::max<std::uint32_t>(c.max_workers, std::uint32_t(pool.threads));
  c.max_attempts = std::max<std::uint32_t>(c.max_attempts, std::uint32_t(pool.threads * pool.max_rounds));
  c.max_nodes = std::max<std::uint32_t>(c.max_nodes, max_nodes);
  return c;
}

FramePipeline::FramePipeline(const StereoCalib& calib, const PipelineConfig& cfg)
    : cfg_(cfg), calib_(calib), vo_(calib, cfg.vo), cues_(calib, cfg.cues, cfg.camera_channels), bundle_(cfg.bundle) {
  source_ = std::make_unique<BundleLandmarks>(bundle_);
  const bool want_invariant = (cfg.cues.enabled[int(FeatureType::BriefInvariant)] && cfg.cues.capacity[int(FeatureType::BriefInvariant)] > 0) ||
                              (cfg.cues.enabled[int(FeatureType::SurfInvariant)] && cfg.cues.capacity[int(FeatureType::SurfInvariant)] > 0);
  if (want_invariant && !cues_.invariant_available())
    std::fprintf(stderr, "dub4: %s camera: the invariant cues (brief-inv, surf-inv) are off\n",
                 cfg.camera_channels == 3 ? "no invariance alpha in the calibration of this" : "monochrome");
  if (cfg.patches.enabled) {
    acf_ = std::make_unique<AcfExtractor>(calib.width, calib.height, cfg.patches.acf);
    acf_buf_.resize(AcfExtractor::output_bytes(calib.width, calib.height));
  }
  invariant_on_thread_ = cues_.active(FeatureType::BriefInvariant) || cues_.active(FeatureType::SurfInvariant);
  if (cfg.cue_thread && (invariant_on_thread_ || acf_))
    cue_thread_ = std::thread([this] { cue_thread_main(); });
}

void FramePipeline::compute_acf(ConstImageU8 left) {
  acf_view_ = patches_on_ ? acf_->compute(left, rgb_channel_order(calib_), acf_buf_.data()) : AcfView{};
}

FramePipeline::~FramePipeline() {
  if (cue_thread_.joinable()) {
    quit_.store(true);
    go_.release();
    cue_thread_.join();
  }
}

void FramePipeline::cue_thread_main() {
  for (;;) {
    go_.acquire();
    if (quit_.load()) return;
    if (invariant_on_thread_) cues_.extract_invariant(job_left_, job_right_);
    compute_acf(job_left_);
    done_.release();
  }
}

mapstore::BundleStatus FramePipeline::open_map(const char* path) {
  mapstore::BundleStatus st = bundle_.open(path, calib_hash(calib_));
  if (!st) return st;
  // Path memory and recent attempts index nodes directly: their capacity follows the map (init time).
  loc_ = std::make_unique<Localiser>(left_camera(calib_), calib_.width, calib_.height,
                                     fitted(cfg_.localiser, cfg_.pool, bundle_.header().node_count));
  loc_->set_map(bundle_.graph(), source_.get());
  VocabularyView vocabulary;
  PlaceIndexView places;
  if (bundle_.place_recognition(vocabulary, places)) loc_->set_place_recognition(vocabulary, places);
  path_scratch_.clear();
  path_scratch_.reserve(bundle_.path_edge_count());  // no allocation inside the guard
  if (!bundle_.guarded([&] {  // the path memory is mapped (MapBundle::guarded)
        for (std::uint32_t k = 0; k < bundle_.path_edge_count(); ++k)
          path_scratch_.push_back({bundle_.path_edges()[k].path, bundle_.path_edges()[k].src, bundle_.path_edges()[k].dst});
      }))
    return bundle_.damage();
  if (!loc_->path_memory().load(path_scratch_.data(), path_scratch_.size())) {
    st.error = mapstore::BundleError::Capacity;
    std::snprintf(st.message, sizeof st.message, "%s: path memory exceeds the localiser's capacity", path);
    return st;
  }
  runner_ = std::make_unique<runtime::LocalisationRunner>(*loc_, cfg_.pool);
  patches_on_ = acf_ && bundle_.header().patch_count > 0;
  return st;
}

bool FramePipeline::start(std::int64_t node) {
  if (!loc_ || node >= std::int64_t(bundle_.header().node_count)) return false;
  if (node >= 0 || !loc_->has_place_recognition())
    loc_->seed(std::uint32_t(std::max<std::int64_t>(node, 0)), Eigen::Isometry3d::Identity());
  else
    loc_->unseed();
  return true;
}

// The motion the localiser carries its prior with. VO's when it worked; when it failed (or the frame
// could not be read: VoStatus::BadInput), coast on a constant-velocity model (the last good motion)
// whose uncertainty grows with every such frame.
void FramePipeline::carry_motion() {
  out_.constant_velocity = false;
  blind_frames_ = out_.vo.status == VoStatus::Ok || out_.vo.status == VoStatus::FirstFrame ? 0 : blind_frames_ + 1;
  if (out_.vo.status == VoStatus::Ok) {
    out_.motion = out_.vo.T_k_km1;
    out_.motion_cov = out_.vo.covariance;
    last_motion_ = out_.motion;
    have_motion_ = true;
  } else if (have_motion_ && out_.vo.status != VoStatus::FirstFrame) {
    out_.motion = last_motion_;
    out_.constant_velocity = true;
    const double st = cfg_.coast_sigma_m + cfg_.coast_sigma_fraction * last_motion_.translation().norm();
    const double sr = cfg_.coast_sigma_deg * M_PI / 180 +
                      cfg_.coast_sigma_fraction * Eigen::AngleAxisd(last_motion_.linear()).angle();
    out_.motion_cov.setZero();
    out_.motion_cov.diagonal() << st * st, st * st, st * st, sr * sr, sr * sr, sr * sr;
  } else {
    out_.motion.setIdentity();  // the first frame (or after a restart): nothing has moved yet
    out_.motion_cov.setZero();
  }
}

void FramePipeline::lose_when_blind(const runtime::FrameClock& clock) {
  const double rate = clock.period_s() > 0 ? 1.0 / clock.period_s() : 16.0;
  if (cfg_.lost_after_blind_s > 0 && blind_frames_ >= int(std::ceil(cfg_.lost_after_blind_s * rate)) && loc_->has_prior() &&
      loc_->has_place_recognition())
    loc_->lose();  // without place recognition the guess is all there is: keep coasting on it
}

const FrameOutput& FramePipeline::coast(std::uint64_t frame_index, const runtime::FrameClock& clock) {
  out_.vo = VoResult{};
  out_.vo.status = VoStatus::BadInput;  // no image: VO did not run, the frame starts no map node
  have_features_ = false;
  carry_motion();
  vo_.skip(out_.motion);  // the next frame is matched across the gap, relative to where the guess put this one
  out_.map_fault = false;
  out_.loc = runtime::FrameLocalisation{};
  if (!loc_) return out_;
  if (bundle_.damaged()) {
    map_lost();
    return out_;
  }
  out_.node_before = loc_->current_node();
  out_.T_before = loc_->T_node_robot() * out_.motion.inverse();
  out_.cov_before = propagate_pose_covariance(loc_->covariance(), out_.motion, out_.motion_cov);
  lose_when_blind(clock);
  // The graph search reads the mapped bundle: guarded (MapBundle::guarded), as in process().
  if (!bundle_.guarded([&] { out_.loc = runner_->coast(out_.motion, out_.motion_cov, frame_index); })) map_lost();
  return out_;
}

void FramePipeline::map_lost() {
  out_.map_fault = true;
  out_.loc = runtime::FrameLocalisation{};
  map_problem_ = bundle_.damage();
}

const FrameOutput& FramePipeline::process(ConstImageU8 left, ConstImageU8 right, std::uint64_t frame_index,
                                          const runtime::FrameClock& clock, runtime::Clock::time_point t_in) {
  const bool parallel = cue_thread_.joinable();
  if (parallel) {  // the invariant cues need only the pair: they run while VO does
    job_left_ = left;
    job_right_ = right;
    go_.release();
  }
  out_.vo = vo_.process(left, right, frame_index);
  have_features_ = true;
  carry_motion();
  out_.map_fault = false;
  if (parallel) {
    if (!invariant_on_thread_) cues_.extract_invariant(left, right);  // inactive cues: nothing to do
    cues_.extract_gray(left, right, vo_.last_frame());
    done_.acquire();
    cues_.combine();
  } else {
    cues_.extract(left, right, vo_.last_frame());
    compute_acf(left);
  }
  if (!loc_) return out_;
  if (bundle_.damaged()) {
    map_lost();
    return out_;
  }
  const CueFrameView f = cues_.view();
  int extra_cues = 0;
  for (int t = 1; t < kPointCueCount; ++t) extra_cues += cues_.active(FeatureType(t)) ? 1 : 0;
  out_.node_before = loc_->current_node();
  out_.T_before = loc_->T_node_robot() * out_.motion.inverse();
  out_.cov_before = propagate_pose_covariance(loc_->covariance(), out_.motion, out_.motion_cov);  // as begin_frame will
  auto note = [&](const mapstore::BundleStatus& st) {
    // A region larger than the cache is not a fault: the nearest nodes are loaded.
    if (!st && st.error != mapstore::BundleError::Capacity) {
      out_.map_fault = true;
      map_problem_ = st;
    }
  };
  lose_when_blind(clock);
  // Everything that reads the mapped bundle (place recognition's vocabulary and index, the prefetch's
  // node table, the localiser's graph search) runs guarded: if the file shrinks under the pod, the
  // SIGBUS ends this frame's map work and the bundle is damaged (MapBundle::guarded); the attempts on
  // the workers read only the cache. prefetch() finds most shrinks first, by the file's size.
  const bool read = bundle_.guarded([&] {
    // Place recognition first (no pose yet, or lost): the places it recognises are loaded with the region.
    const int n_places = loc_->recognise(f.live, f.count);
    if (loc_->has_prior())
      note(bundle_.prefetch(out_.node_before, out_.T_before.inverse(), cfg_.localiser.search_radius_m + cfg_.prefetch_margin_m));
    for (int k = 0; k < n_places; ++k)  // each place alone: a region of radius 0
      note(bundle_.prefetch(loc_->place_candidates()[k], Eigen::Isometry3d::Identity(), 0.0));
    if (bundle_.damaged()) return;
    loc_->set_live_acf(acf_view_);
    out_.loc = runner_->process(out_.motion, out_.motion_cov, f.live, f.count, frame_index,
                                clock.localisation(t_in, out_.vo.features, extra_cues,
                                                   f.count - cues_.count(FeatureType::BriefGray), patches_on_,
                                                   loc_->last_query_descriptors()),
                                clock);
  });
  if (!read || bundle_.damaged()) map_lost();
  return out_;
}

}  // namespace dub4::pipeline
