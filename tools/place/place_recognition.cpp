#include "tools/place/place_recognition.h"

#include <cmath>
#include <limits>
#include <memory>

#include "core/features/surf.h"
#include "core/image/grayscale.h"
#include "core/localise/point_cues.h"

namespace dub4::place {

using hal::Status;

Status describe_sequence(const ImageSequence& seq, const VocabularyView& vocab, std::vector<ImageWords>& out,
                         const std::function<void(int, int)>& progress) {
  const SurfConfig cfg = surf_cue_config(PointCueConfig{}, FeatureType::SurfGray);
  std::unique_ptr<SurfExtractor> surf;  // rebuilt when the image size changes
  std::vector<SurfKeypoint> kps(std::size_t(cfg.max_keypoints));
  std::vector<SurfDescriptor> desc(kps.size());
  std::vector<std::uint32_t> words(kps.size());
  OwnedImage image, gray;
  out.assign(std::size_t(seq.size()), ImageWords{});
  for (int i = 0; i < seq.size(); ++i) {
    if (Status st = seq.read(i, image); !st) return st;
    if (gray.width != image.width || gray.height != image.height) gray.resize(image.width, image.height, 1);
    if (!to_gray(as_const(image.view()), gray.view()))
      return Status::error("%s: cannot convert %d channels to gray", seq.name(i).c_str(), image.channels);
    if (!surf || surf->width() != gray.width || surf->height() != gray.height)
      surf = std::make_unique<SurfExtractor>(gray.width, gray.height, cfg);
    const int n = surf->extract(as_const(gray.view()), kps.data(), desc.data(), int(kps.size()));
    if (n < 0)
      return Status::error("%s: SURF refuses the %dx%d image: %s", seq.name(i).c_str(), gray.width, gray.height,
                           surf->error() ? surf->error() : "unknown error");
    ImageWords& w = out[std::size_t(i)];
    w.keypoints = n;
    const int m = quantise_words(vocab, desc.data(), n, words.data());
    w.words.assign(words.begin(), words.begin() + m);
    if (progress) progress(i + 1, seq.size());
  }
  return Status::success();
}

Status match_queries(const PlaceIndex& index, const FabMapConfig& cfg, const std::vector<ImageWords>& queries,
                     std::vector<QueryMatch>& out) {
  const PlaceIndexView view = index.view();
  out.assign(queries.size(), QueryMatch{});
  if (const char* why = check_fabmap_config(cfg)) return Status::error("%s", why);
  if (view.place_count == 0) return Status::success();
  std::uint32_t most_words = 1;
  for (const ImageWords& q : queries) most_words = std::max(most_words, std::uint32_t(q.words.size()));
  FabMapQuery fabmap(view.place_count, view.word_count, most_words);
  std::vector<PlaceCandidate> cand(view.place_count);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const ImageWords& q = queries[i];
    double p_new = 0;
    const int n = fabmap.query(view, cfg, q.words.data(), int(q.words.size()), cand.data(), int(cand.size()), &p_new);
    if (n < 0)
      return Status::error("query %zu: FabMapQuery refused the index of %u places and %u words", i, view.place_count,
                           view.word_count);
    if (n == 0) continue;
    QueryMatch& m = out[i];
    m.best = int(cand[0].place);
    m.probability = cand[0].probability;
    // 1 - p_best relative to p_best: every other place (equal priors, so the ratio of posteriors is the
    // ratio of likelihoods) and the new place (from the posteriors; one that underflowed adds nothing).
    double rest = 0;
    for (int j = 1; j < n; ++j) rest += std::exp(cand[std::size_t(j)].log_likelihood - cand[0].log_likelihood);
    if (p_new > 0) {
      if (!(m.probability > 0)) {  // the new place explains the query beyond double's range
        m.score = -std::numeric_limits<double>::max();
        continue;
      }
      rest += p_new / m.probability;
    }
    m.score = rest > 0 ? -std::log(rest) : std::numeric_limits<double>::max();
  }
  return Status::success();
}

}  // namespace dub4::place
