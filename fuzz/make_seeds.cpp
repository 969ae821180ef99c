// Writes the fuzz targets' seed corpora with the project's own writers (fuzz/README.md):
//   dub4_fuzz_make_seeds OUT_DIR        (from the source tree: build/fuzz/dub4_fuzz_make_seeds fuzz/corpus)
// OUT_DIR/<target>/<name> for every target of fuzz_targets.h; each seed is a small valid input that
// its target accepts (test_fuzz_replay checks that). SQLite seeds are vacuumed to 512-byte pages to
// stay a few KB. Deterministic except the journal's uuid and the SQLite files' change counters.
#include <sqlite3.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/camera/rectification.h"
#include "core/camera/stereo_calib.h"
#include "core/place/chow_liu.h"
#include "core/place/vocabulary.h"
#include "firmware/config/pod_config.h"
#include "firmware/journal/pod_journal.h"
#include "fuzz/fuzz_targets.h"
#include "hal/can/candump_format.h"
#include "hal/log/pnm_io.h"
#include "hal/log/stereo_log.h"
#include "mapstore/export_bundle.h"
#include "mapstore/landmark_blob.h"
#include "mapstore/map_db.h"
#include "mapstore/patch_blob.h"
#include "mapstore/vocabulary_file.h"

namespace {

namespace fs = std::filesystem;
using namespace dub4;

std::string g_out;
int g_failures = 0;

void fail(const std::string& what) {
  std::fprintf(stderr, "make_seeds: %s\n", what.c_str());
  ++g_failures;
}

std::string seed_path(const char* target, const char* name) {
  const fs::path dir = fs::path(g_out) / target;
  fs::create_directories(dir);
  return (dir / name).string();
}

void put(const char* target, const char* name, const std::string& bytes) {
  std::ofstream out(seed_path(target, name), std::ios::binary);
  out << bytes;
  if (!out) fail(std::string("cannot write ") + target + "/" + name);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void check(const hal::Status& s) {
  if (!s) fail(s.message);
}
void check(const mapstore::Result& r) {
  if (!r) fail(r.message);
}

std::string scratch(const char* name) { return dub4::fuzz::scratch_dir() + "/" + name; }

// A SQLite file rewritten with 512-byte pages and no WAL, so the seed is a few KB.
std::string compact_sqlite(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) fail("cannot open " + path);
  char* err = nullptr;
  if (sqlite3_exec(db, "PRAGMA journal_mode=DELETE; PRAGMA page_size=512; VACUUM;", nullptr, nullptr, &err) != SQLITE_OK)
    fail(std::string("vacuum: ") + (err ? err : "?"));
  sqlite3_free(err);
  sqlite3_close(db);
  return slurp(path);
}

StereoCalib rectified_calib() {
  StereoCalib c;
  c.width = 24;
  c.height = 16;
  c.fx = 21.25;
  c.fy = 20.75;
  c.cx = 11.5;
  c.cy = 7.25;
  c.baseline = 0.12;
  c.T_vehicle_camera.linear() = camera_to_vehicle_axes() * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()).matrix();
  c.T_vehicle_camera.translation() = Eigen::Vector3d(1.5, -0.25, -1.3);
  c.channel_wavelength_nm = {610.0, 535.0, 465.0};
  c.invariance_alpha = invariance_alpha_from_wavelengths(465.0, 535.0, 610.0);
  return c;
}

