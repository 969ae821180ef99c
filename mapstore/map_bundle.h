#pragma once
// The pod's map loader. open() checks the whole bundle's structure (header, checksums of the node
// table, graph and path memory, every record's bounds) by streaming it through a small buffer, then
// maps the node table and graph read-only: the graph is searched in place, so only the pages around
// the robot become resident. Node landmarks are read on demand into a node cache of fixed capacity set
// at construction, so memory is bounded by the configuration whatever the size of the map. The patch
// detectors of the places the cached nodes reference are read into a bank cache of their own, also of
// fixed capacity. The place-recognition section (vocabulary, Chow–Liu tree, place index) is mapped too
// and checked at open; place_recognition() hands out views into the mapping, no copies.
// After open(), prefetch()/node()/place_recognition() never allocate. Not thread-safe: prefetch between localisation
// rounds; workers may read cached nodes concurrently while nothing is being prefetched.
//
// Map updates (docs/HARDENING.md, "The map update protocol"): a new bundle is written to a new file
// (dub4-map export: PATH.partial), fsynced, verified and renamed over the old name. The pod keeps its
// descriptor and mapping of the old inode, whole until it closes it, and opens the new map at its next
// start. A file truncated or rewritten in place breaks the mapping (SIGBUS): prefetch() checks the
// file's size, and every read of the mapping runs in guarded(), so the pod sees a damaged bundle with
// a named fault instead of a signal.
#include <setjmp.h>

#include <csignal>
#include <cstddef>
#include <cstdint>

#include "core/common/fixed_vector.h"
#include "core/graph/graph_search.h"
#include "core/localise/map_landmark.h"
#include "core/patch/patch_detector.h"
#include "mapstore/bundle_format.h"

namespace dub4::mapstore {

struct BundleCapacity {
  std::uint32_t cache_nodes = 512;            // nodes held in memory at once
  std::uint32_t max_landmarks_per_node = 2700;  // slot size (every point cue); a bundle with larger nodes is refused
  std::uint32_t max_region_nodes = 4096;      // most nodes one prefetch region may hold
  std::uint32_t cache_patch_banks = 64;       // places' patch banks held in memory at once
  std::uint32_t max_patches_per_place = 128;  // bank slot size; a bundle with a larger bank is refused
};

enum class BundleError : std::uint8_t {
  None, Io, NotABundle, Version, Truncated, Checksum, Corrupt, CalibrationMismatch, Capacity, NotOpen
};
const char* bundle_error_name(BundleError e);

struct BundleStatus {
  BundleError error = BundleError::None;
  char message[256] = {};
  bool ok() const { return error == BundleError::None; }
  explicit operator bool() const { return ok(); }
};

// The mapped graph's paging: it must stay pageable (a process that mlockall(MCL_FUTURE)s would lock it
// at mmap, so open() munlocks it at once) for the periodic MADV_DONTNEED to drop the pages the search
// touched. Every call is checked; failures are counted here, never fatal.
struct PagingCounters {
  std::uint64_t releases = 0;          // madvise(MADV_DONTNEED) calls: after open's checks and every few prefetches
  std::uint64_t release_failures = 0;  // ... that failed (EINVAL: locked pages)
  std::uint64_t unlock_failures = 0;   // munlock of the new mapping failed
  int last_errno = 0;                  // of the last failure
};

// Called on the prefetching thread for each node record (or place's patch bank) that fails its
// checks or cannot be read: once per record found corrupt (MapBundle remembers it and does not read it
// again), once per failed read otherwise. `fault.message` names the node and the check.
using RecordFaultSink = void (*)(void* ctx, std::uint32_t node, const BundleStatus& fault);
constexpr std::uint32_t kBadRecordMemory = 256;  // corrupt records remembered, so as not to read them again

namespace detail {
// The thread's guarded read of a mapping (MapBundle::guarded): where a SIGBUS inside it jumps back to.
struct MappingGuard {
  sigjmp_buf env;
  const std::uint8_t* lo = nullptr;
  const std::uint8_t* hi = nullptr;
  const void* fault_address = nullptr;
  volatile std::sig_atomic_t armed = 0;
};
MappingGuard& mapping_guard();  // this thread's
// Installs the process's SIGBUS handler once: a fault inside an armed guard's range jumps back to it;
// any other SIGBUS gets the previous disposition (the default: the process dies as before).
bool install_mapping_fault_handler();
}  // namespace detail

struct CachedNode {
  std::uint32_t node = 0;
  std::uint32_t count = 0;  // point landmarks
  const MapLandmark* landmarks = nullptr;
  // The node's place (bundle::kNoPlace: none; a place is usually its own) and the place's vehicle frame
  // in this node's, [R | t]. patches: the place's detectors (X in the place's frame) while its bank is
  // cached (prefetch loads the banks of the region's places), else nullptr and patch_count 0.
  std::uint32_t patch_place = bundle::kNoPlace;
  Eigen::Matrix<float, 3, 4> T_node_place = Eigen::Matrix<float, 3, 4>::Identity();
  const PatchLandmark* patches = nullptr;
  std::uint32_t patch_count = 0;
};

class MapBundle {
 public:
  explicit MapBundle(const BundleCapacity& capacity);  // allocates the cache: the pod's init
  ~MapBundle();
  MapBundle(const MapBundle&) = delete;
  MapBundle& operator=(const MapBundle&) = delete;

