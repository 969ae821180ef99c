// Same parameters give a byte-identical log; a different traverse seed gives a different one.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <map>

#include "sim_test_util.h"
#include "tools/sim/render_log.h"

namespace fs = std::filesystem;
using namespace dub4::sim;

namespace {

std::map<std::string, std::string> read_tree(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    files[fs::relative(e.path(), dir).string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

RenderRequest small_request(const std::string& condition, std::uint64_t seed, const std::string& out) {
  RenderRequest r;
  r.condition = condition;
  r.length_m = 4;
  r.seed = seed;
  r.out_dir = out;
  return r;
}

}  // namespace

TEST(SimDeterminism, SameSeedGivesByteIdenticalLog) {
  for (const char* cond : {"sunny-morning", "rain", "night"}) {
    const std::string a = simtest::temp_dir(std::string("det_a_") + cond), b = simtest::temp_dir(std::string("det_b_") + cond);
    RenderResult ra, rb;
    ASSERT_TRUE(render_log(small_request(cond, 7, a), ra)) << cond;
    ASSERT_TRUE(render_log(small_request(cond, 7, b), rb)) << cond;
    ASSERT_GT(ra.frames, 3);
    const auto fa = read_tree(a), fb = read_tree(b);
    ASSERT_EQ(fa.size(), fb.size());
    ASSERT_GE(fa.size(), std::size_t(2 * ra.frames + 4));  // images, calib, meta, times, ground truth
    for (const auto& [name, bytes] : fa) {
      ASSERT_TRUE(fb.count(name)) << name;
      EXPECT_TRUE(bytes == fb.at(name)) << cond << ": " << name << " differs";
    }
    fs::remove_all(a);
    fs::remove_all(b);
  }
}

TEST(SimDeterminism, OtherSeedGivesOtherTraverseSameTown) {
  const std::string a = simtest::temp_dir("seed_a"), b = simtest::temp_dir("seed_b");
  RenderResult ra, rb;
  ASSERT_TRUE(render_log(small_request("overcast", 1, a), ra));
  ASSERT_TRUE(render_log(small_request("overcast", 2, b), rb));
  const auto fa = read_tree(a), fb = read_tree(b);
  EXPECT_NE(fa.at("left/000000.ppm"), fb.at("left/000000.ppm"));
  EXPECT_NE(fa.at("groundtruth.txt"), fb.at("groundtruth.txt"));
  EXPECT_EQ(fa.at("calib.yml"), fb.at("calib.yml"));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(SimDeterminism, RenderedLogIsCachedByParameters) {
  const std::string a = simtest::temp_dir("cache");
  RenderResult r1, r2, r3;
  ASSERT_TRUE(render_log(small_request("overcast", 3, a), r1));
  EXPECT_FALSE(r1.cached);
  ASSERT_TRUE(render_log(small_request("overcast", 3, a), r2));
  EXPECT_TRUE(r2.cached);
  EXPECT_EQ(r2.frames, r1.frames);
  ASSERT_TRUE(render_log(small_request("fog", 3, a), r3));  // other parameters: rendered anew
  EXPECT_FALSE(r3.cached);
  fs::remove_all(a);
}
