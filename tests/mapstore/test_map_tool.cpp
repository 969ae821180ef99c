// dub4-map end to end: build a map from a rendered log, inspect and verify it; crash safety: SIGKILL
// while an experience is being written leaves every completed experience intact; and the
// place-recognition vocabulary from training to the map and its bundle.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include <fstream>
#include <map>
#include <sstream>

#include <sqlite3.h>

#include "hal/log/stereo_log.h"
#include "mapstore/map_bundle.h"
#include "mapstore/map_db.h"
#include "mapstore/vocabulary_file.h"
#include "tools/common/png_io.h"
#include "tools/sim/render_log.h"

namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("dub4_maptool_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

std::string render(const std::string& name, double metres, std::uint64_t seed, const std::string& condition = "overcast") {
  dub4::sim::RenderRequest r;
  r.condition = condition;
  r.length_m = metres;
  r.seed = seed;
  r.out_dir = scratch(name);
  dub4::sim::RenderResult res;
  EXPECT_TRUE(dub4::sim::render_log(r, res).ok);
  return r.out_dir;
}

int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

// Runs a command, returning its exit status and what it wrote to stdout and stderr.
int run_capture(const std::string& cmd, std::string& out) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  out.clear();
  for (std::size_t got; (got = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, got);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string read_file(const std::string& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  std::string s;
  char buf[65536];
  for (std::size_t got; f && (got = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, got);
  if (f) std::fclose(f);
  return s;
}

// T_world_vehicle of every frame from a log's groundtruth.txt, by timestamp.
std::map<long, Eigen::Isometry3d> ground_truth(const std::string& log) {
  std::map<long, Eigen::Isometry3d> out;
  std::ifstream f(log + "/groundtruth.txt");
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double t, x, y, z, qx, qy, qz, qw;
    is >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, z);
    out[std::lround(t * 1e6)] = T;
  }
  return out;
}

}  // namespace

