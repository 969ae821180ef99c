#pragma once
// `dub4-map merge`: brings a pod journal (written by firmware/journal, docs/JOURNAL.md) into the host
// map. Everything is checked before anything is written: the journal's format and integrity, its
// calibration against the map's, that the map is the one (or a later revision of the one) the pod
// drove on, every landmark BLOB, and that every map node the journal names exists. Then each journal
// experience becomes a host experience (one transaction each, with loop-closure edges for its anchor
// and resume links under the pod's covariances, and loop closures along it wherever its nodes match
// older ones: closure_finder, seeded at the anchor, covariances from the solver), the journal's path
// edges one new path (edges naming the journal's own nodes
// name the host nodes this merge made of them), and map_meta records the journal's uuid,
// so a second merge of it is refused. A merge cut short (crash, full disk) can be run again: it skips
// the experiences and path it had already committed.
#include <cstdint>
#include <string>

#include "core/camera/stereo_calib.h"
#include "mapstore/closure_finder.h"
#include "mapstore/map_db.h"

namespace dub4::mapstore {

// The journal format, shared by its writer (firmware/journal) and this reader. Version 3: anchor and
// resume links carry the pod's covariance, and journal_meta may hold the pod's calibration; version 2
// (path edges name map or journal nodes) and 1 (map nodes only) are still read.
inline constexpr const char* kJournalFormat = "dub4-journal";
inline constexpr int kJournalSchemaVersion = 3;
inline constexpr int kJournalOldestSchemaVersion = 1;

// The covariance of a link whose journal did not record one (versions 1 and 2): conservative, so an
// old link never outweighs the edges around it. Translation sigma 0.25 m per axis, rotation 1 degree
// per axis, in the solver's Delta coordinates (translation, rotation); the 1e-4 I those versions were
// merged with claimed 1 cm and 0.6 degrees, tighter than the localiser's fix at a failure.
Eigen::Matrix<double, 6, 6> unrecorded_link_covariance();

enum class MergeError : std::uint8_t {
  None,
  NotAJournal,          // not SQLite, or SQLite without the journal's tables and format
  Version,              // a journal schema this build does not know
  Corrupt,              // SQLite integrity, a bad landmark BLOB or transform, a broken node chain
  CalibrationMismatch,  // recorded with another camera than the map's (or the map has none)
  MapMismatch,          // recorded against another map: a newer revision, or a node the map lacks
  AlreadyMerged,
  Write,                // the host map refused a write
};
const char* merge_error_name(MergeError e);

struct MergeReport {
  MergeError error = MergeError::None;
  std::string message;  // what is wrong, naming the file
  std::string uuid, pod_id;
  std::uint64_t map_revision = 0;  // of the map the pod drove on
  int experiences = 0, nodes = 0, path_edges = 0;  // path_edges: written to the host path
  // Loop-closure edges written: anchor and resume links plus closures_along (new nodes matched to
  // older ones; at most one per node), found in closure_attempts node matches.
  int loop_closures = 0, closures_along = 0, closure_attempts = 0;
  bool closures_searched = false;  // false: no camera for the journal (closures_note says why) or not asked
  std::string closures_note;
  // Path edges naming a journal experience the journal lacks (its write failed, e.g. disk full): not
  // merged. A run of them from written node A to written node B is bridged by one edge A -> B, as
  // the pod records a stretch it abandons.
  int path_edges_skipped = 0, path_bridges = 0;
  long long landmarks = 0;
  int already_present = 0;  // experiences an interrupted merge of this journal had committed
  std::int64_t path = 0;    // host path id; 0 when the journal recorded no path edges
  bool ok() const { return error == MergeError::None; }
};

// The map_meta key that records a merged journal; its value says when and what was merged.
std::string merged_journal_key(const std::string& uuid);

struct MergeOptions {
  bool find_closures = true;
  // The camera, for a journal that does not record its own (schema 1 and 2, or a pod that gave only
  // its calib_hash); must hash to the journal's calib_hash. A journal's own calibration wins.
  const StereoCalib* calibration = nullptr;
  ClosureConfig closure;  // the builder's defaults
};

MergeReport merge_journal(MapDb& host, const std::string& journal_path, const MergeOptions& options = {});

}  // namespace dub4::mapstore
