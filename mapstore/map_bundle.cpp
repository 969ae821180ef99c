#include "mapstore/map_bundle.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "core/common/crc32.h"

namespace dub4::mapstore {
namespace {

[[gnu::format(printf, 2, 3)]] BundleStatus status(BundleError e, const char* fmt, ...) {
  BundleStatus s;
  s.error = e;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(s.message, sizeof s.message, fmt, ap);
  va_end(ap);
  return s;
}

constexpr std::uint64_t kDropGraphPagesEvery = 256;  // prefetches

// Cache indexes ({key, slot}, sorted by key) and slot choice, shared by the node and bank caches.
template <class Index>
std::size_t position_in(const Index& index, std::uint32_t key) {
  const auto it = std::lower_bound(index.begin(), index.end(), key, [](const auto& e, std::uint32_t k) { return e.node < k; });
  return std::size_t(it - index.begin());
}
template <class Index>
void erase_key(Index& index, std::uint32_t key) {
  auto* const it = index.begin() + position_in(index, key);
  std::copy(it + 1, index.end(), it);
  index.resize(index.size() - 1);
}
template <class Index>
void insert_key(Index& index, std::uint32_t key, std::uint32_t slot) {
  const std::size_t at = position_in(index, key);
  index.resize(index.size() + 1);
  std::copy_backward(index.begin() + long(at), index.end() - 1, index.end());
  index[at] = {key, slot};
}
// A free slot, else the least recently used one not needed by this prefetch (clock), else none.
template <class Slots>
std::uint32_t pick_slot(const Slots& slots, std::uint64_t clock) {
  std::uint32_t best = 0xffffffffu;
  for (std::uint32_t i = 0; i < slots.size(); ++i) {
    if (!slots[i].used) return i;
    if (slots[i].last_used != clock && (best == 0xffffffffu || slots[i].last_used < slots[best].last_used)) best = i;
  }
  return best;
}

bool finite_edge(const GraphEdge& e) {
  for (float v : e.t)
    if (!std::isfinite(v)) return false;
  float n = 0;
  for (float v : e.q) n += v * v;
  return std::isfinite(n) && std::fabs(n - 1.f) < 1e-3f;
}

struct sigaction g_previous_sigbus {};
std::atomic<bool> g_sigbus_installed{false};

// A SIGBUS inside an armed guard's mapping (the file shrank under it) jumps back to the guard; any
// other gets what it would have got without this handler.
void on_sigbus(int sig, siginfo_t* info, void* context) {
  detail::MappingGuard& g = detail::mapping_guard();
  const auto* a = static_cast<const std::uint8_t*>(info->si_addr);
  if (g.armed && a >= g.lo && a < g.hi) {
    g.armed = 0;
    g.fault_address = a;
    siglongjmp(g.env, 1);
  }
  if ((g_previous_sigbus.sa_flags & SA_SIGINFO) && g_previous_sigbus.sa_sigaction) {
    g_previous_sigbus.sa_sigaction(sig, info, context);
    return;
  }
  if (!(g_previous_sigbus.sa_flags & SA_SIGINFO) && g_previous_sigbus.sa_handler != SIG_DFL &&
      g_previous_sigbus.sa_handler != SIG_IGN) {
    g_previous_sigbus.sa_handler(sig);
    return;
  }
  // The default (an ignored SIGBUS from a fault cannot be ignored either): returning re-runs the
  // faulting access, which now ends the process as it would have without us.
  ::signal(sig, SIG_DFL);
}

}  // namespace

namespace detail {
MappingGuard& mapping_guard() {
  static thread_local MappingGuard g;  // trivially constructed: safe to reach from the signal handler
  return g;
}

bool install_mapping_fault_handler() {
  if (g_sigbus_installed.load()) return true;
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  if (g_sigbus_installed.load()) return true;
  struct sigaction sa {};
  sa.sa_sigaction = &on_sigbus;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_SIGINFO | SA_NODEFER;  // NODEFER: the jump out leaves SIGBUS unblocked
  if (::sigaction(SIGBUS, &sa, &g_previous_sigbus) != 0) return false;
  g_sigbus_installed.store(true);
  return true;
}
}  // namespace detail

const char* bundle_error_name(BundleError e) {
  switch (e) {
    case BundleError::None: return "ok";
    case BundleError::Io: return "i/o error";
    case BundleError::NotABundle: return "not a dub4 map bundle";
    case BundleError::Version: return "unsupported format version";
    case BundleError::Truncated: return "truncated";
    case BundleError::Checksum: return "checksum mismatch";
    case BundleError::Corrupt: return "corrupt";
    case BundleError::CalibrationMismatch: return "calibration mismatch";
    case BundleError::Capacity: return "capacity exceeded";
    case BundleError::NotOpen: return "no map open";
  }
  return "unknown";
}

MapBundle::MapBundle(const BundleCapacity& c)
    : cap_(c),
      bad_records_(kBadRecordMemory),
      landmarks_(std::size_t(c.cache_nodes) * c.max_landmarks_per_node),
      slots_(c.cache_nodes),
      index_(c.cache_nodes),
      patches_(std::size_t(c.cache_patch_banks) * c.max_patches_per_place),
      bank_slots_(c.cache_patch_banks),
      bank_index_(c.cache_patch_banks),
      record_(bundle::max_record_bytes(c.max_landmarks_per_node, c.max_patches_per_place)),
      region_(c.max_region_nodes),
      search_(c.max_region_nodes * 4u) {  // the region plus the unexpanded nodes just outside it
  landmarks_.resize(landmarks_.capacity());
  slots_.resize(c.cache_nodes);
  patches_.resize(patches_.capacity());
  bank_slots_.resize(c.cache_patch_banks);
  record_.resize(record_.capacity());
  for (std::uint32_t i = 0; i < c.cache_nodes; ++i)
    slots_[i].node.landmarks = landmarks_.data() + std::size_t(i) * c.max_landmarks_per_node;
  for (std::uint32_t i = 0; i < c.cache_patch_banks; ++i)
    bank_slots_[i].patches = patches_.data() + std::size_t(i) * c.max_patches_per_place;
}

MapBundle::~MapBundle() { close(); }

std::uint64_t MapBundle::cache_bytes() const {
  return landmarks_.capacity() * sizeof(MapLandmark) + slots_.capacity() * sizeof(Slot) +
         index_.capacity() * sizeof(IndexEntry) + patches_.capacity() * sizeof(PatchLandmark) +
         bank_slots_.capacity() * sizeof(BankSlot) + bank_index_.capacity() * sizeof(IndexEntry) + record_.capacity() +
         region_.capacity() * sizeof(NodePose);
}

void MapBundle::close() {
  if (map_) ::munmap(map_, map_bytes_);
  if (fd_ >= 0) ::close(fd_);
  map_ = nullptr;
  fd_ = -1;
  table_ = nullptr, offsets_ = nullptr, edges_ = nullptr, paths_ = nullptr;
  vocabulary_ = VocabularyView{};
  places_ = PlaceIndexView{};
  index_.clear();
  for (Slot& s : slots_) s.used = false;
  bank_index_.clear();
  for (BankSlot& s : bank_slots_) s.used = false;
  header_ = bundle::Header{};
  bad_records_.clear();
  damaged_ = false;
  damage_ = BundleStatus{};
  map_offset_ = 0;
  dev_ = ino_ = 0;
}

void MapBundle::note_record_fault(std::uint32_t node, const BundleStatus& fault) {
  ++record_faults_;
  // Content that failed a check fails it again: remembered, never read again. A failed read may not.
  if ((fault.error == BundleError::Checksum || fault.error == BundleError::Corrupt) && !known_bad(node) &&
      bad_records_.size() < bad_records_.capacity())
    bad_records_.push_back(node);
  if (sink_) sink_(sink_ctx_, node, fault);
}

bool MapBundle::known_bad(std::uint32_t node) const {
  for (std::uint32_t b : bad_records_)
    if (b == node) return true;
  return false;
}

void MapBundle::note_mapping_fault(const void* address) {
  const std::uint64_t offset = map_offset_ + std::uint64_t(static_cast<const std::uint8_t*>(address) - static_cast<const std::uint8_t*>(map_));
  const bundle::Header& h = header_;
  const char* section = offset < h.graph_offset ? "node table" : offset < h.path_offset ? "graph" : offset < h.place_offset ? "path memory" : "place recognition";
  struct stat st {};
  const long long now = ::fstat(fd_, &st) == 0 ? (long long)st.st_size : -1;
  damaged_ = true;
  damage_ = status(BundleError::Truncated,
                   "SIGBUS reading the mapped bundle at file offset %llu (%s): the file shrank under the pod (%lld bytes, "
                   "%llu at open); the map is unusable until restart",
                   (unsigned long long)offset, section, now, (unsigned long long)h.file_bytes);
}

bool MapBundle::replaced_on_disk(const char* path) const {
  struct stat st {};
  return is_open() && ::stat(path, &st) == 0 && (std::uint64_t(st.st_dev) != dev_ || std::uint64_t(st.st_ino) != ino_);
}

bool MapBundle::file_shrank() {
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && std::uint64_t(st.st_size) >= header_.file_bytes) return false;
  damaged_ = true;
  damage_ = status(BundleError::Truncated,
                   "the bundle file shrank under the pod (%lld bytes, %llu at open): it must be replaced by rename, never "
                   "rewritten in place; the map is unusable until restart",
                   (long long)st.st_size, (unsigned long long)header_.file_bytes);
  return true;
}

