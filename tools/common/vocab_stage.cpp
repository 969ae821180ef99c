#include "tools/common/vocab_stage.h"

#include <chrono>
#include <cstring>
#include <memory>

#include "firmware/config/cli_flags.h"
#include "tools/common/progress.h"

#ifndef DUB4_SHIPPED_VOCABULARY
#error "DUB4_SHIPPED_VOCABULARY (the shipped vocabulary's path) is set by tools/common/CMakeLists.txt"
#endif

namespace dub4::host {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

bool same_vocabulary(const mapstore::PlaceVocabulary& a, const mapstore::PlaceVocabulary& b) {
  return a.vocabulary.word_count == b.vocabulary.word_count && a.vocabulary.nodes.size() == b.vocabulary.nodes.size() &&
         a.tree.size() == b.tree.size() && a.provenance == b.provenance &&
         std::memcmp(a.vocabulary.nodes.data(), b.vocabulary.nodes.data(), a.vocabulary.nodes.size() * sizeof(VocabNode)) == 0 &&
         std::memcmp(a.tree.data(), b.tree.data(), a.tree.size() * sizeof(ChowLiuNode)) == 0;
}

}  // namespace

std::string shipped_vocabulary_path() { return DUB4_SHIPPED_VOCABULARY; }

mapstore::Result train_place_vocabulary(const std::vector<std::string>& maps, const VocabTrainConfig& config,
                                        mapstore::PlaceVocabulary& out, VocabTrainSummary& sum,
                                        const VocabProgress& progress) {
  out = mapstore::PlaceVocabulary{};
  sum = VocabTrainSummary{};
  const auto report = [&](const char* stage, long done, long total) {
    if (progress) progress(stage, done, total);
  };
  if (maps.empty()) return mapstore::Result::error("no maps to train on");
  const VocabularyParams& vp = config.vocabulary;
  if (vp.branching < 2 || vp.depth < 1 || vp.iterations < 1 || vp.min_cluster < 1)
    return mapstore::Result::error("vocabulary parameters out of range (branching >= 2, depth >= 1, iterations >= 1)");

  // Every node's SURF descriptors, node after node, map after map (the bags are ranges of them).
  auto t = std::chrono::steady_clock::now();
  std::vector<SurfDescriptor> descriptors;
  std::vector<std::size_t> node_begin{0};
  std::string sources;
  std::vector<mapstore::StoredLandmark> lms;
  for (std::size_t m = 0; m < maps.size(); ++m) {
    report("read", long(m), long(maps.size()));
    mapstore::MapDb db;
    std::vector<mapstore::NodeInfo> nodes;
    std::vector<mapstore::ExperienceInfo> exps;
    if (auto r = db.open_read_only(maps[m]); !r) return r;  // training reads the maps, never changes them
    if (auto r = db.nodes(nodes); !r) return r;
    if (auto r = db.experiences(exps); !r) return r;
    for (const mapstore::NodeInfo& n : nodes) {
      if (auto r = db.landmarks(n.id, lms); !r) return r;
      for (const mapstore::StoredLandmark& l : lms)
        if (is_surf(l.type)) descriptors.push_back(l.descriptor.surf);
      node_begin.push_back(descriptors.size());
    }
    sources += "\n  " + maps[m] + ": " + std::to_string(nodes.size()) + " nodes;";
    for (const mapstore::ExperienceInfo& e : exps)
      sources += " " + e.source + " [" + e.conditions + (e.cues.empty() ? "" : ", cues " + e.cues) + "];";
    sum.nodes += nodes.size();
    sum.experiences += exps.size();
  }
  report("read", long(maps.size()), long(maps.size()));
  sum.maps = maps.size();
  sum.descriptors = descriptors.size();
  sum.read_seconds = seconds_since(t);
  const std::size_t needed = std::size_t(vp.branching) * std::size_t(vp.min_cluster);
  if (descriptors.size() < needed)
    return mapstore::Result::error("the maps hold " + std::to_string(descriptors.size()) +
                                   " SURF landmarks, too few to train on (built without the SURF cues? "
                                   "`dub4-map build --cues surf-gray,surf-inv`)");

  // k-means, on an even stride of the descriptors when there are more than max_descriptors.
  t = std::chrono::steady_clock::now();
  report("k-means", 0, 0);
  std::vector<SurfDescriptor> subset;
  const SurfDescriptor* train = descriptors.data();
  sum.trained_on = descriptors.size();
  if (config.max_descriptors > 0 && descriptors.size() > config.max_descriptors) {
    subset.reserve(config.max_descriptors);
    for (std::size_t i = 0; i < config.max_descriptors; ++i)
      subset.push_back(descriptors[std::size_t((unsigned __int128)i * descriptors.size() / config.max_descriptors)]);
    train = subset.data();
    sum.trained_on = subset.size();
  }
  out.vocabulary = train_vocabulary(train, sum.trained_on, vp);
  subset = {};
  sum.kmeans_seconds = seconds_since(t);
  if (const char* why = check_vocabulary(out.view()))
    return mapstore::Result::error(std::string("the trained vocabulary is malformed: ") + why);
  sum.words = out.vocabulary.word_count;
  sum.vocabulary_nodes = std::uint32_t(out.vocabulary.nodes.size());

  // One bag per node, then the tree.
  t = std::chrono::steady_clock::now();
  std::vector<std::vector<std::uint32_t>> bags(sum.nodes);
  std::vector<std::uint32_t> words;
  for (std::size_t n = 0; n < sum.nodes; ++n) {
    if (n % 256 == 0) report("bags", long(n), long(sum.nodes));
    const std::size_t a = node_begin[n], b = node_begin[n + 1];
    words.resize(b - a);
    words.resize(std::size_t(quantise_words(out.view(), descriptors.data() + a, int(b - a), words.data())));
    bags[n] = words;
    sum.bag_words += words.size();
  }
  report("bags", long(sum.nodes), long(sum.nodes));
  descriptors = {};
  sum.bags_seconds = seconds_since(t);
  t = std::chrono::steady_clock::now();
  report("chow-liu", 0, 0);
  out.tree = learn_chow_liu(bags, out.vocabulary.word_count, config.tree);
  sum.tree_seconds = seconds_since(t);
  if (const char* why = check_chow_liu(out.tree.data(), out.vocabulary.word_count))
    return mapstore::Result::error(std::string("the learnt Chow-Liu tree is malformed: ") + why);

  out.provenance = "dub4-map vocab: hierarchical k-means, branching " + std::to_string(vp.branching) + ", depth " +
                   std::to_string(vp.depth) + ", " + std::to_string(vp.iterations) + " iterations, min cluster " +
                   std::to_string(vp.min_cluster) + ", seed " + std::to_string(vp.seed) + ", on " +
                   std::to_string(sum.trained_on) + " of " + std::to_string(sum.descriptors) +
                   " SURF descriptors (surf-gray and surf-inv landmarks): " + std::to_string(sum.words) +
                   " words; Chow-Liu tree over " + std::to_string(sum.nodes) + " node bags (smoothing " +
                   cli::format_number(config.tree.smoothing) + "). Maps (" + std::to_string(sum.maps) + "):" + sources;
  if (!config.note.empty()) out.provenance += "\nNote: " + config.note;
  if (out.provenance.size() > mapstore::kMaxProvenanceBytes) out.provenance.resize(mapstore::kMaxProvenanceBytes);
  return {};
}