TEST(MapTool, BuildsAnExperiencePerLogAndVerifies) {
  const std::string log = render("a", 30, 1), db = scratch("a.db");
  ASSERT_EQ(run(std::string(DUB4_MAP_TOOL) + " build " + log + " --map " + db), 0);
  dub4::mapstore::MapDb m;
  ASSERT_TRUE(m.open(db, false).ok);
  dub4::mapstore::GraphArrays g;
  ASSERT_TRUE(m.load_graph(g).ok);
  EXPECT_NEAR(double(g.node_ids.size()), 30.0, 4.0);  // one node per metre
  EXPECT_EQ(g.edges.size(), 2 * (g.node_ids.size() - 1));
  EXPECT_EQ(run(std::string(DUB4_MAP_TOOL) + " verify " + db), 0);
  EXPECT_NE(run(std::string(DUB4_MAP_TOOL) + " verify " + db + ".missing"), 0);
  // info --json names the counts and the bytes the benchmarks rely on.
  FILE* p = popen((std::string(DUB4_MAP_TOOL) + " info " + db + " --json").c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[4096] = {0};
  const std::size_t got = std::fread(buf, 1, sizeof buf - 1, p);
  EXPECT_EQ(pclose(p), 0);
  const std::string json(buf, got);
  for (const char* key : {"\"experiences\": 1", "\"nodes\"", "\"edges\"", "\"landmarks\"", "\"bytes\"", "\"landmarks\": ",
                          "\"patch_detectors\": ", "\"patch_places\": "})
    EXPECT_NE(json.find(key), std::string::npos) << key << " missing in " << json;
  fs::remove_all(log);
  fs::remove(db);
}

TEST(MapTool, KilledWhileWritingKeepsEveryCompletedExperience) {
  const std::string first = render("k1", 15, 2), second = render("k2", 120, 3), db = scratch("k.db");
  ASSERT_EQ(run(std::string(DUB4_MAP_TOOL) + " build " + first + " --map " + db), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    execl(DUB4_MAP_TOOL, DUB4_MAP_TOOL, "build", second.c_str(), "--map", db.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // well inside the second experience
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the build finished before it could be killed";
  dub4::mapstore::MapDb m;
  ASSERT_TRUE(m.open(db, false).ok);
  std::vector<dub4::mapstore::ExperienceInfo> exps;
  ASSERT_TRUE(m.experiences(exps).ok);
  ASSERT_EQ(exps.size(), 1u);
  EXPECT_EQ(exps[0].source, first);
  EXPECT_TRUE(m.verify().ok);
  fs::remove_all(first);
  fs::remove_all(second);
  fs::remove(db);
}

// A second traverse in another condition joins the first through loop closures the tool finds by
// itself (no ground truth is given to it); we check each closure against the renderer's ground truth.
// Then the map exports to a bundle the pod loader opens, and bad input is refused without damage.
TEST(MapTool, ClosesLoopsBetweenConditionsAndExportsABundle) {
  const std::string a = render("ca", 40, 4), b = render("cb", 40, 5, "sunny-afternoon"), db = scratch("c.db"),
                    bundle = scratch("c.dub4map");
  std::string out;
  ASSERT_EQ(run_capture(std::string(DUB4_MAP_TOOL) + " build " + a + " " + b + " --map " + db, out), 0) << out;
  {
    dub4::mapstore::MapDb m;
    ASSERT_TRUE(m.open(db, false).ok);
    std::vector<dub4::mapstore::NodeInfo> nodes;
    std::vector<dub4::mapstore::ExperienceInfo> exps;
    ASSERT_TRUE(m.nodes(nodes).ok && m.experiences(exps).ok);
    ASSERT_EQ(exps.size(), 2u);
    const std::map<std::int64_t, std::map<long, Eigen::Isometry3d>> truth = {{exps[0].id, ground_truth(a)},
                                                                            {exps[1].id, ground_truth(b)}};
    std::map<std::int64_t, dub4::mapstore::NodeInfo> by_id;
    for (const auto& n : nodes) by_id[n.id] = n;
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open_v2(db.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(raw, "SELECT src, dst, transform FROM edges WHERE kind = 1", -1, &st, nullptr);
    int closures = 0, within_10cm = 0;
    const int second_nodes = int(std::count_if(nodes.begin(), nodes.end(), [&](const auto& n) { return n.experience == exps[1].id; }));
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto& s = by_id.at(sqlite3_column_int64(st, 0));
      const auto& d = by_id.at(sqlite3_column_int64(st, 1));
      EXPECT_EQ(s.experience, exps[1].id);
      EXPECT_EQ(d.experience, exps[0].id);
      double tf[12];
      std::memcpy(tf, sqlite3_column_blob(st, 2), sizeof tf);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) T.matrix()(r, c) = tf[r * 4 + c];
      const Eigen::Isometry3d gt = truth.at(s.experience).at(std::lround(s.timestamp * 1e6)).inverse() *
                                   truth.at(d.experience).at(std::lround(d.timestamp * 1e6));
      const double err = (gt.inverse() * T).translation().norm();
      ++closures;
      within_10cm += err < 0.10;
      EXPECT_LT(err, 0.5) << "closure " << s.id << " -> " << d.id;
    }
    sqlite3_finalize(st);
    sqlite3_close(raw);
    EXPECT_GE(closures, second_nodes * 3 / 4) << out;
    EXPECT_GE(within_10cm, closures * 9 / 10);
  }
  ASSERT_EQ(run_capture(std::string(DUB4_MAP_TOOL) + " export " + db + " --out " + bundle, out), 0) << out;
  EXPECT_NE(out.find("bytes per metre per experience"), std::string::npos) << out;
  dub4::mapstore::MapBundle pod({256, 2000, 4096});
  const auto opened = pod.open(bundle.c_str(), 0);
  ASSERT_TRUE(opened.ok()) << opened.message;
  EXPECT_EQ(pod.header().experience_count, 2u);
  EXPECT_EQ(pod.header().map_revision, 2u);
  EXPECT_EQ(run(std::string(DUB4_MAP_TOOL) + " verify " + bundle), 0);
  ASSERT_EQ(run_capture(std::string(DUB4_MAP_TOOL) + " info " + bundle + " --json", out), 0);
  EXPECT_NE(out.find("\"loop_closures\": "), std::string::npos) << out;
  EXPECT_NE(out.find("\"patch_detectors\": "), std::string::npos) << out;
  EXPECT_NE(out.find("\"patch_places\": "), std::string::npos) << out;
  for (const char* key : {"\"format_version\": 4", "\"vocabulary_bytes\": ", "\"tree_bytes\": ", "\"place_words_bytes\": ",
                          "\"inverted_index_bytes\": "})
    EXPECT_NE(out.find(key), std::string::npos) << key << " missing in " << out;

  // A log from another camera is refused: named, non-zero exit, the map unchanged.
  const std::string other = render("co", 8, 6);
  {
    std::string calib = read_file(other + "/calib.yml");
    const auto at = calib.find("baseline:");
    ASSERT_NE(at, std::string::npos);
    calib.replace(at, calib.find('\n', at) - at, "baseline: 0.30");  // another stereo rig
    std::ofstream(other + "/calib.yml", std::ios::trunc) << calib;
  }
  const std::string before = read_file(db);
  EXPECT_NE(run_capture(std::string(DUB4_MAP_TOOL) + " build " + other + " --map " + db, out), 0);
  EXPECT_NE(out.find("calibration mismatch"), std::string::npos) << out;
  EXPECT_EQ(run(std::string(DUB4_MAP_TOOL) + " verify " + db), 0);

  // A corrupt database or bundle: a message naming the problem, non-zero exit, nothing overwritten.
  const std::string good_bundle = read_file(bundle), bad_db = scratch("bad.db"), bad_bundle = scratch("bad.dub4map");
  std::ofstream(bad_db, std::ios::binary) << std::string(8192, 'x');
  EXPECT_NE(run_capture(std::string(DUB4_MAP_TOOL) + " export " + bad_db + " --out " + bundle, out), 0);
  EXPECT_NE(out.find("not"), std::string::npos) << out;
  EXPECT_EQ(read_file(bundle), good_bundle) << "a failed export must not replace the bundle";
  std::string damaged = good_bundle;
  damaged[damaged.size() / 2] = char(damaged[damaged.size() / 2] ^ 0x40);
  std::ofstream(bad_bundle, std::ios::binary) << damaged;
  EXPECT_NE(run_capture(std::string(DUB4_MAP_TOOL) + " verify " + bad_bundle, out), 0);
  EXPECT_NE(out.find("checksum"), std::string::npos) << out;
  std::ofstream(bad_bundle, std::ios::binary | std::ios::trunc) << good_bundle.substr(0, good_bundle.size() - 100);
  EXPECT_NE(run_capture(std::string(DUB4_MAP_TOOL) + " info " + bad_bundle, out), 0);
  EXPECT_NE(out.find("header says"), std::string::npos) << out;
  for (const auto& p : {a, b, other}) fs::remove_all(p);
  for (const auto& p : {db, bundle, bad_db, bad_bundle}) fs::remove(p);
}

// dub4-map vocab trains on a map's SURF landmarks; build --vocab gives a map that vocabulary (with or
// without a log), the export carries it as the bundle's place recognition, and a damaged vocabulary
// file is refused before anything is built.
TEST(MapTool, TrainsAVocabularyThatTheMapAndItsBundleCarry) {
  const std::string log = render("v", 25, 7), db = scratch("v.db"), voc = scratch("v.d4voc"), again = scratch("v2.d4voc"),
                    bundle = scratch("v.dub4map"), plain = scratch("plain.db"), plain_bundle = scratch("plain.dub4map");
  const std::string tool = DUB4_MAP_TOOL;
  std::string out;
  ASSERT_EQ(run_capture(tool + " build " + log + " --cues surf-gray,surf-inv --vocab none --map " + db, out), 0) << out;
  ASSERT_EQ(run_capture(tool + " vocab --out " + voc + " --branching 4 --depth 3 " + db, out), 0) << out;
  EXPECT_NE(out.find(" words ("), std::string::npos) << out;
  EXPECT_NE(out.find("SURF descriptors"), std::string::npos) << out;
  ASSERT_EQ(run_capture(tool + " vocab --out " + again + " --branching 4 --depth 3 " + db, out), 0) << out;
  EXPECT_EQ(read_file(voc), read_file(again)) << "the same maps give the same file";
  dub4::mapstore::PlaceVocabulary v;
  const auto r = dub4::mapstore::read_vocabulary_file(voc, v);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_GT(v.vocabulary.word_count, 32u);
  EXPECT_LE(v.vocabulary.word_count, 64u);
  EXPECT_NE(v.provenance.find(db), std::string::npos) << v.provenance;
  EXPECT_NE(v.provenance.find(log), std::string::npos) << v.provenance;
  EXPECT_EQ(run(tool + " verify " + voc), 0);
  ASSERT_EQ(run_capture(tool + " info " + voc + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"words\": " + std::to_string(v.vocabulary.word_count)), std::string::npos) << out;

  // The map built without one takes it with no log; its bundle then has place recognition.
  ASSERT_EQ(run_capture(tool + " info " + db + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_words\": 0"), std::string::npos) << out;
  ASSERT_EQ(run_capture(tool + " build --map " + db + " --vocab " + voc, out), 0) << out;
  ASSERT_EQ(run_capture(tool + " info " + db + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_words\": " + std::to_string(v.vocabulary.word_count)), std::string::npos) << out;
  EXPECT_NE(out.find("\"experiences\": 1"), std::string::npos) << out;
  EXPECT_EQ(run(tool + " verify " + db), 0);
  ASSERT_EQ(run_capture(tool + " export " + db + " --out " + bundle, out), 0) << out;
  EXPECT_NE(out.find("place recognition: " + std::to_string(v.vocabulary.word_count) + " words"), std::string::npos) << out;
  ASSERT_EQ(run_capture(tool + " info " + bundle + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_bytes\": " + std::to_string(v.vocabulary.nodes.size() * 80)), std::string::npos) << out;
  EXPECT_NE(out.find("\"tree_bytes\": " + std::to_string(v.vocabulary.word_count * 16)), std::string::npos) << out;
  {
    dub4::mapstore::MapBundle pod({64, 2000, 512});
    const auto opened = pod.open(bundle.c_str(), 0);
    ASSERT_TRUE(opened.ok()) << opened.message;
    dub4::VocabularyView view;
    dub4::PlaceIndexView index;
    ASSERT_TRUE(pod.place_recognition(view, index));
    EXPECT_EQ(index.word_count, v.vocabulary.word_count);
    EXPECT_EQ(index.place_count, pod.header().node_count);
    // Every node's words are there: a node holds far more SURF landmarks than the vocabulary has words.
    EXPECT_GT(pod.header().place_word_count, pod.header().node_count * 16u);
  }

  // A map that has a vocabulary keeps it when a build names none (the default is the shipped one);
  // a --vocab named replaces it.
  ASSERT_EQ(run_capture(tool + " build " + log + " --cues surf-gray --map " + db, out), 0) << out;
  ASSERT_EQ(run_capture(tool + " info " + db + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_words\": " + std::to_string(v.vocabulary.word_count) + ","), std::string::npos) << out;
  EXPECT_NE(out.find("\"experiences\": 2"), std::string::npos) << out;
  dub4::mapstore::PlaceVocabulary shipped;
  ASSERT_TRUE(dub4::mapstore::read_vocabulary_file(DUB4_SOURCE_DIR "/mapstore/data/town-w9.d4voc", shipped).ok);
  ASSERT_EQ(run_capture(tool + " build --map " + db + " --vocab " DUB4_SOURCE_DIR "/mapstore/data/town-w9.d4voc", out), 0) << out;
  EXPECT_NE(out.find("replaced the map's vocabulary"), std::string::npos) << out;
  ASSERT_EQ(run_capture(tool + " info " + db + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_words\": " + std::to_string(shipped.vocabulary.word_count) + ","), std::string::npos) << out;

  // A damaged vocabulary is refused, named, before anything is built; without a log and --vocab,
  // build is a usage error.
  {
    std::string damaged = read_file(voc);
    damaged[200] = char(damaged[200] ^ 0x08);
    std::ofstream(again, std::ios::binary | std::ios::trunc) << damaged;
  }
  EXPECT_NE(run_capture(tool + " build " + log + " --map " + plain + " --vocab " + again, out), 0);
  EXPECT_NE(out.find(again + ": vocabulary nodes checksum mismatch"), std::string::npos) << out;
  EXPECT_NE(out.find("nothing built"), std::string::npos) << out;
  EXPECT_EQ(run_capture(tool + " build --map " + plain, out), 2) << out;
  // A map without a vocabulary exports without place recognition.
  ASSERT_EQ(run_capture(tool + " build " + log + " --cues surf-gray --vocab none --map " + plain, out), 0) << out;
  ASSERT_EQ(run_capture(tool + " export " + plain + " --out " + plain_bundle, out), 0) << out;
  EXPECT_NE(out.find("no place recognition"), std::string::npos) << out;
  ASSERT_EQ(run_capture(tool + " info " + plain_bundle + " --json", out), 0) << out;
  EXPECT_NE(out.find("\"vocabulary_bytes\": 0, \"tree_bytes\": 0, \"place_words_bytes\": 0, \"inverted_index_bytes\": 0"),
            std::string::npos)
      << out;
  fs::remove_all(log);
  for (const auto& p : {db, voc, again, bundle, plain, plain_bundle}) fs::remove(p);
}

// Issue 14, "the host map can lie to verify", through the tool: each case the probe found.
namespace {

std::string bytes_of(const std::string& p) { return read_file(p); }

void sql(const std::string& path, const std::string& text) {
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(raw, text.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "") << " in " << text;
  sqlite3_free(err);
  sqlite3_close(raw);
}

// A small exportable map made with MapDb: one experience, n nodes 1 m apart.
void small_map(const std::string& path, int n) {
  dub4::mapstore::MapDb db;
  ASSERT_TRUE(db.open(path, true).ok);
  ASSERT_TRUE(db.set_meta("calib_hash", "1234abcd5678ef00").ok);
  std::int64_t exp = 0, prev = 0;
  ASSERT_TRUE(db.begin_experience("e1", "overcast", "test", exp).ok);
  for (int i = 0; i < n; ++i) {
    std::int64_t id = 0;
    ASSERT_TRUE(db.add_node(exp, i, i * 0.1, id).ok);
    std::vector<dub4::mapstore::StoredLandmark> lms(5);
    for (int k = 0; k < 5; ++k) {
      lms[std::size_t(k)].X = Eigen::Vector4f(float(k), float(i), 2.f, 1.f);
      lms[std::size_t(k)].descriptor.brief.bits = {std::uint64_t(k + i), 1, 2, 3};
    }
    ASSERT_TRUE(db.put_landmarks(id, lms).ok);
    if (i) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation().x() = 1;
      ASSERT_TRUE(db.add_edge(prev, id, dub4::EdgeKind::Odometry, T, Eigen::Matrix<double, 6, 6>::Identity() * 0.01).ok);
    }
    prev = id;
  }
  ASSERT_TRUE(db.commit_experience().ok);
}

bool exited(int rc) { return rc == 0 || rc == 1; }  // run_capture: -1 for a signal (a crash)

}  // namespace

// Found: an empty or 1-byte file verifies ok and is rewritten into an empty map; a foreign SQLite
// file is switched to WAL; a database with none of dub4's tables verifies ok.
TEST(MapToolHardening, VerifyInfoAndExportRefuseFilesThatAreNotMapsAndNeverModifyThem) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string empty = scratch("empty.db"), one = scratch("one.db"), foreign = scratch("foreign.db"),
                    bare = scratch("bare.db"), out = scratch("out.dub4map");
  std::ofstream(empty, std::ios::binary) << "";
  std::ofstream(one, std::ios::binary) << "x";
  sql(foreign, "CREATE TABLE people (name TEXT); INSERT INTO people VALUES ('someone');");
  sql(bare, "PRAGMA user_version = 4;");  // a version, none of the tables
  for (const std::string& f : {empty, one, foreign, bare}) {
    const std::string before = bytes_of(f);
    std::string text;
    for (const char* cmd : {" verify ", " info "}) {
      EXPECT_NE(run_capture(tool + cmd + f, text), 0) << cmd << f << ": " << text;
      EXPECT_NE(text.find("not a dub4 map"), std::string::npos) << cmd << f << ": " << text;
    }
    EXPECT_NE(run_capture(tool + " export " + f + " --out " + out, text), 0) << text;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(bytes_of(f), before) << f << " was modified";
    EXPECT_FALSE(fs::exists(f + "-wal")) << f;
  }
  EXPECT_EQ(bytes_of(foreign)[18], 1) << "the foreign file was switched to WAL";
  for (const auto& f : {empty, one, foreign, bare}) fs::remove(f);
}