BundleStatus MapBundle::read_at(std::uint64_t offset, void* dst, std::size_t n) const {
  auto* p = static_cast<std::uint8_t*>(dst);
  while (n > 0) {
    const ssize_t got = ::pread(fd_, p, n, off_t(offset));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) return status(BundleError::Io, "read at %llu: %s", (unsigned long long)offset, std::strerror(errno));
    if (got == 0) return status(BundleError::Truncated, "file ends at %llu", (unsigned long long)offset);
    p += got, n -= std::size_t(got), offset += std::uint64_t(got);
  }
  return {};
}

BundleStatus MapBundle::open(const char* path, std::uint64_t expected_calib_hash) {
  close();
  detail::install_mapping_fault_handler();  // if it cannot be, a shrinking file still ends the process, as before
  fd_ = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) return status(BundleError::Io, "%s: cannot open: %s", path, std::strerror(errno));
  const auto fail = [&](BundleStatus s) {
    char msg[sizeof s.message];
    // Long paths truncate the message, which is fine: it stays terminated.
    if (std::snprintf(msg, sizeof msg, "%s: %s", path, s.message) >= 0) std::memcpy(s.message, msg, sizeof msg);
    close();
    return s;
  };
  struct stat st {};
  if (::fstat(fd_, &st) != 0) return fail(status(BundleError::Io, "stat: %s", std::strerror(errno)));
  dev_ = std::uint64_t(st.st_dev), ino_ = std::uint64_t(st.st_ino);
  const std::uint64_t size = std::uint64_t(st.st_size);
  // Magic and version first: another version's header may be shorter than this one's.
  constexpr std::size_t kIdentity = offsetof(bundle::Header, format_version) + sizeof header_.format_version;
  if (size < kIdentity || !read_at(0, &header_, kIdentity) || std::memcmp(header_.magic, bundle::kMagic, 8) != 0)
    return fail(status(BundleError::NotABundle, "not a dub4 map bundle (%s)", size < kIdentity ? "too short" : "bad magic"));
  if (header_.format_version != bundle::kFormatVersion)
    return fail(status(BundleError::Version,
                       "format version %u, this build reads %u%s: re-export it from its host map with "
                       "`dub4-map export` (rebuild the map with `dub4-map build` for every cue)",
                       header_.format_version, bundle::kFormatVersion,
                       header_.format_version < 3   ? " (older bundles have no patch detectors)"
                       : header_.format_version < 4 ? " (older bundles have no place recognition)"
                                                    : ""));
  if (size < sizeof(bundle::Header))
    return fail(status(BundleError::Truncated, "file is %llu bytes, shorter than the header", (unsigned long long)size));
  if (auto s = read_at(0, &header_, sizeof header_); !s) return fail(s);
  if (crc32(&header_, offsetof(bundle::Header, header_crc)) != header_.header_crc)
    return fail(status(BundleError::Checksum, "header checksum mismatch"));
  if (header_.file_bytes != size)
    return fail(status(size < header_.file_bytes ? BundleError::Truncated : BundleError::Corrupt,
                       "file is %llu bytes, header says %llu", (unsigned long long)size,
                       (unsigned long long)header_.file_bytes));
  if (expected_calib_hash && header_.calib_hash != expected_calib_hash)
    return fail(status(BundleError::CalibrationMismatch,
                       "calibration mismatch: map made with camera %016llx, this camera is %016llx",
                       (unsigned long long)header_.calib_hash, (unsigned long long)expected_calib_hash));
  if (header_.max_node_landmarks > cap_.max_landmarks_per_node)
    return fail(status(BundleError::Capacity, "a node holds %u landmarks, the cache slot %u", header_.max_node_landmarks,
                       cap_.max_landmarks_per_node));
  if (header_.max_node_patches > cap_.max_patches_per_place)
    return fail(status(BundleError::Capacity, "a place holds %u patch detectors, the bank slot %u (map.max_patches_per_place)",
                       header_.max_node_patches, cap_.max_patches_per_place));
  if (auto s = verify_sections(size); !s) return fail(s);
  return {};
}

