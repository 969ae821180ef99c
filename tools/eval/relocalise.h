#pragma once
// Place recognition as the pod uses it (issue 13): the pod started with no seed at random frames of
// held-out logs (the kidnapped start), and, after a first fix, the camera covered for a while so the
// pod is lost, then uncovered (the forced loss). Each trial runs the pod's frame pipeline from its
// start frame on the virtual clock, exactly as localise_log does; ground truth only scores the fixes:
// a fix is correct when its pose, carried to the world through its node's own ground truth, is within
// `wrong_place_m` of the truth, else it is a wrong-place fix.
#include <cstdint>
#include <string>
#include <vector>

#include "mapstore/map_db.h"
#include "tools/eval/localise_log.h"

namespace dub4::eval {

struct RelocaliseSettings {
  int trials = 100;          // kidnapped starts, spread over the logs round robin
  int cover_trials = 50;     // of those, the first ones with room left in their log also get a forced loss
  std::uint64_t seed = 1;    // start frames
  double window_s = 5;       // a fix must come within this long (after the start, after the uncovering)
  double track_s = 2;        // tracking between the first fix and the covering
  double cover_s = 10;       // the camera covered (black frames)
  double wrong_place_m = 5;  // a fix further than this from the truth is a wrong-place fix
  EvalSettings eval;         // the pod's configuration, N_p, N_r, cues
};

struct RelocaliseTrial {
  std::string log;
  int start_frame = 0;
  bool fixed = false;              // a first fix within the window
  double time_to_fix_s = 0;        // from the start frame to the first fix
  double fix_error_m = 0;          // that fix's distance from the truth
  bool wrong_place = false;
  bool covered = false;            // a forced loss was run
  bool recovered = false;          // ... and a correct fix came within the window after uncovering
  double time_to_recover_s = 0;
  double recover_error_m = 0;
  bool recover_wrong_place = false;
  bool lost_under_cover = false;   // the localiser was LOST when the cover came off
};

struct RelocaliseSummary {
  int trials = 0, fixed_correct = 0, wrong_place = 0;
  double fraction_correct = 0, median_time_to_fix_s = 0;  // median over the correct first fixes
  int cover_trials = 0, recovered = 0, recover_wrong_place = 0, lost_under_cover = 0;
  double fraction_recovered = 0, median_time_to_recover_s = 0;
};

mapstore::Result relocalise_logs(mapstore::MapDb& db, const std::string& bundle_path, const std::vector<std::string>& logs,
                                 const RelocaliseSettings& settings, std::vector<RelocaliseTrial>& trials,
                                 RelocaliseSummary& summary);

std::string relocalise_json(const std::vector<RelocaliseTrial>& trials, const RelocaliseSummary& summary);

}  // namespace dub4::eval
