#pragma once
// dub4-place eval's results as text, JSON (--json) and a self-contained HTML page (--html) with both
// precision-recall curves as inline SVG, drawn with the dub4-eval report's plot helpers
// (tools/eval/report_svg.h). Presentation only: the evaluation fills PlaceReport.
#include <string>
#include <vector>

#include "tools/place/precision_recall.h"

namespace dub4::place {

struct SequenceInfo {
  std::string dir;
  bool log = false;      // a stereo log sampled by distance, not an image folder
  double spacing_m = 0;  // log only
  int images = 0;
  double mean_keypoints = 0, mean_words = 0;
};

struct ModelResult {
  std::string key;    // "fabmap" or "baseline": the JSON object's name
  std::string label;  // "FAB-MAP (Chow-Liu tree)", "naive Bayes"
  std::vector<QueryMatch> matches;
  PrCurve curve;
};

struct PlaceReport {
  SequenceInfo ref, query;
  int tolerance = 0;
  std::string vocabulary;  // the file
  int vocabulary_words = 0;
  double p_detect = 0, p_false = 0, p_new_place = 0;
  std::vector<ModelResult> models;
};

std::string place_json(const PlaceReport& r);  // one object, keys in a fixed order, one line per model part
std::string place_text(const PlaceReport& r);  // the figures, for a terminal
std::string place_html(const PlaceReport& r);

}  // namespace dub4::place