RawStereoRig raw_rig() {
  RawStereoRig rig;
  rig.width = 94;
  rig.height = 60;
  const double s = 0.125;
  rig.left = {458.654 * s, 457.296 * s, 367.215 * s, 248.375 * s, -0.28, 0.07, 2e-4, 1e-5};
  rig.right = {457.587 * s, 456.134 * s, 379.999 * s, 255.238 * s, -0.283, 0.074, -1.2e-4, 3e-5};
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.5 * M_PI / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
  rig.T_right_left.linear() = R;
  rig.T_right_left.translation() = -R * (0.11 * Eigen::Vector3d(1.0, 0.012, -0.018).normalized());
  rig.T_vehicle_left.linear() =
      camera_to_vehicle_axes() * Eigen::AngleAxisd(0.04, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix();
  rig.T_vehicle_left.translation() = Eigen::Vector3d(0.3, -0.05, -1.2);
  return rig;
}

void yaml_seeds() {
  const std::string calib = scratch("calib.yml");
  check(hal::write_calib(calib, rectified_calib()));
  put("calib_yml", "rectified.yml", slurp(calib));
  const StereoCalib c = rectified_calib();
  check(hal::write_raw_calib(calib, raw_rig(), c.channel_wavelength_nm, c.invariance_alpha));
  put("calib_yml", "raw_stereo.yml", slurp(calib));

  hal::LogMeta m;
  m.condition = "overcast";
  m.seed = 18446744073709551557ull;
  m.world = 7;
  m.route = "town-loop-1000m";
  m.source = "dub4-sim 0.1: [town] #3";
  m.params_hash = "00ff17a9";
  m.lateral_s = {0.0, 12.5, 40.0};
  m.lateral_offset = {0.0, -0.4, 0.75};
  const std::string meta = scratch("meta.yml");
  check(hal::write_meta(meta, m));
  put("meta_yml", "sim.yml", slurp(meta));
  m = hal::LogMeta{};
  m.condition = "real";
  m.source = "kitti import";
  m.log_format = 1;
  check(hal::write_meta(meta, m));
  put("meta_yml", "format1.yml", slurp(meta));

  // pod.yml: a few keys of the table (the whole table's YAML is 18 KB), then --set lines.
  put("pod_yml", "partial.yml",
      "%YAML:1.0\n---\npod:\n  rate_hz: 16\n  start_node: -1\n  clock: virtual\nmap:\n  cache_nodes: 1024\n"
      "localiser:\n  policy: distance\n  search_radius_m: 15\nvo:\n  fast:\n    threshold: 20\n");
  put("pod_yml", "with_sets.yml",
      "%YAML:1.0\n---\npod:\n  rate_hz: 10\n===\npod.rate_hz=8\nmap.cache_nodes=600\npod.clock=virtual\n"
      "localiser.policy=path\npod.mlockall=false\n");
}

void text_seeds() {
  const std::string pgm = scratch("a.pgm"), ppm = scratch("a.ppm");
  std::vector<std::uint8_t> pixels(8 * 6 * 3);
  for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = std::uint8_t(i * 37);
  check(hal::write_pnm(pgm, ConstImageU8{pixels.data(), 8, 6, 1, 8}));
  put("pnm", "gray_8x6.pgm", slurp(pgm));
  check(hal::write_pnm(ppm, ConstImageU8{pixels.data(), 5, 4, 3, 15}));
  put("pnm", "rgb_5x4.ppm", slurp(ppm));
  put("pnm", "comments.pgm", "P5\n# made by hand\n3 # width\n2\n255\n" + std::string("abcdef"));

  put("times_groundtruth", "times_only.txt", "# seconds\n100.0\n100.05\n100.1001\n");
  put("times_groundtruth", "with_groundtruth.txt",
      "100.0\n100.05\n100.1\n===\n# t x y z qx qy qz qw\n100.0 0 0 0 0 0 0 1\n"
      "100.05 0.5 0.01 0 0 0 0.0499792 0.9987503\n100.1 1.0 0.02 -0.01 0 0 0.0998334 0.9950042\n");

  std::string log;
  char line[hal::kCandumpMaxLine];
  hal::CanFrame f;
  f.id = 0x123;
  f.len = 4;
  f.data[0] = 0xde, f.data[1] = 0xad, f.data[2] = 0xbe, f.data[3] = 0xef;
  f.timestamp_us = 1700000000123456;
  log.append(line, hal::format_candump_line(f, "can0", line));
  f.id = 0x18daf110;
  f.extended = true;
  f.len = 8;
  f.timestamp_us += 1000;
  log.append(line, hal::format_candump_line(f, "vcan1", line));
  hal::CanFrame fd;
  fd.id = 0x321;
  fd.fd = true;
  fd.brs = true;
  fd.len = 12;
  fd.timestamp_us = 1700000000200000;
  log.append(line, hal::format_candump_line(fd, "can0", line));
  if (log.empty()) fail("candump lines");
  put("candump", "three_frames.log", log);
}

std::vector<MapLandmark> landmarks(int n, int seed, bool surf) {
  std::vector<MapLandmark> v(static_cast<std::size_t>(n));
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  for (int i = 0; i < n; ++i) {
    MapLandmark& l = v[std::size_t(i)];
    l.X = Eigen::Vector4f(0.5f * float(i) - 1.0f, float(seed % 7) * 0.3f, 2.0f + 0.25f * float(i % 7), i % 5 ? 1.0f : 0.0f);
    if (l.X.w() == 0) l.X.head<3>().normalize();
    l.type = surf ? (i % 2 ? FeatureType::SurfGray : FeatureType::SurfInvariant) : FeatureType(i % 2);
    if (surf) {
      SurfDescriptor d;
      for (auto& x : d.v) x = std::int8_t(int(rng() % 255) - 127);
      l.descriptor = d;
    } else {
      l.descriptor.brief.bits = {std::uint64_t(seed) << 32 | std::uint64_t(i), ~std::uint64_t(i), 31, 7};
    }
  }
  return v;
}

PatchLandmark patch(int k) {
  PatchLandmark p;
  p.X = Eigen::Vector4f(1.0f + float(k), -0.5f, 6.0f, 1.0f);
  p.detector.cells_w = 2;
  p.detector.cells_h = 2;
  p.detector.scale = 0.01f;
  p.detector.bias = -0.5f;
  for (int i = 0; i < p.detector.weight_count(); ++i) p.detector.w[std::size_t(i)] = std::int8_t(i * 7 - 60);
  return p;
}

mapstore::PlaceVocabulary vocabulary() {
  std::mt19937 rng(5);
  std::vector<SurfDescriptor> d(120);
  for (auto& s : d)
    for (auto& x : s.v) x = std::int8_t(int(rng() % 255) - 127);
  VocabularyParams p;
  p.branching = 3;
  p.depth = 2;
  p.iterations = 4;
  p.seed = 5;
  mapstore::PlaceVocabulary out;
  out.vocabulary = train_vocabulary(d.data(), d.size(), p);
  std::vector<std::vector<std::uint32_t>> bags(30);
  std::vector<std::uint32_t> words(20);
  for (auto& bag : bags) {
    std::vector<SurfDescriptor> pick;
    for (int k = 0; k < 20; ++k) pick.push_back(d[rng() % d.size()]);
    bag.assign(words.begin(), words.begin() + quantise_words(out.view(), pick.data(), int(pick.size()), words.data()));
  }
  out.tree = learn_chow_liu(bags, out.vocabulary.word_count);
  out.provenance = "fuzz seed vocabulary";
  return out;
}

// A host map of one experience of 3 nodes (BRIEF and SURF landmarks, a place with a patch bank that
// the other nodes reference), with a vocabulary when `with_vocabulary`.
bool host_map(const std::string& path, bool with_vocabulary) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
  mapstore::MapDb db;
  mapstore::Result r = db.open(path, true);
  if (r) r = db.set_meta("calib_hash", "00c0ffee12345678");
  std::int64_t exp = 0;
  std::vector<std::int64_t> ids;
  if (r) r = db.begin_experience("seed-0", "overcast", "make_seeds", exp);
  for (int s = 0; r && s < 3; ++s) {
    std::int64_t id = 0;
    r = db.add_node(exp, s, 10.0 + s, id);
    if (r) r = db.put_landmarks(id, landmarks(4, s, s != 1));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation().x() = 1.0;
    if (r && s > 0) r = db.add_edge(ids.back(), id, EdgeKind::Odometry, T, Eigen::Matrix<double, 6, 6>::Identity() * 0.01);
    ids.push_back(id);
  }
  if (r) r = db.put_patch_bank(ids[0], {patch(0), patch(1)});
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().x() = -1.0;
  if (r) r = db.put_patch_ref(ids[1], ids[0], T);
  if (r && with_vocabulary) r = db.put_vocabulary(vocabulary());
  if (r) r = db.commit_experience();
  if (r) r = db.add_path("seed-path", {{0, ids[0], ids[1], 10.5}, {0, ids[1], ids[2], 11.5}}, exp);
  check(r);
  return bool(r);
}

