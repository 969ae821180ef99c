// dub4-place end to end on a tiny synthetic folder pair: twelve distinct textured scenes as the
// reference, the same scenes shifted by a few pixels, darker and noisier, as the query (PNG and JPEG
// mixed). With the vocabulary the repository ships, both models must find nearly every query's
// scene, and a query folder in reversed order (so that index i no longer shows scene i) must score
// near zero: the figures measure index correspondence, not just that something was matched. Exit
// codes, JSON fields, the HTML page and the refusal of a corrupt image are checked on the binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "tests/hal/log_test_util.h"
#include "tools/common/jpeg_io.h"
#include "tools/common/png_io.h"

namespace dub4 {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

constexpr int kW = 320, kH = 240, kScenes = 12;

struct ToolRun {
  int rc = -1;
  std::string out, err;
};

ToolRun run(const std::string& args) {
  TempDir tmp;
  const std::string err_path = tmp.path("stderr");
  ToolRun r;
  std::FILE* p = popen((std::string(DUB4_PLACE_TOOL) + " " + args + " 2>" + err_path).c_str(), "r");
  if (!p) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.err = test::read_text(err_path);
  return r;
}

// Scene k: a gradient with bright and dark Gaussian blobs and a few rectangles, all from seed k.
// dx, dy shift the view; gain, offset and noise change its exposure.
std::vector<std::uint8_t> scene(int k, int dx, int dy, double gain, double offset, double noise) {
  std::mt19937 rng(1000u + unsigned(k));
  std::uniform_real_distribution<double> u(0, 1);
  struct Blob {
    double x, y, s, a;
  };
  std::vector<Blob> blobs(70);
  for (Blob& b : blobs) b = {u(rng) * (kW + 40) - 20, u(rng) * (kH + 40) - 20, 2 + 9 * u(rng), (u(rng) < 0.5 ? -1 : 1) * (50 + 60 * u(rng))};
  struct Rect {
    int x0, y0, x1, y1;
    double a;
  };
  std::vector<Rect> rects(8);
  for (Rect& r : rects) {
    const int x = int(u(rng) * kW), y = int(u(rng) * kH);
    r = {x, y, x + 10 + int(40 * u(rng)), y + 10 + int(40 * u(rng)), (u(rng) < 0.5 ? -1 : 1) * 40.0};
  }
  std::mt19937 noise_rng(77u + unsigned(k));
  std::normal_distribution<double> n(0, 1);
  std::vector<std::uint8_t> px(std::size_t(kW) * kH * 3);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double sx = x + dx, sy = y + dy;
      double v = 110 + 30 * std::sin(0.01 * (k + 1) * sx) + 0.05 * sy;
      for (const Blob& b : blobs) {
        const double d2 = (sx - b.x) * (sx - b.x) + (sy - b.y) * (sy - b.y);
        if (d2 < 9 * b.s * b.s) v += b.a * std::exp(-d2 / (2 * b.s * b.s));
      }
      for (const Rect& r : rects)
        if (sx >= r.x0 && sx < r.x1 && sy >= r.y0 && sy < r.y1) v += r.a;
      v = gain * v + offset + noise * n(noise_rng);
      const std::uint8_t g = std::uint8_t(std::clamp(v, 0.0, 255.0));
      for (int c = 0; c < 3; ++c) px[(std::size_t(y) * kW + x) * 3 + c] = g;
    }
  return px;
}