// Found: edge transforms with 1e300, NaN or non-rotation matrices pass verify and export, and export
// then replaced a good bundle with one the pod refuses.
TEST(MapToolHardening, BadEdgeValuesFailVerifyAndExportNeverReplacesAGoodBundle) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string db = scratch("edges.db"), bundle = scratch("edges.dub4map");
  small_map(db, 6);
  std::string text;
  ASSERT_EQ(run_capture(tool + " export " + db + " --out " + bundle, text), 0) << text;
  const std::string good = bytes_of(bundle);
  const char* edits[][2] = {
      {"1e300", "translation"}, {"nan", "not finite"}, {"2", "rotation is not orthonormal"}};
  for (const auto& e : edits) {
    fs::remove(db);
    small_map(db, 6);
    // The first edge's t_x (or R00) rewritten, its checksum recomputed: only the value checks can tell.
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT id, src, dst, kind, transform, covariance FROM edges ORDER BY id LIMIT 1", -1, &st, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    const std::int64_t id = sqlite3_column_int64(st, 0), src = sqlite3_column_int64(st, 1), dst = sqlite3_column_int64(st, 2);
    const int kind = sqlite3_column_int(st, 3);
    double tf[12], cv[36];
    std::memcpy(tf, sqlite3_column_blob(st, 4), sizeof tf);
    std::memcpy(cv, sqlite3_column_blob(st, 5), sizeof cv);
    sqlite3_finalize(st);
    if (std::string(e[0]) == "2") tf[0] = 2;
    else tf[3] = std::strtod(e[0], nullptr);
    ASSERT_EQ(sqlite3_prepare_v2(raw, "UPDATE edges SET transform = ?, crc = ? WHERE id = ?", -1, &st, nullptr), SQLITE_OK);
    sqlite3_bind_blob(st, 1, tf, sizeof tf, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 2, std::int64_t(dub4::mapstore::edge_crc(src, dst, kind, tf, cv)));
    sqlite3_bind_int64(st, 3, id);
    ASSERT_EQ(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    sqlite3_close(raw);
    EXPECT_NE(run_capture(tool + " verify " + db, text), 0) << e[0] << ": " << text;
    EXPECT_NE(text.find(e[1]), std::string::npos) << e[0] << ": " << text;
    EXPECT_NE(run_capture(tool + " export " + db + " --out " + bundle, text), 0) << e[0] << ": " << text;
    EXPECT_NE(text.find(e[1]), std::string::npos) << e[0] << ": " << text;
    EXPECT_EQ(bytes_of(bundle), good) << e[0] << ": the good bundle was replaced";
    EXPECT_EQ(run(tool + " verify " + bundle), 0);
  }
  fs::remove(db);
  fs::remove(bundle);
}

