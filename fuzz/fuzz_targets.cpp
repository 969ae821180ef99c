// The fuzz targets' bodies (fuzz_targets.h). Each writes its input where the parser reads it (a file
// in a private scratch directory: the parsers read files, as on the pod) and calls the entry point
// the tools and the pod call. Inputs that carry checksums get them recomputed first (the bundle, the
// landmark and patch BLOBs), so mutations reach the checks behind them.
#include "fuzz/fuzz_targets.h"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <vector>

#include "core/common/crc32.h"
#include "firmware/config/pod_config.h"
#include "hal/can/candump_reader.h"
#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "mapstore/bundle_format.h"
#include "mapstore/export_bundle.h"
#include "mapstore/journal_merge.h"
#include "mapstore/landmark_blob.h"
#include "mapstore/map_bundle.h"
#include "mapstore/map_db.h"
#include "mapstore/patch_blob.h"
#include "mapstore/vocabulary_file.h"

namespace dub4::fuzz {
namespace {

namespace fs = std::filesystem;

struct Scratch {
  std::string dir;
  Scratch() {
    std::error_code ec;
    const fs::path base = fs::is_directory("/dev/shm", ec) && ::access("/dev/shm", W_OK) == 0
                              ? fs::path("/dev/shm")
                              : fs::temp_directory_path();
    dir = (base / ("dub4_fuzz_" + std::to_string(::getpid()))).string();
    fs::create_directories(dir, ec);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

std::string scratch(const char* name) { return scratch_dir() + "/" + name; }

// Writes the whole input; a failure here is the harness's, not the parser's: abort loudly. `sqlite`:
// the file is a database, whose -wal, -shm and -journal files from the last input go first.
void put_file(const std::string& path, const void* data, std::size_t size, bool sqlite = false) {
  if (sqlite)
    for (const char* suffix : {"-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::size_t left = size;
  while (fd >= 0 && left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n <= 0) break;
    p += n, left -= std::size_t(n);
  }
  if (fd < 0 || left != 0 || ::close(fd) != 0) {
    std::fprintf(stderr, "fuzz: cannot write scratch file %s\n", path.c_str());
    std::abort();
  }
}

Outcome from(const hal::Status& s) { return {s.ok, s.ok ? std::string() : std::string(s.message)}; }
Outcome from(const mapstore::Result& r) { return {r.ok, r.message}; }
Outcome refused(std::string why) { return {false, std::move(why)}; }

// The two parts of an input split at the first kPartSeparator (second empty, has_second false if none).
void split(const std::uint8_t* data, std::size_t size, std::string_view& first, std::string_view& second,
           bool& has_second) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  const std::size_t at = all.find(kPartSeparator);
  has_second = at != std::string_view::npos;
  first = all.substr(0, has_second ? at + 1 : all.size());  // keeps the first part's last '\n'
  second = has_second ? all.substr(at + std::strlen(kPartSeparator)) : std::string_view();
}

// ---- hal/log ----

// From memory, as read_log_calib and read_meta parse the file's text after reading it.
Outcome calib_yml(const std::uint8_t* data, std::size_t size) {
  hal::LogCalib calib;
  return from(hal::parse_calibration_text(std::string_view(reinterpret_cast<const char*>(data), size), "calib.yml", calib));
}

Outcome meta_yml(const std::uint8_t* data, std::size_t size) {
  hal::LogMeta meta;
  return from(hal::parse_meta_text(std::string_view(reinterpret_cast<const char*>(data), size), "meta.yml", meta));
}

// The header through PnmFile::open, then, for images of at most 4 MB, the pixels through
// read_pixels: into a contiguous buffer, or a strided one (a row at a time) when the input's size is odd.
Outcome pnm(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch("frame.pnm");
  put_file(path, data, size);
  hal::PnmFile file;
  hal::Status s = file.open(path.c_str());
  if (!s) return from(s);
  const std::size_t row = std::size_t(file.width()) * std::size_t(file.channels());
  const std::size_t stride = row + (size % 2 ? 16 : 0);
  if (std::size_t(file.height()) * stride > (std::size_t(4) << 20)) return refused("image larger than the target reads");
  static std::vector<std::uint8_t> pixels;
  pixels.resize(std::size_t(file.height()) * stride);
  ImageU8 out{pixels.data(), file.width(), file.height(), file.channels(), std::ptrdiff_t(stride)};
  return from(file.read_pixels(out));
}

// times.txt, then (after a "===" line) groundtruth.txt against those times.
Outcome times_groundtruth(const std::uint8_t* data, std::size_t size) {
  std::string_view times_text, gt_text;
  bool has_gt = false;
  split(data, size, times_text, gt_text, has_gt);
  const std::string times_path = scratch("times.txt");
  put_file(times_path, times_text.data(), times_text.size());
  std::vector<double> times;
  hal::Status s = hal::read_times(times_path, times);
  if (!s || !has_gt) return from(s);
  const std::string gt_path = scratch("groundtruth.txt");
  put_file(gt_path, gt_text.data(), gt_text.size());
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> gt;
  return from(hal::read_groundtruth(gt_path, times, gt));
}

// ---- hal/can ----

// Every frame of the log through CandumpReader::receive, as the pod's log bus reads it. The reader
// must make progress: each receive consumes a line, so more receives than the input has bytes is a hang.
Outcome candump(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch("can.log");
  put_file(path, data, size);
  hal::CandumpReader reader;
  hal::Status s = reader.open(path);
  if (!s) return from(s);
  std::size_t receives = 0, frames = 0, malformed = 0;
  std::string first_error;
  for (;;) {
    hal::CanFrame frame;
    const hal::CanError e = reader.receive(frame, std::chrono::microseconds(0));
    if (++receives > size + 2) {
      std::fprintf(stderr, "fuzz: candump reader made no progress after %zu receives of a %zu-byte log\n", receives, size);
      std::abort();
    }
    if (e == hal::CanError::ok) {
      ++frames;
      if (!hal::is_valid_frame(frame)) {
        std::fprintf(stderr, "fuzz: candump reader returned an invalid frame\n");
        std::abort();
      }
      continue;
    }
    if (e == hal::CanError::malformed) {
      if (first_error.empty()) first_error = reader.last_error();
      ++malformed;
      continue;
    }
    if (e == hal::CanError::end_of_log) break;
    return refused(reader.last_error());
  }
  if (malformed) return refused(first_error);
  return {true, {}};
}

// ---- mapstore BLOBs ----

// Sets the trailing CRC-32 of a BLOB to that of everything before it.
void fix_trailing_crc(std::vector<std::uint8_t>& blob) {
  if (blob.size() < 4) return;
  const std::uint32_t crc = crc32(blob.data(), blob.size() - 4);
  std::memcpy(blob.data() + blob.size() - 4, &crc, 4);
}

// First byte even: a node's landmark BLOB (decode_landmarks); odd: a place's patch bank
// (decode_patch_bank). A BLOB that decodes must encode again and decode to as many entries.
Outcome landmark_blob(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return refused("empty input");
  std::vector<std::uint8_t> blob(data + 1, data + size);
  fix_trailing_crc(blob);
  if (data[0] % 2 == 0) {
    std::vector<mapstore::StoredLandmark> lms;
    const std::string why = mapstore::decode_landmarks(blob.data(), blob.size(), lms);
    if (!why.empty()) return refused(why);
    const std::vector<std::uint8_t> again = mapstore::encode_landmarks(lms);
    std::vector<mapstore::StoredLandmark> back;
    if (!mapstore::decode_landmarks(again.data(), again.size(), back).empty() || back.size() != lms.size()) {
      std::fprintf(stderr, "fuzz: decoded landmarks do not survive encode + decode\n");
      std::abort();
    }
    return {true, {}};
  }
  std::vector<PatchLandmark> bank;
  const std::string why = mapstore::decode_patch_bank(blob.data(), blob.size(), bank);
  if (!why.empty()) return refused(why);
  std::vector<std::uint8_t> again;
  if (const std::string e = mapstore::encode_patch_bank(bank, again); !e.empty()) {
    std::fprintf(stderr, "fuzz: a decoded patch bank does not encode: %s\n", e.c_str());
    std::abort();
  }
  std::vector<PatchLandmark> back;
  if (!mapstore::decode_patch_bank(again.data(), again.size(), back).empty() || back.size() != bank.size()) {
    std::fprintf(stderr, "fuzz: a decoded patch bank does not survive encode + decode\n");
    std::abort();
  }
  return {true, {}};
}

// ---- the pod's map bundle ----

bool in_file(std::uint64_t offset, std::uint64_t bytes, std::size_t size) {
  return offset <= size && bytes <= size - offset;
}

void put_crc(std::vector<std::uint8_t>& f, std::uint64_t offset, std::uint64_t bytes, std::uint32_t& crc) {
  if (in_file(offset, bytes, f.size())) crc = dub4::crc32(f.data() + offset, std::size_t(bytes));
}

// Recomputes every checksum a bundle carries, innermost first (records, then the node table that
// holds their CRCs, the graph, path memory, the place section and last the header), wherever the
// header's offsets and counts place them inside the file.
void fix_bundle_crcs(std::vector<std::uint8_t>& f) {
  using mapstore::bundle::Header;
  using mapstore::bundle::NodeEntry;
  if (f.size() < sizeof(Header)) return;
  Header h;
  std::memcpy(&h, f.data(), sizeof h);
  const std::uint64_t table_bytes = std::uint64_t(h.node_count) * sizeof(NodeEntry);
  for (std::uint64_t n = 0; n < h.node_count; ++n) {
    const std::uint64_t at = h.node_table_offset + n * sizeof(NodeEntry);
    if (at < h.node_table_offset || !in_file(at, sizeof(NodeEntry), f.size())) break;
    NodeEntry e;
    std::memcpy(&e, f.data() + at, sizeof e);
    put_crc(f, e.record_offset, e.record_bytes, e.record_crc);
    std::memcpy(f.data() + at, &e, sizeof e);
  }
  put_crc(f, h.node_table_offset, table_bytes, h.node_table_crc);
  put_crc(f, h.graph_offset, (std::uint64_t(h.node_count) + 1) * 4 + std::uint64_t(h.edge_count) * sizeof(GraphEdge),
          h.graph_crc);
  put_crc(f, h.path_offset, std::uint64_t(h.path_edge_count) * sizeof(mapstore::bundle::PathEdge), h.path_crc);
  if (!mapstore::bundle::place_section_fault(h)) {
    const mapstore::bundle::PlaceSectionLayout p = mapstore::bundle::place_section_layout(h);
    put_crc(f, p.vocabulary, h.vocabulary_bytes, h.vocabulary_crc);
    put_crc(f, p.tree, h.tree_bytes, h.tree_crc);
    put_crc(f, p.place_begin, h.place_words_bytes, h.place_words_crc);
    put_crc(f, p.word_begin, h.inverted_index_bytes, h.inverted_index_crc);
  }
  h.header_crc = dub4::crc32(&h, offsetof(Header, header_crc));
  std::memcpy(f.data(), &h, sizeof h);
}

// MapBundle::open (the pod's loader), then what the pod and `dub4-map verify` do with an open
// bundle: verify_records, a prefetch around node 0 and the place-recognition views.
Outcome bundle(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> file(data, data + size);
  fix_bundle_crcs(file);
  const std::string path = scratch("map.bundle");
  put_file(path, file.data(), file.size());
  static mapstore::MapBundle map(
      mapstore::BundleCapacity{.cache_nodes = 16, .max_landmarks_per_node = 512, .max_region_nodes = 64,
                               .cache_patch_banks = 4, .max_patches_per_place = 16});
  mapstore::BundleStatus s = map.open(path.c_str(), 0);
  if (!s) return refused(s.message);
  Outcome out{true, {}};
  if (mapstore::BundleStatus v = map.verify_records(); !v) out = refused(v.message);
  if (map.header().node_count > 0) {
    mapstore::BundleStatus p = map.prefetch(0, Eigen::Isometry3d::Identity(), 30.0);
    if (!p && out.accepted) out = refused(p.message);
    for (std::uint32_t n = 0; n < map.header().node_count && n < 64; ++n)
      if (const mapstore::CachedNode* c = map.node(n); c && c->count > 0 && !c->landmarks) std::abort();
  }
  VocabularyView vocabulary;
  PlaceIndexView index;
  map.place_recognition(vocabulary, index);
  map.close();
  return out;
}

// ---- the host map (SQLite) ----

// `dub4-map info` and `verify` on a file: MapDb::open, verify, then every read info makes; a map that
// verifies is exported to a bundle (export_bundle), which the pod loader must then open.
Outcome map_db(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch("host.db");
  put_file(path, data, size, true);
  mapstore::MapDb db;
  mapstore::Result r = db.open(path, false);
  if (!r) return from(r);
  const mapstore::Result verified = db.verify();
  std::vector<mapstore::ExperienceInfo> exps;
  mapstore::GraphArrays g;
  std::vector<mapstore::NodeInfo> nodes;
  std::vector<mapstore::PathEdgeInfo> paths;
  std::string value;
  std::int64_t patch_detectors = 0;
  std::vector<std::int64_t> places;
  mapstore::PlaceVocabulary vocabulary;
  bool has_vocabulary = false;
  std::vector<std::pair<std::string, std::int64_t>> sizes;
  r = db.experiences(exps);
  if (r) r = db.load_graph(g);
  if (r) r = db.nodes(nodes);
  if (r) r = db.path_edges(paths);
  for (const char* key : {"calib_hash", "calibration", "revision", "creator"})
    if (r) r = db.get_meta(key, value);
  if (r)
    for (std::size_t i = 0; i < g.node_ids.size() && i < 64 && r; ++i) {
      std::vector<mapstore::StoredLandmark> lms;
      std::vector<PatchLandmark> bank;
      r = db.landmarks(g.node_ids[i], lms);
      if (r) r = db.patch_bank(g.node_ids[i], bank);
    }
  if (r) r = db.patch_detector_count(patch_detectors);
  if (r) r = db.patch_places(places);
  if (r) r = db.vocabulary(vocabulary, has_vocabulary);
  if (r) r = db.bytes_by_table(sizes);
  if (!verified) return from(verified);
  if (!r) return from(r);
  const std::string bundle_path = scratch("export.bundle");
  mapstore::ExportReport report;
  if (mapstore::Result e = mapstore::export_bundle(db, bundle_path, report); !e) return from(e);
  static mapstore::MapBundle loader(mapstore::BundleCapacity{.cache_nodes = 4, .max_landmarks_per_node = 4096,
                                                             .max_region_nodes = 16, .cache_patch_banks = 1,
                                                             .max_patches_per_place = 4096});
  mapstore::BundleStatus s = loader.open(bundle_path.c_str(), 0);
  if (s) s = loader.verify_records();
  loader.close();
  if (!s) {
    std::fprintf(stderr, "fuzz: a map that verifies exported a bundle the pod refuses: %s\n", s.message);
    std::abort();
  }
  return {true, {}};
}

// `dub4-map merge`: the input is a journal, merged into a fresh copy of make_merge_host's map.
Outcome journal_merge(const std::uint8_t* data, std::size_t size) {
  static std::vector<std::uint8_t> host_bytes = [] {
    const std::string path = scratch("merge_host_template.db");
    std::string error;
    if (!make_merge_host(path, error)) {
      std::fprintf(stderr, "fuzz: cannot make the merge target's host map: %s\n", error.c_str());
      std::abort();
    }
    std::FILE* f = std::fopen(path.c_str(), "rb");
    std::vector<std::uint8_t> bytes;
    for (int c; f && (c = std::fgetc(f)) != EOF;) bytes.push_back(std::uint8_t(c));
    if (f) std::fclose(f);
    return bytes;
  }();
  const std::string host_path = scratch("merge_host.db");
  const std::string journal_path = scratch("journal.db");
  put_file(host_path, host_bytes.data(), host_bytes.size(), true);
  put_file(journal_path, data, size, true);
  mapstore::MapDb host;
  if (mapstore::Result r = host.open(host_path, false); !r) {
    std::fprintf(stderr, "fuzz: the merge target's host map does not open: %s\n", r.message.c_str());
    std::abort();
  }
  const mapstore::MergeReport rep = mapstore::merge_journal(host, journal_path);
  if (!rep.ok()) return refused(std::string(mapstore::merge_error_name(rep.error)) + ": " + rep.message);
  if (mapstore::Result v = host.verify(); !v) {
    std::fprintf(stderr, "fuzz: a merged journal left a host map that does not verify: %s\n", v.message.c_str());
    std::abort();
  }
  return {true, {}};
}

// ---- the pod's configuration ----

// pod.yml through load_pod_config, then (after a "===" line) one `--set NAME=VALUE` per line through
// apply_override, then validate_pod_config and the memory budget of what was accepted.
Outcome pod_yml(const std::uint8_t* data, std::size_t size) {
  std::string_view yaml, sets;
  bool has_sets = false;
  split(data, size, yaml, sets, has_sets);
  const std::string path = scratch("pod.yml");
  put_file(path, yaml.data(), yaml.size());
  config::PodConfig cfg;
  std::string error;
  if (!config::load_pod_config(path, cfg, error)) return refused(error);
  while (has_sets && !sets.empty()) {
    const std::size_t eol = sets.find('\n');
    const std::string_view line = sets.substr(0, eol);
    sets = eol == std::string_view::npos ? std::string_view() : sets.substr(eol + 1);
    if (!config::apply_override(line, cfg, error)) return refused(error);
  }
  const std::vector<std::string> problems = config::validate_pod_config(cfg);
  if (!problems.empty()) return refused(problems.front());
  (void)config::pod_memory_budget(cfg, 1241, 376);
  return {true, {}};
}

const Target kTargets[] = {
    {"calib_yml", calib_yml, "hal::parse_calibration_text (calib.yml, both models)"},
    {"meta_yml", meta_yml, "hal::parse_meta_text (meta.yml)"},
    {"pod_yml", pod_yml, "config::load_pod_config (pod.yml), apply_override (--set), validate_pod_config"},
    {"pnm", pnm, "hal::PnmFile::open, read_pixels (PGM/PPM frames)"},
    {"times_groundtruth", times_groundtruth, "hal::read_times, hal::read_groundtruth"},
    {"candump", candump, "hal::CandumpReader::receive (parse_candump_line)"},
    {"landmark_blob", landmark_blob, "mapstore::decode_landmarks, decode_patch_bank (CRC recomputed)"},
    {"bundle", bundle, "mapstore::MapBundle::open, verify_records, prefetch (CRCs recomputed)"},
    {"map_db", map_db, "mapstore::MapDb::open, verify, info's reads, export_bundle"},
    {"journal_merge", journal_merge, "mapstore::merge_journal into a fresh host map"},
};

}  // namespace

const std::string& scratch_dir() {
  static Scratch s;
  return s.dir;
}

const Target* targets(std::size_t& count) {
  count = sizeof kTargets / sizeof kTargets[0];
  return kTargets;
}

const Target* find_target(const std::string& name) {
  for (const Target& t : kTargets)
    if (name == t.name) return &t;
  return nullptr;
}

bool make_merge_host(const std::string& path, std::string& error) {
  for (const char* suffix : {"", "-wal", "-shm"}) ::unlink((path + suffix).c_str());
  mapstore::MapDb db;
  mapstore::Result r = db.open(path, true);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)kMergeCalibHash);
  if (r) r = db.set_meta("calib_hash", hex);
  for (int e = 0; r && e < 2; ++e) {
    std::int64_t exp = 0, prev = 0;
    r = db.begin_experience("host-" + std::to_string(e), "overcast", "fuzz", exp);
    for (int s = 0; r && s < 6; ++s) {
      std::int64_t id = 0;
      r = db.add_node(exp, s, 100.0 * e + s, id);
      std::vector<mapstore::StoredLandmark> lms(5);
      for (int i = 0; i < 5; ++i) {
        lms[std::size_t(i)].X = Eigen::Vector4f(0.5f * float(i), float(e), 2.0f + float(s), i % 4 ? 1.0f : 0.0f);
        lms[std::size_t(i)].type = FeatureType(i % 3);
        lms[std::size_t(i)].descriptor.brief.bits = {std::uint64_t(1000 * e + s), std::uint64_t(i), 7, 9};
      }
      if (r) r = db.put_landmarks(id, lms);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation().x() = 1.0;
      if (r && s > 0)
        r = db.add_edge(prev, id, EdgeKind::Odometry, T, Eigen::Matrix<double, 6, 6>::Identity() * 0.01);
      prev = id;
    }
    if (r) r = db.commit_experience();
  }
  if (!r) error = r.message;
  return bool(r);
}

}  // namespace dub4::fuzz