// The reference (PNG) and the query (alternately JPEG and PNG) folders, written once per process.
struct Folders {
  TempDir tmp;
  std::string ref = tmp.path("ref"), query = tmp.path("query"), reversed = tmp.path("reversed");
  Folders() {
    for (const std::string& d : {ref, query, reversed}) fs::create_directories(d);
    for (int k = 0; k < kScenes; ++k) {
      char name[32];
      const auto r = scene(k, 0, 0, 1, 0, 0), q = scene(k, 7, 4, 0.8, -10, 3);
      std::snprintf(name, sizeof name, "/scene%02d.png", k);
      EXPECT_TRUE(host::write_png(ref + name, make_view<const std::uint8_t>(r.data(), kW, kH, 3)).ok);
      std::snprintf(name, sizeof name, k % 2 ? "/q%02d.jpg" : "/q%02d.png", k);
      const ConstImageU8 qv = make_view<const std::uint8_t>(q.data(), kW, kH, 3);
      EXPECT_TRUE((k % 2 ? host::write_jpeg(query + name, qv, 92) : host::write_png(query + name, qv)).ok);
      std::snprintf(name, sizeof name, "/r%02d.png", kScenes - 1 - k);
      EXPECT_TRUE(host::write_png(reversed + name, qv).ok);
    }
  }
};

const Folders& folders() {
  static const Folders f;
  return f;
}

// The number after "key": inside the object that follows "object": (the first one).
double field(const std::string& json, const std::string& object, const std::string& key) {
  const auto at = json.find("\"" + object + "\": {");
  if (at == std::string::npos) return -1;
  const auto k = json.find("\"" + key + "\": ", at);
  return k == std::string::npos ? -1 : std::atof(json.c_str() + k + key.size() + 4);
}

TEST(PlaceTool, FindsShiftedScenesAndPrintsTheFigures) {
  const Folders& f = folders();
  TempDir tmp;
  const std::string html = tmp.path("report.html");
  const ToolRun r = run("eval --ref " + f.ref + " --query " + f.query + " --tolerance 0 --html " + html + " --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* model : {"fabmap", "baseline"}) {
    const double auc = field(r.out, model, "auc"), r100 = field(r.out, model, "recall_at_100_precision"),
                 r1 = field(r.out, model, "recall_at_1");
    EXPECT_GE(r1, 10.0 / 12) << model << "\n" << r.out.substr(0, 2000);
    EXPECT_GE(auc, r1 * r1 - 1e-9) << model;  // average precision is at least recall * (precision at full recall) = r1^2
    EXPECT_LE(auc, 1.0);
    EXPECT_GE(r100, 0.0);
    EXPECT_LE(r100, r1);
    EXPECT_EQ(field(r.out, model, "queries"), kScenes);
    EXPECT_EQ(field(r.out, model, "with_true_match"), kScenes);
  }
  EXPECT_EQ(field(r.out, "ref", "images"), kScenes);
  EXPECT_EQ(field(r.out, "query", "images"), kScenes);
  EXPECT_GT(field(r.out, "ref", "mean_words"), 50);
  EXPECT_NE(r.out.find("\"curve\": [{\"threshold\": "), std::string::npos);
  EXPECT_NE(r.out.find("\"matches\": [{\"best\": "), std::string::npos);
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
  // Valid JSON, where node (the CAN tests' tool) is installed to say so.
  if (std::system("command -v node >/dev/null 2>&1") == 0) {
    const std::string json_path = tmp.path("out.json");
    std::ofstream(json_path) << r.out;
    EXPECT_EQ(std::system(("node -e 'JSON.parse(require(\"fs\").readFileSync(process.argv[1], \"utf8\"))' " + json_path).c_str()), 0);
  }
  const std::string page = test::read_text(html);
  EXPECT_NE(page.find("<!DOCTYPE html>"), std::string::npos);
  int curves = 0;
  for (auto at = page.find("class=\"pr-curve\""); at != std::string::npos; at = page.find("class=\"pr-curve\"", at + 1)) ++curves;
  EXPECT_EQ(curves, 2) << "one precision-recall curve per model";
  EXPECT_EQ(page.find("http"), std::string::npos) << "self-contained";
}