void map_seeds() {
  // Byte 0 picks the decoder (fuzz_targets.h): even, landmarks; odd, a patch bank.
  const auto selected = [](char selector, const std::vector<std::uint8_t>& blob) {
    std::string s(1, selector);
    s.append(reinterpret_cast<const char*>(blob.data()), blob.size());
    return s;
  };
  put("landmark_blob", "brief.bin", selected('\0', mapstore::encode_landmarks(landmarks(3, 1, false))));
  put("landmark_blob", "surf.bin", selected('\0', mapstore::encode_landmarks(landmarks(2, 2, true))));
  std::vector<std::uint8_t> bank;
  if (const std::string e = mapstore::encode_patch_bank({patch(0), patch(1)}, bank); !e.empty()) fail(e);
  put("landmark_blob", "patch_bank.bin", selected('\1', bank));

  for (bool with_vocabulary : {false, true}) {
    const std::string db = scratch(with_vocabulary ? "host_v.db" : "host.db");
    if (!host_map(db, with_vocabulary)) continue;
    const std::string bundle = scratch("seed.bundle");
    mapstore::ExportReport rep;
    {
      mapstore::MapDb map;
      mapstore::Result r = map.open(db, false);
      if (r) r = mapstore::export_bundle(map, bundle, rep);
      check(r);
    }
    put("bundle", with_vocabulary ? "places.bundle" : "no_places.bundle", slurp(bundle));
    put("map_db", with_vocabulary ? "vocabulary.db" : "plain.db", compact_sqlite(db));
  }
}

