// dub4-map end to end: build a map from a rendered log, inspect and verify it; crash safety: SIGKILL
// while an experience is being written leaves every completed experience intact; and the
// place-recognition vocabulary from training to the map and its bundle.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <fstream>
#include <map>
#include <sstream>

#include <sqlite3.h>

#include "mapstore/map_bundle.h"
#include "mapstore/map_db.h"
#include "mapstore/vocabulary_file.h"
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