// Found: NULL text columns crash info, export, build and merge (strlen of NULL).
TEST(MapToolHardening, NullTextColumnsDoNotCrashInfoOrExport) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string db = scratch("nulls.db"), bundle = scratch("nulls.dub4map");
  small_map(db, 4);
  // NULLs written while the columns were nullable, then the schema text put back as it was.
  sql(db,
      "CREATE TABLE saved AS SELECT name, sql FROM sqlite_master WHERE name IN ('experiences', 'map_meta');"
      "PRAGMA writable_schema = ON;"
      "UPDATE sqlite_master SET sql = replace(sql, 'NOT NULL', '') WHERE name IN ('experiences', 'map_meta');");
  sql(db, "UPDATE experiences SET uuid = NULL, conditions = NULL, source = NULL, cues = NULL;"
          "UPDATE map_meta SET value = NULL WHERE key = 'revision';");
  sql(db,
      "PRAGMA writable_schema = ON;"
      "UPDATE sqlite_master SET sql = (SELECT sql FROM saved WHERE saved.name = sqlite_master.name) "
      "WHERE name IN ('experiences', 'map_meta');");
  sql(db, "DROP TABLE saved;");
  std::string text;
  int rc = run_capture(tool + " info " + db, text);
  EXPECT_TRUE(exited(rc)) << "info crashed: " << text;
  EXPECT_NE(rc, 0) << text;
  EXPECT_NE(text.find("no uuid"), std::string::npos) << text;
  rc = run_capture(tool + " export " + db + " --out " + bundle, text);
  EXPECT_TRUE(exited(rc)) << "export crashed: " << text;
  EXPECT_NE(rc, 0) << text;
  EXPECT_FALSE(fs::exists(bundle));
  rc = run_capture(tool + " verify " + db, text);
  EXPECT_EQ(rc, 1) << text;
  EXPECT_NE(text.find("NULL"), std::string::npos) << text;
  fs::remove(db);
}

