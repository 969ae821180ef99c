// dub4-map end to end: build a map from a rendered log, inspect and verify it; and crash safety:
// SIGKILL while an experience is being written leaves every completed experience intact.
#include <gtest/gtest.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "mapstore/map_db.h"
#include "tools/sim/render_log.h"

namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) {
  const auto p = fs::temp_directory_path() / ("dub4_maptool_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

std::string render(const std::string& name, double metres, std::uint64_t seed) {
  dub4::sim::RenderRequest r;
  r.length_m = metres;
  r.seed = seed;
  r.out_dir = scratch(name);
  dub4::sim::RenderResult res;
  EXPECT_TRUE(dub4::sim::render_log(r, res).ok);
  return r.out_dir;
}

int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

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
  for (const char* key : {"\"experiences\": 1", "\"nodes\"", "\"edges\"", "\"landmarks\"", "\"bytes\"", "\"landmarks\": "})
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