BundleStatus MapBundle::verify_sections(std::uint64_t size) {
  const bundle::Header& h = header_;
  const std::uint64_t table_end = h.node_table_offset + std::uint64_t(h.node_count) * sizeof(bundle::NodeEntry);
  const std::uint64_t graph_end = h.graph_offset + (std::uint64_t(h.node_count) + 1) * 4 +
                                  std::uint64_t(h.edge_count) * sizeof(GraphEdge);
  const std::uint64_t path_end = h.path_offset + std::uint64_t(h.path_edge_count) * sizeof(bundle::PathEdge);
  if (const char* why = bundle::place_section_fault(h)) return status(BundleError::Corrupt, "%s", why);
  const bundle::PlaceSectionLayout place = bundle::place_section_layout(h);
  const bool has_places = h.vocab_node_count > 0;
  if (h.node_table_offset < sizeof h || h.node_table_offset % 8 || table_end != h.graph_offset || graph_end != h.path_offset ||
      h.place_offset < path_end || h.place_offset - path_end >= (has_places ? bundle::kPlaceSectionAlign : 1) ||
      place.end != size)
    return status(BundleError::Corrupt, "section offsets inconsistent");
  // Map from the node table to the end; records stay unmapped and are read on demand.
  const std::uint64_t page = std::uint64_t(::sysconf(_SC_PAGESIZE));
  const std::uint64_t base = h.node_table_offset / page * page;
  map_bytes_ = std::size_t(size - base);
  map_offset_ = base;
  map_ = ::mmap(nullptr, map_bytes_, PROT_READ, MAP_PRIVATE, fd_, off_t(base));
  if (map_ == MAP_FAILED) {
    map_ = nullptr;
    return status(BundleError::Io, "mmap: %s", std::strerror(errno));
  }
  // Under mlockall(MCL_FUTURE) (the pod) the new mapping is locked; the graph must stay pageable.
  if (::munlock(map_, map_bytes_) != 0) {
    ++paging_.unlock_failures;
    paging_.last_errno = errno;
  }
  const auto* p = static_cast<const std::uint8_t*>(map_) - base;
  table_ = reinterpret_cast<const bundle::NodeEntry*>(p + h.node_table_offset);
  offsets_ = reinterpret_cast<const std::uint32_t*>(p + h.graph_offset);
  edges_ = reinterpret_cast<const GraphEdge*>(p + h.graph_offset + (std::uint64_t(h.node_count) + 1) * 4);
  paths_ = reinterpret_cast<const bundle::PathEdge*>(p + h.path_offset);
  // The checks read every mapped page: guarded, so a file cut while the pod opens it is a damaged
  // bundle too, not a SIGBUS.
  const auto check = [&]() -> BundleStatus {
    if (crc32(table_, table_end - h.node_table_offset) != h.node_table_crc)
      return status(BundleError::Checksum, "node table checksum mismatch");
    if (crc32(offsets_, graph_end - h.graph_offset) != h.graph_crc) return status(BundleError::Checksum, "graph checksum mismatch");
    if (crc32(paths_, path_end - h.path_offset) != h.path_crc) return status(BundleError::Checksum, "path memory checksum mismatch");
    if (has_places) {
      const auto* vocab = reinterpret_cast<const VocabNode*>(p + place.vocabulary);
      const auto* tree = reinterpret_cast<const ChowLiuNode*>(p + place.tree);
      const auto* place_begin = reinterpret_cast<const std::uint32_t*>(p + place.place_begin);
      const auto* word_begin = reinterpret_cast<const std::uint32_t*>(p + place.word_begin);
      if (crc32(vocab, h.vocabulary_bytes) != h.vocabulary_crc) return status(BundleError::Checksum, "vocabulary checksum mismatch");
      if (crc32(tree, h.tree_bytes) != h.tree_crc) return status(BundleError::Checksum, "Chow-Liu tree checksum mismatch");
      if (crc32(place_begin, h.place_words_bytes) != h.place_words_crc)
        return status(BundleError::Checksum, "place words checksum mismatch");
      if (crc32(word_begin, h.inverted_index_bytes) != h.inverted_index_crc)
        return status(BundleError::Checksum, "inverted index checksum mismatch");
      const VocabularyView v{vocab, h.vocab_node_count, h.vocab_word_count};
      const PlaceIndexView x{h.vocab_word_count, h.node_count, tree, place_begin,
                             reinterpret_cast<const std::uint32_t*>(p + place.place_words), word_begin,
                             reinterpret_cast<const std::uint32_t*>(p + place.word_places)};
      if (const char* why = check_vocabulary(v)) return status(BundleError::Corrupt, "vocabulary: %s", why);
      if (const char* why = check_chow_liu(tree, h.vocab_word_count)) return status(BundleError::Corrupt, "Chow-Liu tree: %s", why);
      if (const char* why = check_place_index(x)) return status(BundleError::Corrupt, "place index: %s", why);
      vocabulary_ = v;
      places_ = x;
    }
    for (std::uint32_t n = 0; n < h.node_count; ++n) {
      const bundle::NodeEntry& e = table_[n];
      if (e.record_offset < sizeof h || e.record_offset + e.record_bytes > h.node_table_offset ||
          e.record_bytes < bundle::kRecordFixedBytes ||
          e.record_bytes > bundle::max_record_bytes(h.max_node_landmarks, h.max_node_patches) ||
          e.experience >= h.experience_count)
        return status(BundleError::Corrupt, "node %u: entry out of bounds", n);
      if (offsets_[n + 1] < offsets_[n]) return status(BundleError::Corrupt, "node %u: graph offsets decrease", n);
    }
    if (offsets_[0] != 0 || offsets_[h.node_count] != h.edge_count) return status(BundleError::Corrupt, "graph offsets inconsistent");
    for (std::uint32_t k = 0; k < h.edge_count; ++k)
      if (edges_[k].to >= h.node_count || std::uint8_t(edges_[k].kind) > 1 || !finite_edge(edges_[k]))
        return status(BundleError::Corrupt, "edge %u is malformed", k);
    for (std::uint32_t k = 0; k < h.path_edge_count; ++k)
      if (paths_[k].src >= h.node_count || paths_[k].dst >= h.node_count)
        return status(BundleError::Corrupt, "path edge %u names a node outside the map", k);
    return {};
  };
  BundleStatus checked;
  if (!guarded([&] { checked = check(); })) return damage_;
  if (!checked) return checked;
  // Checking touched every page; give them back so residency follows what the robot uses.
  release_pages();
  return {};
}

