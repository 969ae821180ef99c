#pragma once
// What dub4-place eval runs: every image of a sequence described as the pod's SURF-gray cue sees it
// (grayscale, core/image/grayscale; SurfExtractor with surf_cue_config(PointCueConfig{}, SurfGray))
// and quantised to the vocabulary's words; the reference images become places (one image, one place)
// in a FAB-MAP index over the vocabulary's Chow-Liu tree; each query image is scored against them by
// FabMapQuery, under FAB-MAP's tree model or the naive-Bayes baseline.
#include <cstdint>
#include <functional>
#include <vector>

#include "core/place/chow_liu.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"
#include "hal/log/status.h"
#include "tools/place/image_sequence.h"
#include "tools/place/precision_recall.h"

namespace dub4::place {

// One image's description.
struct ImageWords {
  int keypoints = 0;                 // SURF keypoints extracted
  std::vector<std::uint32_t> words;  // their words, sorted and unique
};

// Describes every image of `seq` in order. progress(done, total) after each image (may be empty).
// Errors (an unreadable image, a size SURF refuses) name the image.
hal::Status describe_sequence(const ImageSequence& seq, const VocabularyView& vocab, std::vector<ImageWords>& out,
                              const std::function<void(int, int)>& progress = {});

// Each query's best place under cfg (cfg.model selects FAB-MAP or naive Bayes), its posterior and the
// score precision_recall sweeps: the posterior on the logit scale, log(p_best / (1 - p_best)), where
// 1 - p_best is the posterior of every other place and of the new place, summed from their
// log-likelihoods relative to the best (so a confident query scores, say, 300 rather than p = 1.0).
// An index with no places leaves every best at -1. Fails (naming the query) only when FabMapQuery
// refuses the index or cfg (check_fabmap_config), never on a query's content.
hal::Status match_queries(const PlaceIndex& index, const FabMapConfig& cfg, const std::vector<ImageWords>& queries,
                          std::vector<QueryMatch>& out);

}  // namespace dub4::place