  // expected_calib_hash: the live camera's calib_hash(); 0 skips the check (host tools).
  BundleStatus open(const char* path, std::uint64_t expected_calib_hash);
  void close();
  bool is_open() const { return fd_ >= 0; }

  const bundle::Header& header() const { return header_; }
  GraphView graph() const;
  const bundle::NodeEntry& entry(std::uint32_t node) const { return table_[node]; }
  std::uint32_t path_edge_count() const { return header_.path_edge_count; }
  const bundle::PathEdge* path_edges() const { return paths_; }

  // Loads every node within radius_m of the robot (BFS from seed with prior T_robot_seed), nearest
  // hops first, evicting the least recently used nodes outside the region, then the patch banks of
  // the places the region's nodes reference (a place may lie outside the region), evicting the least
  // recently used banks no region node references. region (nullable) receives the region. Capacity
  // when the region, the node cache or the bank cache is too small (what fitted stays loaded);
  // Checksum/Corrupt when a node record is bad (the other nodes still load; the node, or the bank,
  // stays absent).
  BundleStatus prefetch(std::uint32_t seed, const Eigen::Isometry3d& T_robot_seed, double radius_m,
                        IVector<NodePose>* region = nullptr);
  // Node records found bad (kBadRecordMemory of them are remembered and never read again; the
  // rest are read and reported again). The sink (nullable) hears of each one as it is found.
  void set_record_fault_sink(RecordFaultSink sink, void* ctx) { sink_ = sink, sink_ctx_ = ctx; }
  std::uint64_t record_faults() const { return record_faults_; }

  // The mapped file can shrink under the pod (a map update that truncates or rewrites the file in
  // place instead of replacing it by rename, docs/HARDENING.md): reading a page past the new end
  // raises SIGBUS. Every read of the mapping on the pod goes through guarded(f): f runs, and a SIGBUS
  // in the mapping inside it ends f there (no destructors run: f must hold no lock and own no
  // resource) and marks the bundle damaged, naming the section and offset; false then. prefetch()
  // also compares the file's size with the header's (fstat) first. A damaged bundle stays so until
  // close(): prefetch() returns damage() and guarded() runs nothing.
  template <class F>
  bool guarded(F&& f);
  bool damaged() const { return damaged_; }
  const BundleStatus& damage() const { return damage_; }
  // True when `path` now names another file than the one open (a new bundle renamed over it, the map
  // update protocol): this bundle keeps reading the one it opened. One stat(2); false if it cannot tell.
  bool replaced_on_disk(const char* path) const;

  // Reads and checks every node record (host tools' verify; empties the cache).
  BundleStatus verify_records();
  // A cached node, or nullptr.
  const CachedNode* node(std::uint32_t index) const;
  std::uint32_t cached_count() const { return std::uint32_t(index_.size()); }
  std::uint32_t cached_patch_banks() const { return std::uint32_t(bank_index_.size()); }
  std::uint64_t cache_bytes() const;  // memory the cache reserved at construction
  const PagingCounters& paging() const { return paging_; }
  // FAB-MAP's inputs, read in place (views into the mapping, valid until close(); place p is node p):
  // the vocabulary, and the place index over every node with the Chow–Liu tree. False (views left
  // empty) when no bundle is open or it has no place recognition (exported from a map without a
  // vocabulary). open() checked them (check_vocabulary, check_chow_liu, check_place_index).
  bool place_recognition(VocabularyView& vocabulary, PlaceIndexView& index) const;