// Found: failed SQLite steps are ignored in info, which then reports wrong counts.
TEST(MapToolHardening, InfoReportsAFailedStepInsteadOfWrongCounts) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string db = scratch("pages.db");
  small_map(db, 600);
  sql(db, "PRAGMA journal_mode = DELETE;");
  std::int64_t page = 0, page_size = 0;
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "SELECT pageno, pgsize FROM dbstat WHERE name = 'nodes' AND pagetype = 'leaf' "
                                      "ORDER BY path DESC LIMIT 1",
                                 -1, &st, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    page = sqlite3_column_int64(st, 0);
    page_size = sqlite3_column_int64(st, 1);
    sqlite3_finalize(st);
    sqlite3_close(raw);
  }
  {
    std::fstream f(db, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp((page - 1) * page_size);
    const std::string garbage(std::size_t(page_size), '\xA5');
    f.write(garbage.data(), std::streamsize(garbage.size()));
  }
  std::string text;
  const int rc = run_capture(tool + " info " + db + " --json", text);
  EXPECT_EQ(rc, 1) << "info reported: " << text;
  EXPECT_NE(text.find("malformed"), std::string::npos) << text;
  EXPECT_EQ(text.find("\"nodes\""), std::string::npos) << "counts printed: " << text;
  fs::remove(db);
}