void MapBundle::release_pages() {
  ++paging_.releases;
  if (::madvise(map_, map_bytes_, MADV_DONTNEED) != 0) {
    ++paging_.release_failures;
    paging_.last_errno = errno;
  }
}

bool MapBundle::place_recognition(VocabularyView& vocabulary, PlaceIndexView& index) const {
  vocabulary = vocabulary_;
  index = places_;
  return !vocabulary_.empty();
}

GraphView MapBundle::graph() const { return {offsets_, edges_, offsets_ ? header_.node_count : 0}; }

std::size_t MapBundle::index_position(std::uint32_t node) const { return position_in(index_, node); }

const MapBundle::IndexEntry* MapBundle::cached(std::uint32_t node) const {
  const std::size_t at = index_position(node);
  return at < index_.size() && index_[at].node == node ? &index_[at] : nullptr;
}

const CachedNode* MapBundle::node(std::uint32_t index) const {
  const IndexEntry* e = cached(index);
  return e ? &slots_[e->slot].node : nullptr;
}

BundleStatus MapBundle::read_record(std::uint32_t n) {
  const bundle::NodeEntry& e = table_[n];
  if (auto st = read_at(e.record_offset, record_.data(), e.record_bytes); !st)
    return status(st.error, "node %u: record (%u bytes at %llu): %s", n, e.record_bytes, (unsigned long long)e.record_offset,
                  st.message);
  if (crc32(record_.data(), e.record_bytes) != e.record_crc) return status(BundleError::Checksum, "node %u: record checksum mismatch", n);
  return {};
}