  // The mapped part of the file (node table, graph, path memory, place recognition); null when closed.
  const void* mapping() const { return map_; }
  std::size_t mapping_bytes() const { return map_bytes_; }

 private:
  BundleStatus load(std::uint32_t node, std::uint32_t& slot);
  BundleStatus load_bank(std::uint32_t place, std::uint32_t referenced_by);
  BundleStatus read_record(std::uint32_t node);  // into record_, CRC checked
  void link_banks();  // points every cached node at its place's cached bank, or at none
  BundleStatus verify_sections(std::uint64_t file_bytes);
  BundleStatus read_at(std::uint64_t offset, void* dst, std::size_t n) const;
  void release_pages();  // MADV_DONTNEED on the mapping, checked
  struct IndexEntry;
  std::size_t index_position(std::uint32_t node) const;  // in index_, sorted by node
  const IndexEntry* cached(std::uint32_t node) const;

  void note_record_fault(std::uint32_t node, const BundleStatus& fault);
  bool known_bad(std::uint32_t node) const;
  void note_mapping_fault(const void* address);
  bool file_shrank();

  BundleCapacity cap_;
  RecordFaultSink sink_ = nullptr;
  void* sink_ctx_ = nullptr;
  std::uint64_t record_faults_ = 0;
  BoundedVector<std::uint32_t> bad_records_;  // records found corrupt: not read again
  bool damaged_ = false;
  BundleStatus damage_;
  std::uint64_t map_offset_ = 0;  // file offset of the mapping's first byte
  std::uint64_t dev_ = 0, ino_ = 0;  // the open file's
  int fd_ = -1;
  void* map_ = nullptr;
  std::size_t map_bytes_ = 0;
  bundle::Header header_{};
  const bundle::NodeEntry* table_ = nullptr;
  const std::uint32_t* offsets_ = nullptr;
  const GraphEdge* edges_ = nullptr;
  const bundle::PathEdge* paths_ = nullptr;
  VocabularyView vocabulary_;  // empty: no place recognition
  PlaceIndexView places_;

  struct Slot {
    CachedNode node;
    std::uint64_t last_used = 0;
    bool used = false;
  };
  struct IndexEntry {
    std::uint32_t node, slot;
  };
  struct BankSlot {
    std::uint32_t place = 0, count = 0;
    PatchLandmark* patches = nullptr;
    std::uint64_t last_used = 0;
    bool used = false;
  };
  BoundedVector<MapLandmark> landmarks_;  // cache_nodes x max_landmarks_per_node
  BoundedVector<Slot> slots_;
  BoundedVector<IndexEntry> index_;       // cached nodes, sorted by node
  BoundedVector<PatchLandmark> patches_;  // cache_patch_banks x max_patches_per_place
  BoundedVector<BankSlot> bank_slots_;
  BoundedVector<IndexEntry> bank_index_;  // cached banks {place, slot}, sorted by place
  BoundedVector<std::uint8_t> record_;    // one record being read
  BoundedVector<NodePose> region_;
  GraphSearch search_;
  std::uint64_t clock_ = 0;
  PagingCounters paging_;
};

template <class F>
bool MapBundle::guarded(F&& f) {
  if (damaged_) return false;
  detail::MappingGuard& g = detail::mapping_guard();
  if (!map_ || g.armed) {  // nothing mapped; or nested: the outer guard catches
    f();
    return true;
  }
  g.lo = static_cast<const std::uint8_t*>(map_);
  g.hi = g.lo + map_bytes_;
  if (sigsetjmp(g.env, 0) != 0) {  // SA_NODEFER: the signal mask needs no restoring
    note_mapping_fault(g.fault_address);
    return false;
  }
  g.armed = 1;
  f();
  g.armed = 0;
  return true;
}

}  // namespace dub4::mapstore
