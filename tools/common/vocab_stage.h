#pragma once
// Training the place-recognition vocabulary on host maps (`dub4-map vocab`, docs/PLACE_RECOGNITION.md),
// and giving a map its vocabulary (`dub4-map build --vocab`). The vocabulary is hierarchical k-means
// over the SURF descriptors (both SURF cues) of every node's landmarks; the Chow–Liu tree is learnt
// from the nodes' word bags under that vocabulary (each node one bag: the words of its SURF landmarks).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/place/chow_liu.h"
#include "core/place/vocabulary.h"
#include "mapstore/map_db.h"
#include "mapstore/vocabulary_file.h"

namespace dub4::host {

// The vocabulary the repository ships (mapstore/data/, trained on a world the test maps do not use):
// the default of `dub4-map build --vocab` and of the tools that need one.
std::string shipped_vocabulary_path();

struct VocabTrainConfig {
  VocabularyParams vocabulary;  // branching 10, depth 4: up to 10 000 words
  ChowLiuParams tree;
  // k-means trains on at most this many descriptors, evenly strided over all of them (0: all); the
  // Chow–Liu bags always use every descriptor.
  std::size_t max_descriptors = 0;
  std::string note;  // added to the provenance (e.g. how the training logs were rendered)
};

struct VocabTrainSummary {
  std::size_t maps = 0, experiences = 0, nodes = 0;
  std::size_t descriptors = 0, trained_on = 0;  // SURF descriptors read, and those k-means saw
  std::uint32_t words = 0, vocabulary_nodes = 0;
  std::uint64_t bag_words = 0;  // words over all bags
  double read_seconds = 0, kmeans_seconds = 0, bags_seconds = 0, tree_seconds = 0;
};

// stage: "read", "k-means", "bags", "chow-liu"; done/total in that stage's units (maps, -, nodes, -),
// total 0 when it has no count.
using VocabProgress = std::function<void(const char* stage, long done, long total)>;

// Trains on the maps (opened read-write: an older schema is migrated). Deterministic for the same maps
// in the same order and config.
mapstore::Result train_place_vocabulary(const std::vector<std::string>& maps, const VocabTrainConfig& config,
                                        mapstore::PlaceVocabulary& out, VocabTrainSummary& summary,
                                        const VocabProgress& progress = {});

// The same with the tools' progress reporters on stderr.
mapstore::Result train_place_vocabulary_with_progress(const std::vector<std::string>& maps, const VocabTrainConfig& config,
                                                      mapstore::PlaceVocabulary& out, VocabTrainSummary& summary);

// Gives the map the vocabulary in `path` when it has none; replaces a different one it has only when
// `replace` (a --vocab named on the command line). what: what was done, "" when nothing changed.
mapstore::Result give_map_vocabulary(mapstore::MapDb& db, const std::string& path, bool replace, std::string& what);

}  // namespace dub4::host