BundleStatus MapBundle::load(std::uint32_t n, std::uint32_t& slot) {
  const std::uint32_t best = pick_slot(slots_, clock_);
  if (best == 0xffffffffu) return status(BundleError::Capacity, "node cache full (%u nodes)", cap_.cache_nodes);
  Slot& s = slots_[best];
  if (s.used) {  // evict
    erase_key(index_, s.node.node);
    s.used = false;
  }
  if (auto st = read_record(n); !st) return st;
  std::size_t count = 0, n_patches = 0;
  bundle::PatchRef ref;
  const char* why = "";
  if (!bundle::decode_record(record_.data(), table_[n].record_bytes, n, header_.node_count,
                             const_cast<MapLandmark*>(s.node.landmarks), cap_.max_landmarks_per_node, count, ref,
                             n_patches, why))
    return status(BundleError::Corrupt, "node %u: %s", n, why);
  s.node.node = n;
  s.node.count = std::uint32_t(count);
  s.node.patch_place = ref.place;
  s.node.T_node_place = ref.T_node_place;
  s.node.patches = nullptr;  // link_banks() points it at its place's bank
  s.node.patch_count = 0;
  s.used = true;
  s.last_used = clock_;
  insert_key(index_, n, best);
  slot = best;
  return {};
}

BundleStatus MapBundle::load_bank(std::uint32_t place, std::uint32_t referenced_by) {
  const std::uint32_t best = pick_slot(bank_slots_, clock_);
  if (best == 0xffffffffu) return status(BundleError::Capacity, "patch bank cache full (%u places)", cap_.cache_patch_banks);
  BankSlot& s = bank_slots_[best];
  if (s.used) {  // evict
    erase_key(bank_index_, s.place);
    s.used = false;
  }
  if (auto st = read_record(place); !st) return st;
  std::size_t count = 0;
  const char* why = "";
  if (!bundle::decode_record_patches(record_.data(), table_[place].record_bytes, s.patches, cap_.max_patches_per_place,
                                     count, why))
    return status(BundleError::Corrupt, "place %u: %s", place, why);
  if (count == 0)
    return status(BundleError::Corrupt, "node %u references place %u, which holds no patch detectors", referenced_by, place);
  s.place = place;
  s.count = std::uint32_t(count);
  s.used = true;
  s.last_used = clock_;
  insert_key(bank_index_, place, best);
  return {};
}