void journal_seeds() {
  const std::string host = scratch("merge_host.db");
  std::string error;
  if (!dub4::fuzz::make_merge_host(host, error)) return fail(error);
  mapstore::MapDb db;
  if (!db.open(host, false)) return fail("merge host");
  const std::uint64_t revision = std::uint64_t(db.revision());
  const std::string path = scratch("journal.db");
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
  journal::JournalCapacity cap;
  cap.max_pending_experiences = 2;
  cap.max_nodes_per_experience = 8;
  cap.max_landmarks_per_node = 16;
  cap.max_landmarks_per_experience = 64;
  cap.max_path_edges = 16;
  cap.sqlite_heap_bytes = 0;
  {
    journal::PodJournal j(cap);
    check(j.open(path, revision, dub4::fuzz::kMergeCalibHash, "pod-seed"));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.8, 0.3, 0.0);
    const Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Identity() * 2e-3;
    if (!j.begin_experience({0, 2}, T, C, 10.0, "night")) fail("begin_experience");
    for (int k = 0; k < 3; ++k) {
      const std::vector<MapLandmark> lms = landmarks(3, 10 + k, false);
      if (!j.add_node(10.0 + k, T, C, lms.data(), std::uint32_t(lms.size()))) fail("add_node");
    }
    journal::NodeRef last;
    j.last_node(last);
    if (!j.end_experience(true, {1, 4}, T, C)) fail("end_experience");
    if (!j.add_path_edge({0, 1}, {0, 2}, 9.5) || !j.add_path_edge({0, 2}, journal::journal_node(0, 0), 10.0) ||
        !j.add_path_edge(last, {1, 4}, 13.0))
      fail("add_path_edge");
    j.close();
  }
  put("journal_merge", "one_experience.db", compact_sqlite(path));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: dub4_fuzz_make_seeds OUT_DIR   (fuzz/corpus)\n");
    return 2;
  }
  g_out = argv[1];
  yaml_seeds();
  text_seeds();
  map_seeds();
  journal_seeds();
  if (g_failures) return 1;
  std::printf("make_seeds: corpora written to %s\n", g_out.c_str());
  return 0;
}
