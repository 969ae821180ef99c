#pragma once
// The host's experience map in SQLite (thesis ch. 4): experiences, nodes, edges with 6-DOF transforms
// and covariances, landmark BLOBs per node, paths, and the patch detectors of places (thesis ch. 6).
// Versioned with PRAGMA user_version and forward migrations; WAL journal with synchronous=NORMAL
// (never OFF), foreign keys on, and every write in a transaction so a crash leaves only whole
// experiences. The map also holds the place-recognition vocabulary it is exported with
// (vocabulary_file.h). Knows nothing of hal.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "core/graph/graph_view.h"
#include "mapstore/landmark_blob.h"
#include "mapstore/patch_blob.h"

struct sqlite3;

namespace dub4::mapstore {

struct Result {
  bool ok = true;
  std::string message;
  static Result error(std::string m) { return {false, std::move(m)}; }
  explicit operator bool() const { return ok; }
};

// 2: experiences.cues (the point cues). 3: patch_banks and patch_refs (the patch detectors).
// 4: vocabulary (the place-recognition vocabulary and Chow-Liu tree).
constexpr int kSchemaVersion = 4;

struct PlaceVocabulary;  // vocabulary_file.h

struct ExperienceInfo {
  std::int64_t id = 0;
  std::string uuid, created, conditions, source;
  std::string cues;  // the cues its landmarks hold, comma-separated ("brief-gray,brief-inv,...")
};

struct NodeInfo {
  std::int64_t id = 0, experience = 0;
  int sequence = 0;
  double timestamp = 0;
};

struct PathEdgeInfo {
  std::int64_t path = 0, src = 0, dst = 0;
  double timestamp = 0;
};

// The graph as flat arrays, ready for a GraphView (edges stored in both directions).
struct GraphArrays {
  std::vector<std::int64_t> node_ids;  // GraphView index -> nodes.id
  std::vector<std::uint32_t> offsets;
  std::vector<GraphEdge> edges;
  GraphView view() const { return {offsets.data(), edges.data(), std::uint32_t(node_ids.size())}; }
};

class MapDb {
 public:
  MapDb() = default;
  ~MapDb();
  MapDb(const MapDb&) = delete;
  MapDb& operator=(const MapDb&) = delete;

  // Opens (create = true: creating if missing) and migrates to kSchemaVersion. A newer schema than
  // this build knows, or a file that is not a dub4 map, is an error and the file is left untouched.
  Result open(const std::string& path, bool create);
  int schema_version() const;

  // One experience is written inside one transaction: begin, add nodes/edges/landmarks, commit.
  Result begin_experience(const std::string& uuid, const std::string& conditions, const std::string& source,
                          std::int64_t& id);
  Result add_node(std::int64_t experience, int sequence, double timestamp, std::int64_t& node_id);
  Result add_edge(std::int64_t src, std::int64_t dst, EdgeKind kind, const Eigen::Isometry3d& T_src_dst,
                  const Eigen::Matrix<double, 6, 6>& covariance);
  Result put_landmarks(std::int64_t node, const std::vector<StoredLandmark>& landmarks);
  // Patch detectors (thesis ch. 6). A place is a node holding a bank of patch landmarks, X in that
  // node's vehicle frame (patch_blob.h; replaces any bank it had). Any node may reference one place
  // with T_node_place (rigid: the place frame into the node frame), so an attempt on it can use that
  // place's detectors; a place node needs no reference to itself (the bundle export makes it its own
  // place). Like landmarks, they belong to the open experience's transaction when one is open, and
  // go with their nodes (and a reference with its place) when an experience is deleted.
  Result put_patch_bank(std::int64_t node, const std::vector<PatchLandmark>& bank);
  Result put_patch_ref(std::int64_t node, std::int64_t place, const Eigen::Isometry3d& T_node_place);
  Result commit_experience();
  void rollback();  // also done by the destructor if an experience is open

  // Map metadata (key/value): "calib_hash", "calibration", "revision", "creator". A missing key reads
  // as an empty value. The revision counts committed experiences and merges, so a pod can tell maps apart.
  Result set_meta(const std::string& key, const std::string& value);
  Result get_meta(const std::string& key, std::string& value) const;
  std::int64_t revision() const;

  Result experiences(std::vector<ExperienceInfo>& out) const;
  Result landmarks(std::int64_t node, std::vector<StoredLandmark>& out) const;
  Result patch_bank(std::int64_t node, std::vector<PatchLandmark>& out) const;  // empty when it has none
  Result patch_ref(std::int64_t node, std::int64_t& place, Eigen::Isometry3d& T_node_place, bool& found) const;
  Result patch_places(std::vector<std::int64_t>& out) const;  // the nodes holding a bank, by id
  Result patch_detector_count(std::int64_t& n) const;         // over every bank
  // The place-recognition vocabulary (one per map, vocabulary_file.h's bytes): put replaces it (in the
  // open experience's transaction when one is open); it is not an experience, so the revision stays.
  // found is false for a map without one (every map before schema 4).
  Result put_vocabulary(const PlaceVocabulary& v);
  Result vocabulary(PlaceVocabulary& out, bool& found) const;
  Result load_graph(GraphArrays& out) const;
  Result nodes(std::vector<NodeInfo>& out) const;
  // Path memory (thesis §5.3): one path per outing, its edges in recording order; one transaction.
  Result add_path(const std::string& name, const std::vector<PathEdgeInfo>& edges, std::int64_t& path_id);  // ordered by id, as load_graph indexes them
  Result path_edges(std::vector<PathEdgeInfo>& out) const;
  // The id of the path named `name`, 0 when there is none (a rerun of an interrupted journal merge
  // finds the path it had already written).
  Result path_id(const std::string& name, std::int64_t& id) const;
  // Bytes on disk per table and index (SQLite's dbstat), largest first.
  Result bytes_by_table(std::vector<std::pair<std::string, std::int64_t>>& out) const;
  // Schema, foreign keys, landmark and patch bank checksums, patch references (to a node with a bank,
  // by a rigid transform), the vocabulary (decode_vocabulary's checks) and graph connectivity (each
  // experience one odometry chain); the first fault found is reported.
  Result verify() const;

 private:
  Result exec(const char* sql) const;
  Result migrate();
  sqlite3* db_ = nullptr;
  bool in_txn_ = false;
  std::int64_t txn_experience_ = 0;  // the experience being written
  unsigned txn_cues_ = 0;            // bit t: it has landmarks of FeatureType t
  std::string path_;
};

}  // namespace dub4::mapstore