void MapBundle::link_banks() {
  for (Slot& s : slots_) {
    if (!s.used) continue;
    s.node.patches = nullptr;
    s.node.patch_count = 0;
    if (s.node.patch_place == bundle::kNoPlace) continue;
    const std::size_t at = position_in(bank_index_, s.node.patch_place);
    if (at < bank_index_.size() && bank_index_[at].node == s.node.patch_place) {
      const BankSlot& b = bank_slots_[bank_index_[at].slot];
      s.node.patches = b.patches;
      s.node.patch_count = b.count;
    }
  }
}

BundleStatus MapBundle::verify_records() {
  if (!is_open()) return status(BundleError::NotOpen, "verify with no map open");
  if (slots_.empty()) return status(BundleError::Capacity, "no cache slot to decode into");
  if (bank_slots_.empty() && header_.patch_count > 0) return status(BundleError::Capacity, "no bank slot to decode into");
  index_.clear();
  for (Slot& s : slots_) s.used = false;
  bank_index_.clear();
  for (BankSlot& s : bank_slots_) s.used = false;
  std::uint32_t patches = 0, places = 0;
  for (std::uint32_t n = 0; n < header_.node_count; ++n) {
    if (auto st = read_record(n); !st) return st;
    std::size_t count = 0, n_patches = 0;
    bundle::PatchRef ref;
    const char* why = "";
    if (!bundle::decode_record(record_.data(), table_[n].record_bytes, n, header_.node_count,
                               const_cast<MapLandmark*>(slots_[0].node.landmarks), cap_.max_landmarks_per_node, count,
                               ref, n_patches, why) ||
        (n_patches > 0 && !bundle::decode_record_patches(record_.data(), table_[n].record_bytes, bank_slots_[0].patches,
                                                         cap_.max_patches_per_place, n_patches, why)))
      return status(BundleError::Corrupt, "node %u: %s", n, why);
    patches += std::uint32_t(n_patches);
    places += n_patches > 0;
    if (ref.place != bundle::kNoPlace) {  // the place's own record is checked in its turn; its counts say whether it has a bank
      std::uint8_t fixed[bundle::kRecordFixedBytes];
      if (auto st = read_at(table_[ref.place].record_offset, fixed, sizeof fixed); !st) return st;
      std::uint16_t place_patches;
      std::memcpy(&place_patches, fixed + 6 + 2 * int(FeatureType::Patch), 2);
      if (place_patches == 0)
        return status(BundleError::Corrupt, "node %u references place %u, which holds no patch detectors", n, ref.place);
    }
  }
  if (patches != header_.patch_count || places != header_.patch_place_count)
    return status(BundleError::Corrupt, "the records hold %u patch detectors at %u places, the header says %u at %u", patches,
                  places, header_.patch_count, header_.patch_place_count);
  return {};
}

