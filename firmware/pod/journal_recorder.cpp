#include "firmware/pod/journal_recorder.h"

#include "core/localise/point_cues.h"

namespace dub4::pod {

JournalRecorder::JournalRecorder(journal::PodJournal& journal, const mapstore::MapBundle& bundle, double min_length_m,
                                 int max_landmarks_per_node)
    : journal_(journal),
      bundle_(bundle),
      policy_(*this, min_length_m),
      scratch_(std::size_t(max_landmarks_per_node)),
      stretch_path_(std::size_t(journal.capacity().max_nodes_per_experience)) {}  // one edge into each kept node

journal::NodeRef JournalRecorder::ref(std::uint32_t node) const {
  const mapstore::bundle::NodeEntry& e = bundle_.entry(node);
  return {e.experience, e.sequence};
}

void JournalRecorder::frame(double time, const pipeline::FrameOutput& fo, const CueFrameView& f) {
  features_ = &f;
  const LocaliserOutput& out = fo.loc.out;
  policy_.frame(time, fo.motion, fo.motion_cov, fo.vo.new_node, out, fo.node_before, fo.T_before, fo.cov_before);
  if (!out.localised) return;
  const journal::NodeRef here = ref(out.node);
  if (have_last_ && here != last_) journal_.add_path_edge(last_, here, time);
  last_ = here;
  have_last_ = true;
}

void JournalRecorder::begin(std::uint32_t anchor, const Eigen::Isometry3d& T_anchor_first,
                            const Eigen::Matrix<double, 6, 6>& cov_anchor_first, double time) {
  // false: full, counted there
  recording_ = journal_.begin_experience(ref(anchor), T_anchor_first, cov_anchor_first, time, "");
  stretch_path_.clear();
  have_tail_ = have_last_;  // the path enters the stretch from the last localised map node
  tail_ = last_;
}

void JournalRecorder::add_node(double time, const Eigen::Isometry3d& T_prev_this, const Eigen::Matrix<double, 6, 6>& cov) {
  if (!recording_) return;
  const CueFrameView& f = *features_;
  scratch_.clear();
  for_each_node_landmark(f, [this](const MapLandmark& l) { return scratch_.push_back(l); });
  journal::NodeRef node;
  // A node dropped for capacity is not in the journal: the path goes on from the last kept one.
  if (!journal_.add_node(time, T_prev_this, cov, scratch_.data(), std::uint32_t(scratch_.size())) || !journal_.last_node(node))
    return;
  if (have_tail_) stretch_path_.push_back({tail_, node, time});
  tail_ = node;
  have_tail_ = true;
}

void JournalRecorder::end(bool resumed, std::uint32_t resume_node, const Eigen::Isometry3d& T_last_resume,
                          const Eigen::Matrix<double, 6, 6>& cov_last_resume, double length_m) {
  const bool taken = recording_ && journal_.end_experience(resumed, resumed ? ref(resume_node) : journal::NodeRef{},
                                                           T_last_resume, cov_last_resume);
  recording_ = false;
  if (!taken) return;  // every node dropped: the path goes from the last map node to the resume node
  ++handed_over_;
  metres_ += length_m;
  for (const journal::PathEdgeRecord& e : stretch_path_) journal_.add_path_edge(e.from, e.to, e.time);
  last_ = tail_;  // frame() adds the edge on to the resume node
  have_last_ = true;
}

void JournalRecorder::abandon() {
  if (recording_) journal_.abandon_experience();
  recording_ = false;
}

}  // namespace dub4::pod
