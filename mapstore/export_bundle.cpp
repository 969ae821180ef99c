#include "mapstore/export_bundle.h"

#include <algorithm>
#include <cstdlib>
#include <map>

#include "mapstore/bundle_writer.h"
#include "mapstore/vocabulary_file.h"

namespace dub4::mapstore {

Result export_bundle(const MapDb& db, const std::string& out, ExportReport& rep,
                     const std::function<void(std::uint32_t, std::uint32_t)>& progress,
                     const std::vector<std::int64_t>* only) {
  rep = ExportReport{};
  std::string hash_text;
  if (auto r = db.get_meta("calib_hash", hash_text); !r) return r;
  if (hash_text.empty()) return Result::error("map has no calibration (calib_hash): build it with this version of dub4-map");
  rep.calib_hash = std::strtoull(hash_text.c_str(), nullptr, 16);
  rep.revision = std::uint64_t(db.revision());
  std::vector<ExperienceInfo> exps;
  std::vector<NodeInfo> all_nodes, nodes;
  std::vector<PathEdgeInfo> paths;
  GraphArrays g;
  if (auto r = db.experiences(exps); !r) return r;
  if (auto r = db.nodes(all_nodes); !r) return r;
  if (auto r = db.load_graph(g); !r) return r;
  if (auto r = db.path_edges(paths); !r) return r;
  if (all_nodes.size() != g.node_ids.size()) return Result::error("map changed while exporting");
  // The nodes exported (all, or `only`'s) and each graph node's index among them (-1: left out).
  std::vector<long> sub(g.node_ids.size(), -1);
  for (std::size_t i = 0; i < all_nodes.size(); ++i) {
    if (only && !std::binary_search(only->begin(), only->end(), all_nodes[i].id)) continue;
    sub[i] = long(nodes.size());
    nodes.push_back(all_nodes[i]);
  }
  if (only && nodes.size() != only->size()) return Result::error("the region names nodes the map does not hold");
  if (only && nodes.empty()) return Result::error("no nodes to export");
  const auto index_of = [&](std::int64_t id) -> long {
    const auto it = std::lower_bound(g.node_ids.begin(), g.node_ids.end(), id);
    return it != g.node_ids.end() && *it == id ? sub[std::size_t(it - g.node_ids.begin())] : -1;
  };
  {  // the experiences with a node exported, in build order
    std::vector<ExperienceInfo> kept;
    for (const ExperienceInfo& e : exps)
      if (std::any_of(nodes.begin(), nodes.end(), [&](const NodeInfo& n) { return n.experience == e.id; }))
        kept.push_back(e);
    exps.swap(kept);
  }
  std::map<std::int64_t, long> experience_of;  // host experience id -> index in build order
  for (std::size_t i = 0; i < exps.size(); ++i) experience_of[exps[i].id] = long(i);
  const auto experience_index = [&](std::int64_t id) -> long {
    const auto it = experience_of.find(id);
    return it == experience_of.end() ? -1 : it->second;
  };
  BundleWriter w;
  if (auto r = w.open(out, rep.revision, rep.calib_hash, std::uint32_t(exps.size()), std::uint32_t(nodes.size())); !r)
    return r;
  std::vector<std::int64_t> places;  // nodes holding a patch bank, by id
  if (auto r = db.patch_places(places); !r) return r;
  PlaceVocabulary vocabulary;
  bool with_places = false;
  if (auto r = db.vocabulary(vocabulary, with_places); !r) return r;
  std::vector<std::vector<std::uint32_t>> words(with_places ? nodes.size() : 0);
  std::vector<SurfDescriptor> scratch;
  std::vector<StoredLandmark> lms;
  std::vector<PatchLandmark> bank;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::int64_t id = nodes[i].id;
    if (auto r = db.landmarks(id, lms); !r) return r;
    if (with_places) landmark_words(vocabulary.view(), lms.data(), lms.size(), scratch, words[i]);
    const long e = experience_index(nodes[i].experience);
    if (e < 0) return Result::error("node " + std::to_string(id) + " has no experience");
    if (auto r = db.patch_bank(id, bank); !r) return r;
    std::int64_t place_id = 0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    bool referenced = false;
    if (auto r = db.patch_ref(id, place_id, T, referenced); !r) return r;
    if (referenced && only && index_of(place_id) < 0) referenced = false;  // its place is outside the region
    if (!referenced && !bank.empty()) place_id = id, referenced = true;  // a place is its own place
    bundle::PatchRef ref;
    if (referenced) {
      const long p = index_of(place_id);
      if (p < 0 || !std::binary_search(places.begin(), places.end(), place_id))
        return Result::error("node " + std::to_string(id) + " references place " + std::to_string(place_id) +
                             ", which holds no patch bank");
      ref.place = std::uint32_t(p);
      ref.T_node_place = T.matrix().topRows<3>().cast<float>();
    }
    if (auto r = w.add_node(std::uint32_t(e), std::uint32_t(nodes[i].sequence), lms.data(), lms.size(), ref,
                            bank.data(), bank.size());
        !r)
      return r;
    rep.landmarks += lms.size();
    rep.patch_detectors += bank.size();
    rep.patch_places += !bank.empty();
    if (progress && (i % 64 == 0 || i + 1 == nodes.size())) progress(std::uint32_t(i + 1), std::uint32_t(nodes.size()));
  }
  // Path ids become dense (0, 1, ... in id order): the pod's path memory indexes paths by id.
  std::vector<std::int64_t> path_ids;
  for (const PathEdgeInfo& p : paths) path_ids.push_back(p.path);
  std::sort(path_ids.begin(), path_ids.end());
  path_ids.erase(std::unique(path_ids.begin(), path_ids.end()), path_ids.end());
  std::vector<bundle::PathEdge> path_edges;
  for (const PathEdgeInfo& p : paths) {
    const long a = index_of(p.src), b = index_of(p.dst);
    if ((a < 0 || b < 0) && only) continue;  // leaves the region
    if (a < 0 || b < 0) return Result::error("path edge names a missing node");
    const auto dense = std::lower_bound(path_ids.begin(), path_ids.end(), p.path) - path_ids.begin();
    path_edges.push_back({std::uint32_t(dense), std::uint32_t(a), std::uint32_t(b)});
  }
  PlaceIndex index;
  PlaceSection section;
  if (with_places) {
    index = build_place_index(vocabulary.tree, vocabulary.vocabulary.word_count, words);
    words = {};
    section = {vocabulary.view(), index.view()};
  }
  if (only) {  // the graph between the exported nodes
    std::vector<std::uint32_t> offsets{0};
    std::vector<GraphEdge> edges;
    for (std::size_t a = 0; a < sub.size(); ++a) {
      if (sub[a] < 0) continue;
      for (std::uint32_t k = g.offsets[a]; k < g.offsets[a + 1]; ++k) {
        GraphEdge e = g.edges[k];
        if (sub[e.to] < 0) continue;
        e.to = std::uint32_t(sub[e.to]);
        edges.push_back(e);
      }
      offsets.push_back(std::uint32_t(edges.size()));
    }
    g.offsets.swap(offsets);
    g.edges.swap(edges);
  }
  if (auto r = w.finish(g.offsets, g.edges, path_edges, with_places ? &section : nullptr); !r) return r;
  const bundle::Header& h = w.header();
  rep.vocabulary_words = h.vocab_word_count;
  rep.place_words = h.place_word_count;
  rep.vocabulary_bytes = h.vocabulary_bytes;
  rep.tree_bytes = h.tree_bytes;
  rep.place_words_bytes = h.place_words_bytes;
  rep.inverted_index_bytes = h.inverted_index_bytes;
  rep.bytes = w.bytes_written();
  rep.nodes = std::uint32_t(nodes.size());
  rep.experiences = std::uint32_t(exps.size());
  rep.edges = std::uint32_t(g.edges.size() / 2);
  for (const GraphEdge& e : g.edges)
    if (e.kind == EdgeKind::Odometry) rep.odometry_m += 0.5 * e.length();  // each edge is stored twice
  rep.path_edges = std::uint32_t(path_edges.size());
  return {};
}

}  // namespace dub4::mapstore