mapstore::Result train_place_vocabulary_with_progress(const std::vector<std::string>& maps, const VocabTrainConfig& config,
                                                      mapstore::PlaceVocabulary& out, VocabTrainSummary& summary) {
  std::unique_ptr<ProgressReporter> bar;
  std::unique_ptr<Heartbeat> beat;
  std::string stage;
  const auto close = [&](const std::string& note) {
    if (bar) bar->finish(note);
    if (beat) beat->stop(note);
    bar.reset();
    beat.reset();
  };
  const auto report = [&](const char* s, long done, long total) {
    if (stage != s) {
      close("");
      stage = s;
      if (stage == "read") bar = std::make_unique<ProgressReporter>("vocab: reading SURF landmarks", "maps", total);
      if (stage == "k-means")
        beat = std::make_unique<Heartbeat>("vocab: k-means, branching " + std::to_string(config.vocabulary.branching) +
                                           ", depth " + std::to_string(config.vocabulary.depth));
      if (stage == "bags") bar = std::make_unique<ProgressReporter>("vocab: word bags", "nodes", total);
      if (stage == "chow-liu") beat = std::make_unique<Heartbeat>("vocab: Chow-Liu tree");
    }
    if (bar) bar->update(done, total);
  };
  const mapstore::Result r = train_place_vocabulary(maps, config, out, summary, report);
  close(r ? "" : "failed");
  return r;
}

mapstore::Result give_map_vocabulary(mapstore::MapDb& db, const std::string& path, bool replace, std::string& what) {
  what.clear();
  mapstore::PlaceVocabulary has, wanted;
  bool found = false;
  if (auto r = db.vocabulary(has, found); !r) return r;
  if (found && !replace) return {};
  if (auto r = mapstore::read_vocabulary_file(path, wanted); !r) return r;
  if (found && same_vocabulary(has, wanted)) return {};
  if (auto r = db.put_vocabulary(wanted); !r) return r;
  what = std::string(found ? "replaced the map's vocabulary with " : "vocabulary ") + path + " (" +
         std::to_string(wanted.vocabulary.word_count) + " words)";
  return {};
}

}  // namespace dub4::host