BundleStatus MapBundle::prefetch(std::uint32_t seed, const Eigen::Isometry3d& T_robot_seed, double radius_m,
                                 IVector<NodePose>* region) {
  if (!is_open()) return status(BundleError::NotOpen, "prefetch with no map open");
  if (damaged_ || file_shrank()) return damage_;
  IVector<NodePose>& out = region ? *region : region_;
  // Graph pages the search touched stay resident until dropped; dropping them now and then keeps
  // residency to the neighbourhood of the robot however far it drives (they fault back in from the
  // page cache, microseconds each).
  if (++clock_ % kDropGraphPagesEvery == 0) release_pages();
  BundleStatus result;
  if (!search_.nodes_within(graph(), seed, T_robot_seed, radius_m, out))
    result = status(BundleError::Capacity, "region around node %u exceeds %zu nodes", seed, out.capacity());
  for (const NodePose& np : out) {
    if (const IndexEntry* e = cached(np.node)) {
      slots_[e->slot].last_used = clock_;
      continue;
    }
    if (known_bad(np.node)) continue;  // reported when found
    std::uint32_t slot = 0;
    if (BundleStatus s = load(np.node, slot); !s) {
      if (s.error != BundleError::Capacity) note_record_fault(np.node, s);
      if (result.ok()) result = s;  // the first problem is reported; the rest of the region still loads
      if (s.error == BundleError::Capacity || s.error == BundleError::Io) break;
    }
  }
  // The banks of the places the region's nodes reference (a bad bank is reported once per prefetch:
  // the nodes referencing it keep no patches).
  for (const NodePose& np : out) {
    const CachedNode* c = node(np.node);
    if (!c || c->patch_place == bundle::kNoPlace) continue;
    const std::size_t at = position_in(bank_index_, c->patch_place);
    if (at < bank_index_.size() && bank_index_[at].node == c->patch_place) {
      bank_slots_[bank_index_[at].slot].last_used = clock_;
      continue;
    }
    if (known_bad(c->patch_place)) continue;
    if (BundleStatus s = load_bank(c->patch_place, np.node); !s) {
      if (s.error != BundleError::Capacity) note_record_fault(c->patch_place, s);
      if (result.ok()) result = s;
      if (s.error == BundleError::Capacity || s.error == BundleError::Io) break;
    }
  }
  link_banks();
  return result;
}

}  // namespace dub4::mapstore
