#pragma once
// The experience policy (core/localise/experience_policy) on the pod, streaming into the pod journal;
// plus path memory (thesis §5.3): the outing's path through the map nodes it localised against and
// the new nodes it laid down, in time order: ... -> last localised map node -> first new node -> ...
// -> last new node -> resume map node -> ... (as dub4-eval records it, tools/eval/localise_log).
// Allocation-free: the journal owns its buffers, the stretch's path edges wait in one sized at init.
#include "core/localise/experience_policy.h"
#include "core/vo/visual_odometry.h"
#include "firmware/journal/pod_journal.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "mapstore/map_bundle.h"

namespace dub4::pod {

class JournalRecorder final : public ExperienceSink {
 public:
  JournalRecorder(journal::PodJournal& journal, const mapstore::MapBundle& bundle, double min_length_m,
                  int max_landmarks_per_node);

  // One frame of the pipeline (firmware/pipeline): its motion, VO's node decision, the localiser's
  // output and its prior before the attempts; features: the frame's (pipeline.features()).
  void frame(double time, const pipeline::FrameOutput& f, const CueFrameView& features);
  void finish() { policy_.finish(); }
  // Experiences the journal took at their end, and their length (the motion's metres).
  int experiences_handed_over() const { return handed_over_; }
  double metres_handed_over() const { return metres_; }

 private:
  void begin(std::uint32_t anchor, const Eigen::Isometry3d& T_anchor_first, const Eigen::Matrix<double, 6, 6>& cov_anchor_first,
             double time) override;
  void add_node(double time, const Eigen::Isometry3d& T_prev_this, const Eigen::Matrix<double, 6, 6>& cov) override;
  void end(bool resumed, std::uint32_t resume_node, const Eigen::Isometry3d& T_last_resume,
           const Eigen::Matrix<double, 6, 6>& cov_last_resume, double length_m) override;
  void abandon() override;
  journal::NodeRef ref(std::uint32_t node) const;

  journal::PodJournal& journal_;
  const mapstore::MapBundle& bundle_;
  ExperiencePolicy policy_;
  BoundedVector<MapLandmark> scratch_;
  const CueFrameView* features_ = nullptr;
  bool recording_ = false;  // the journal took begin()
  // Where the path is: a map node, or the last new node of a stretch the journal took.
  bool have_last_ = false;
  journal::NodeRef last_;
  // The stretch being recorded: its path edges are queued only once it is ended, so an abandoned or
  // dropped stretch never reaches path memory; tail_ is the node its next edge leaves from.
  BoundedVector<journal::PathEdgeRecord> stretch_path_;
  bool have_tail_ = false;
  journal::NodeRef tail_;
  int handed_over_ = 0;
  double metres_ = 0;
};

}  // namespace dub4::pod