TEST(PlaceTool, ReversedQueriesScoreNearZero) {
  const Folders& f = folders();
  const ToolRun r = run("eval --ref " + f.ref + " --query " + f.reversed + " --tolerance 0 --json --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* model : {"fabmap", "baseline"}) EXPECT_LE(field(r.out, model, "recall_at_1"), 2.0 / 12) << model;
}

TEST(PlaceTool, ModelChoiceAndTextOutput) {
  const Folders& f = folders();
  const ToolRun fab = run("eval --ref " + f.ref + " --query " + f.query + " --model fabmap --json --quiet");
  ASSERT_EQ(fab.rc, 0) << fab.err;
  EXPECT_NE(fab.out.find("\"fabmap\": {"), std::string::npos);
  EXPECT_EQ(fab.out.find("\"baseline\""), std::string::npos);
  EXPECT_EQ(field(fab.out, "ref", "images"), kScenes);
  const ToolRun nb = run("eval --ref " + f.ref + " --query " + f.query + " --model naive-bayes --quiet");
  ASSERT_EQ(nb.rc, 0) << nb.err;
  EXPECT_NE(nb.out.find("baseline"), std::string::npos);
  EXPECT_NE(nb.out.find("recall_at_100_precision"), std::string::npos);
  EXPECT_EQ(nb.out.find("fabmap "), std::string::npos);
}

TEST(PlaceTool, RefusesBadInputWithAClearError) {
  const Folders& f = folders();
  TempDir tmp;
  // A corrupt image among good ones: exit 1, the message names it.
  const std::string bad = tmp.path("bad");
  fs::copy(f.query, bad);
  const std::string victim = bad + "/q03.jpg", bytes = test::read_text(victim);
  std::ofstream(victim, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 3);
  ToolRun r = run("eval --ref " + f.ref + " --query " + bad + " --json --quiet");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("q03.jpg"), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "") << "nothing on stdout when the run fails";
  // A missing folder, a folder with a stray file, a missing vocabulary: exit 1.
  r = run("eval --ref " + tmp.path("none") + " --query " + f.query + " --quiet");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("none"), std::string::npos) << r.err;
  const std::string stray = tmp.path("stray");
  fs::copy(f.ref, stray);
  test::write_text(stray + "/readme.txt", "x");
  r = run("eval --ref " + stray + " --query " + f.query + " --quiet");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("readme.txt"), std::string::npos) << r.err;
  r = run("eval --ref " + f.ref + " --query " + f.query + " --vocab " + tmp.path("no.d4voc") + " --quiet");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("no.d4voc"), std::string::npos) << r.err;
  // Bad command lines: exit 2.
  EXPECT_EQ(run("eval --ref " + f.ref + " --query " + f.query + " --model best").rc, 2);
  EXPECT_EQ(run("eval --ref " + f.ref + " --query " + f.query + " --tolerance -1").rc, 2);
  EXPECT_EQ(run("eval --query " + f.query).rc, 2);
  EXPECT_EQ(run("frobnicate").rc, 2);
  EXPECT_EQ(run("").rc, 2);
}

TEST(PlaceTool, ExportsALogAsAnImageFolder) {
  TempDir tmp;
  const std::string log = tmp.path("log");
  test::write_test_log(log, 6, 3, true, hal::FrameFormat::kCompressed);  // 2 m and more per frame
  const std::string out = tmp.path("images");
  const ToolRun r = run("export " + log + " " + out + " --spacing 0 --quiet");
  ASSERT_EQ(r.rc, 0) << r.err;
  int n = 0;
  for (const auto& e : fs::directory_iterator(out)) n += e.path().extension() == ".png";
  EXPECT_EQ(n, 6);
  EXPECT_TRUE(fs::exists(out + ".frames.txt"));
  // Into a folder that already holds files: refused.
  EXPECT_EQ(run("export " + log + " " + out + " --quiet").rc, 1);
  // Not a log.
  EXPECT_EQ(run("export " + out + " " + tmp.path("x") + " --quiet").rc, 1);
  EXPECT_EQ(run("export " + log).rc, 2);
}

}  // namespace
}  // namespace dub4