// Found: `dub4-map build` commits an experience of 1 node when VO failed on 39 of 40 frames, with rc
// 0 and no warning. Below the minimum (--min-nodes, --min-tracked) it is refused, nothing committed;
// above it, the failures are reported.
TEST(MapToolHardening, BuildRefusesAnExperienceVoBarelyTrackedAndWarnsOfFailures) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string log = render("vofail", 8, 21), blank = scratch("vofail-blank"), db = scratch("vofail.db");
  int frames = 0;
  {  // every frame after the first black: VO finds nothing to track
    const dub4::host::PngDecoder png;
    dub4::hal::StereoLogReader in;
    ASSERT_TRUE(dub4::hal::StereoLogReader::open(log, in, &png).ok);
    const dub4::StereoCalib& c = in.calib();
    std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * in.channels()), r(l.size());
    const dub4::ImageU8 lv = dub4::make_view(l.data(), c.width, c.height, in.channels()),
                        rv = dub4::make_view(r.data(), c.width, c.height, in.channels());
    dub4::hal::StereoLogWriter wr;
    ASSERT_TRUE(wr.open(blank, c, in.meta()).ok);
    frames = in.frame_count();
    for (int k = 0; k < frames; ++k) {
      ASSERT_TRUE(in.read_frame(k, lv, rv).ok);
      if (k > 0) std::fill(l.begin(), l.end(), 0), std::fill(r.begin(), r.end(), 0);
      ASSERT_TRUE(wr.write_frame(in.time(k), dub4::as_const(lv), dub4::as_const(rv), nullptr).ok);
    }
    ASSERT_TRUE(wr.commit().ok);
  }
  ASSERT_GE(frames, 20);
  std::string text;
  EXPECT_EQ(run_capture(tool + " build " + blank + " --map " + db + " --vocab none", text), 1) << text;
  const std::string failed = "VO failed on " + std::to_string(frames - 1) + " of " + std::to_string(frames - 1);
  EXPECT_NE(text.find(failed), std::string::npos) << text;
  EXPECT_NE(text.find("experience not written"), std::string::npos) << text;
  {
    dub4::mapstore::MapDb m;
    ASSERT_TRUE(m.open_read_only(db).ok);
    std::vector<dub4::mapstore::ExperienceInfo> exps;
    ASSERT_TRUE(m.experiences(exps).ok);
    EXPECT_TRUE(exps.empty()) << "an experience was committed";
  }
  // With the minimum lowered it is written, and the failures are said.
  EXPECT_EQ(run_capture(tool + " build " + blank + " --map " + db + " --vocab none --min-nodes 1 --min-tracked 0", text), 0)
      << text;
  EXPECT_NE(text.find("warning"), std::string::npos) << text;
  EXPECT_NE(text.find(failed), std::string::npos) << text;
  // A good log builds without a warning.
  EXPECT_EQ(run_capture(tool + " build " + log + " --map " + db + " --vocab none", text), 0) << text;
  EXPECT_EQ(text.find("warning"), std::string::npos) << text;
  for (const auto& p : {log, blank}) fs::remove_all(p);
  fs::remove(db);
}

// A map of an older schema is read as it is by info and verify (read-only: not migrated), which say so.
TEST(MapToolHardening, InfoAndVerifyReadAnOlderSchemaAsItIsAndSaySo) {
  const std::string tool = DUB4_MAP_TOOL;
  const std::string db = scratch("schema4.db");
  small_map(db, 5);
  sql(db, "ALTER TABLE edges DROP COLUMN crc; PRAGMA user_version = 4;");
  const std::string before = bytes_of(db);
  std::string text;
  ASSERT_EQ(run_capture(tool + " verify " + db, text), 0) << text;
  EXPECT_NE(text.find("note: schema 4, older than this build's"), std::string::npos) << text;
  ASSERT_EQ(run_capture(tool + " info " + db, text), 0) << text;
  EXPECT_NE(text.find("5 nodes, 4 edges"), std::string::npos) << text;
  EXPECT_NE(text.find("schema 4, older"), std::string::npos) << text;
  ASSERT_EQ(run_capture(tool + " info " + db + " --json", text), 0) << text;
  EXPECT_NE(text.find("\"schema_version\": 4"), std::string::npos) << text;
  EXPECT_EQ(bytes_of(db), before) << "a read-only command migrated the map";
  fs::remove(db);
}
