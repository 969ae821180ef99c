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
// 4: vocabulary (the place-recognition vocabulary and Chow-Liu tree). 5: edges.crc (edge_crc).
constexpr int kSchemaVersion = 5;

// What an edge must hold (edge_fault): a finite transform whose rotation is orthonormal and
// right-handed (every |R^T R - I| entry below kEdgeRotationTolerance, det R > 0), a translation of at
// most kMaxEdgeTranslationM (odometry joins nodes about a metre apart, a loop closure nodes that saw
// the same place; the bundle stores it as float), and a finite, symmetric, positive semi-definite
// covariance (asymmetry and a negative eigenvalue each at most kCovarianceTolerance times its
// largest |entry|).
constexpr double kEdgeRotationTolerance = 1e-6;
constexpr double kMaxEdgeTranslationM = 1e4;
constexpr double kCovarianceTolerance = 1e-9;
// nullptr for a good edge, else what is wrong with it.
const char* edge_fault(const Eigen::Isometry3d& T_src_dst, const Eigen::Matrix<double, 6, 6>& covariance);
// An edge record's checksum (schema 5): CRC-32 over src and dst (int64), kind (int32), the transform
// (12 doubles, 3x4 [R | t] row-major) and the covariance (36 doubles, row-major), little-endian.
std::uint32_t edge_crc(std::int64_t src, std::int64_t dst, int kind, const double (&transform)[12],
                       const double (&covariance)[36]);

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

// An edge as stored, at full precision (GraphArrays holds floats for the pod).
struct EdgeRecord {
  std::int64_t id = 0, src = 0, dst = 0;
  EdgeKind kind = EdgeKind::Odometry;
  Eigen::Isometry3d T_src_dst = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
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

  // Opens for writing (create = true: creating the map if the file is missing or empty) and migrates
  // to kSchemaVersion. A newer schema than this build knows, or a file that is not a dub4 map (not an
  // SQLite database, an empty file without create, no schema version, tables or columns that are not
  // those of its schema version, no 'format' = 'dub4-map' in map_meta), is an error and the file is
  // left untouched: nothing is written (nor the journal mode changed) before those checks pass.
  Result open(const std::string& path, bool create);
  // Opens read-only (SQLITE_OPEN_READONLY and query_only: no schema created or migrated, no journal
  // mode change, nothing written), with the same refusals. A map of an older schema opens as it is:
  // the readers and verify() handle every schema version back to 1 (verify() notes what is older).
  Result open_read_only(const std::string& path);
  bool read_only() const { return read_only_; }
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
  // Every edge by id (dub4-map close copies a part's experience with them).
  Result edges(std::vector<EdgeRecord>& out) const;
  // Path memory (thesis §5.3): one path per outing, its edges in recording order; one transaction.
  Result add_path(const std::string& name, const std::vector<PathEdgeInfo>& edges, std::int64_t& path_id);  // ordered by id, as load_graph indexes them
  Result path_edges(std::vector<PathEdgeInfo>& out) const;
  // The id of the path named `name`, 0 when there is none (a rerun of an interrupted journal merge
  // finds the path it had already written).
  Result path_id(const std::string& name, std::int64_t& id) const;
  // Bytes on disk per table and index (SQLite's dbstat), largest first.
  Result bytes_by_table(std::vector<std::pair<std::string, std::int64_t>>& out) const;
  // SQLite's integrity check, schema, foreign keys, text columns, every edge (its checksum from
  // schema 5 on, edge_fault's checks, both nodes present), landmark and patch bank checksums, patch
  // references (to a node with a bank, by a rigid transform), the vocabulary (decode_vocabulary's
  // checks) and graph connectivity (each experience one odometry chain); the first fault found is
  // reported. notes (nullable) receives what is worth saying of a good map (an older schema, opened
  // read-only: its edges carry no checksum until a write migrates it).
  Result verify(std::vector<std::string>* notes = nullptr) const;

 private:
  Result open_mode(const std::string& path, int mode);
  Result exec(const char* sql) const;
  Result migrate();
  Result check_schema(int version) const;
  Result fill_edge_crcs();
  Result step_error(const char* what) const;  // the connection's last error, named
  sqlite3* db_ = nullptr;
  bool read_only_ = false;
  int version_ = 0;  // the schema version, read at open (kSchemaVersion once a write open migrated)
  bool in_txn_ = false;
  std::int64_t txn_experience_ = 0;  // the experience being written
  unsigned txn_cues_ = 0;            // bit t: it has landmarks of FeatureType t
  std::string path_;
};

// Opens `path` read-only (MapDb::open_read_only: never modifies the file) and verifies it
// (MapDb::verify): ok only for a dub4 map that passes every check. The host map's one entry point for
// untrusted files (dub4-map verify, the DB opener's fuzz target); notes as MapDb::verify.
Result verify_map_file(const std::string& path, std::vector<std::string>* notes = nullptr);

}  // namespace dub4::mapstore
