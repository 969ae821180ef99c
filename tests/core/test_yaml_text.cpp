// The YAML subset reader (core/common/yaml_text.h): what our files use reads back exactly; the
// inputs that hung, aborted or crashed OpenCV's reader (issue 14) are refused with a line and column;
// every prefix and many mutations of real files end in a result or an error, quickly.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <string>

#include "core/common/yaml_text.h"

namespace dub4::yaml {
namespace {

const char kCalib[] =
    "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
    "   data: [ 4.9275678842066645e+02, 0., 3.1950000000000000e+02, 0.,\n"
    "       4.9275678842066645e+02, 2.3950000000000000e+02, 0., 0., 1. ]\n"
    "baseline: 2.3999999999999999e-01\nchannel_wavelength_nm: [ 620., 540., 470. ]\n"
    "invariance_alpha: 4.6419753086419763e-01\n";

const char kMeta[] =
    "%YAML:1.0\n---\ncondition: night\nseed: \"13\"\nworld: 0\nroute: town-0-loop-1000m\nsource: dub4-sim 2\n"
    "params_hash: \"0d5b6075132a29fb\"\nlateral_s: [ 0., 5., 10. ]\nlateral_offset: [ -1.1921771423409440e+00,\n"
    "    -8.9805079013305700e-01,\n    -5.6675447093024134e-01 ]\nlog_format: 2\n";

Document parsed(std::string_view text) {
  Document doc;
  std::string error;
  EXPECT_TRUE(parse(text, doc, error)) << error << "\n" << text;
  return doc;
}

std::string refusal(std::string_view text, const Limits& limits = {}) {
  Document doc;
  std::string error;
  EXPECT_FALSE(parse(text, doc, error, limits)) << text;
  return error;
}

TEST(YamlText, ReadsOpenCvCalibration) {
  const Document doc = parsed(kCalib);
  const Node& root = doc.root();
  ASSERT_EQ(root.kind, Kind::map);
  EXPECT_EQ(root.size, 6u);
  long long width = 0;
  ASSERT_TRUE(as_integer(*doc.find(root, "image_width"), width));
  EXPECT_EQ(width, 640);
  const Node* K = doc.find(root, "K");
  ASSERT_TRUE(K);
  EXPECT_EQ(K->kind, Kind::map);
  EXPECT_EQ(K->tag, "opencv-matrix");
  EXPECT_EQ(doc.find(*K, "dt")->text, "d");
  const Node* data = doc.find(*K, "data");
  ASSERT_EQ(data->kind, Kind::seq);
  ASSERT_EQ(data->size, 9u);
  std::vector<double> v;
  for (const Node* c = doc.first(*data); c; c = doc.next(*c)) {
    double x = 0;
    ASSERT_TRUE(as_number(*c, x)) << c->text;
    v.push_back(x);
  }
  EXPECT_EQ(v[0], 4.9275678842066645e+02);
  EXPECT_EQ(v[8], 1.0);
  EXPECT_EQ(doc.find(root, "channel_wavelength_nm")->size, 3u);
}

TEST(YamlText, ReadsMetaStringsAndNumbers) {
  const Document doc = parsed(kMeta);
  const Node& root = doc.root();
  const Node* seed = doc.find(root, "seed");
  EXPECT_TRUE(seed->quoted);
  EXPECT_EQ(seed->text, "13");
  EXPECT_FALSE(is_integer(*seed));  // quoted: a string
  EXPECT_EQ(doc.find(root, "source")->text, "dub4-sim 2");
  EXPECT_EQ(doc.find(root, "lateral_offset")->size, 3u);
  EXPECT_EQ(describe(*doc.find(root, "world")), "the integer 0");
  EXPECT_EQ(describe(*doc.find(root, "route")), "the string 'town-0-loop-1000m'");
  EXPECT_EQ(describe(*doc.find(root, "lateral_s")), "a sequence");
  EXPECT_EQ(doc.find(root, "log_format")->line, 13);
  EXPECT_EQ(doc.find(root, "log_format")->column, 1);
}

TEST(YamlText, ReadsTheSubset) {
  const Document doc = parsed(
      "%YAML 1.2\n# comment\n---\n"
      "a:\n  b:\n    c: 1  # trailing\n  d: 'it''s'\n"
      "e: \"tab\\there \\\"q\\\" \\x41\"\n"
      "f:\n- 1\n- [2, 3]\n- k: v\n  k2: v2\n- - x\n  - y\n"
      "g: {x: 1, y: [a, b], z: {}}\n"
      "h:\n"
      "i: []\n"
      "\"quoted key\": plain value with spaces\n"
      "j:\n  scalar on the next line\n"
      "url: http://x.y/z#not-a-comment\n"
      "...\n# after the end\n");
  const Node& r = doc.root();
  EXPECT_EQ(doc.find(*doc.find(*doc.find(r, "a"), "b"), "c")->text, "1");
  EXPECT_EQ(doc.find(*doc.find(r, "a"), "d")->text, "it's");
  EXPECT_EQ(doc.find(r, "e")->text, "tab\there \"q\" A");
  const Node* f = doc.find(r, "f");
  ASSERT_EQ(f->kind, Kind::seq);
  ASSERT_EQ(f->size, 4u);
  const Node* f2 = doc.next(*doc.first(*f));
  EXPECT_EQ(f2->kind, Kind::seq);
  const Node* f3 = doc.next(*f2);
  ASSERT_EQ(f3->kind, Kind::map);
  EXPECT_EQ(doc.find(*f3, "k2")->text, "v2");
  const Node* f4 = doc.next(*f3);
  EXPECT_EQ(f4->kind, Kind::seq);
  EXPECT_EQ(f4->size, 2u);
  const Node* g = doc.find(r, "g");
  EXPECT_EQ(g->size, 3u);
  EXPECT_EQ(doc.find(*g, "y")->size, 2u);
  EXPECT_EQ(doc.find(*g, "z")->kind, Kind::map);
  EXPECT_EQ(doc.find(r, "h")->kind, Kind::null);
  EXPECT_EQ(doc.find(r, "i")->size, 0u);
  EXPECT_EQ(doc.find(r, "quoted key")->text, "plain value with spaces");
  EXPECT_EQ(doc.find(r, "j")->text, "scalar on the next line");
  EXPECT_EQ(doc.find(r, "url")->text, "http://x.y/z#not-a-comment");
}

TEST(YamlText, CrLfLineEnds) {
  const Document doc = parsed("%YAML:1.0\r\n---\r\na: 1\r\nb: [1,\r\n  2]\r\n");
  EXPECT_EQ(doc.find(doc.root(), "b")->size, 2u);
}

TEST(YamlText, NumbersAsOpenCvWritesThem) {
  const struct {
    const char* text;
    double value;
  } cases[] = {{"0.", 0}, {"1.", 1}, {".5", 0.5}, {"-1.2000000000000000e-01", -0.12}, {"+3", 3}, {"5.0e+09", 5e9},
               {"4.9406564584124654e-324", 4.9406564584124654e-324}};
  for (const auto& c : cases) {
    Node n;
    n.kind = Kind::scalar;
    n.text = c.text;
    double v = -1;
    EXPECT_TRUE(as_number(n, v)) << c.text;
    EXPECT_EQ(v, c.value) << c.text;
  }
  for (const char* special : {".Inf", "-.inf", ".Nan", "1e999"}) {
    Node n;
    n.kind = Kind::scalar;
    n.text = special;
    double v = 0;
    EXPECT_TRUE(as_number(n, v)) << special;
    EXPECT_FALSE(std::isfinite(v)) << special;
  }
  for (const char* not_number : {"", "1.2.3", "e5", "1e", "0x10", "inf", "nan", "1,5", ".", "-", "12abc"}) {
    Node n;
    n.kind = Kind::scalar;
    n.text = not_number;
    EXPECT_FALSE(is_number(n)) << not_number;
  }
  Node n;
  n.kind = Kind::scalar;
  for (const char* not_integer : {"010", "1.0", "1e3", "9223372036854775808", "0x1"}) {
    n.text = not_integer;
    EXPECT_FALSE(is_integer(n)) << not_integer;
  }
  n.text = "-9223372036854775808";
  long long v = 0;
  EXPECT_TRUE(as_integer(n, v));
  EXPECT_EQ(v, std::numeric_limits<long long>::min());
}

// Issue 14's three finds against OpenCV 4.6's reader, each refused here at once.
TEST(YamlText, Issue14LengthErrorInputIsRefused) {
  // 16 bytes: OpenCV's parseKey scanned back over the indentation of an empty key and built a string
  // of negative length (std::length_error, uncaught: SIGABRT).
  const std::string text = "%YAML:1.\n a:d\n :";
  ASSERT_EQ(text.size(), 16u);
  EXPECT_NE(refusal(text).find("line 1"), std::string::npos);  // "%YAML:1." has no minor version
  EXPECT_NE(refusal("%YAML:1.0\n a:d\n :").find("line 3, column 2"), std::string::npos) << refusal("%YAML:1.0\n a:d\n :");
  EXPECT_NE(refusal("%YAML:1.0\n---\na: 1\n  : 2\n").find("line 4"), std::string::npos);
}

TEST(YamlText, Issue14HangInputIsRefused) {
  // 52 bytes: OpenCV's base64 reader of !!binary looped for ever.
  const std::string text = "%YAML:1.\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n";
  const auto start = std::chrono::steady_clock::now();
  EXPECT_NE(refusal(text).find("line 1"), std::string::npos);
  // With a valid header it is a tagged plain string (which no reader of ours takes for a map).
  const Document doc = parsed("%YAML:1.0\n!!binary ., 15., 20., 25., 30., 35., 40. ]\n");
  EXPECT_EQ(doc.root().kind, Kind::scalar);
  EXPECT_EQ(doc.root().tag, "binary");
  EXPECT_NE(refusal("%YAML:1.0\n---\na: !!binary |\n  ZHQ6aQ==\n").find("block scalars"), std::string::npos);
  // Bounded generously (the QEMU suite runs 10-40x slower): a hang never ends at all.
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(30));
}

TEST(YamlText, Issue14DeepNestingIsRefusedWithoutRecursion) {
  const std::string flow = "%YAML:1.0\n---\na: " + std::string(40000, '[') + "\n";
  EXPECT_NE(refusal(flow).find("nested deeper than 32 levels"), std::string::npos) << refusal(flow);
  std::string block = "%YAML:1.0\n---\n";
  for (int d = 0; d < 100; ++d) block += std::string(std::size_t(d), ' ') + "k:\n";
  EXPECT_NE(refusal(block).find("line 35, column 33: nested deeper than 32 levels"), std::string::npos) << refusal(block);
  std::string dashes = "%YAML:1.0\n---\n";
  for (int d = 0; d < 40000; ++d) dashes += "- ";
  EXPECT_NE(refusal(dashes + "x\n").find("nested deeper"), std::string::npos);
  // Within the limit, nesting reads.
  Limits deep;
  deep.max_depth = 1000;
  Document doc;
  std::string error;
  EXPECT_TRUE(parse("%YAML:1.0\n---\na: " + std::string(999, '[') + std::string(999, ']') + "\n", doc, error, deep))
      << error;
}

TEST(YamlText, SizeAndNodeCountAreBounded) {
  Limits small;
  small.max_bytes = 64;
  EXPECT_NE(refusal(std::string(kCalib), small).find("larger than the 64 bytes"), std::string::npos);
  Limits few;
  few.max_nodes = 10;
  EXPECT_NE(refusal(kCalib, few).find("more than 10 values"), std::string::npos);
}

TEST(YamlText, RefusalsNameLineAndColumn) {
  const struct {
    const char* text;
    const char* mentions;
  } cases[] = {
      {"", "line 1, column 1: the first line must be %YAML:1.0"},
      {"a: 1\n", "first line must be %YAML:1.0"},
      {"%YAML:2.0\na: 1\n", "first line must be %YAML:1.0"},
      {"%YAML:1.0\n%TAG ! x\n", "line 2, column 1: only the %YAML directive"},
      {"%YAML:1.0\n---\na: 1\n---\nb: 2\n", "line 4, column 1: a second document"},
      {"%YAML:1.0\n---\na: &x 1\n", "line 3, column 4: anchors and aliases"},
      {"%YAML:1.0\n---\na: *x\n", "anchors and aliases"},
      {"%YAML:1.0\n---\na: |\n  text\n", "block scalars"},
      {"%YAML:1.0\n---\n? a\n", "line 3, column 1: complex keys"},
      {"%YAML:1.0\n---\na: 1\na: 2\n", "line 4, column 1: duplicate key 'a'"},
      {"%YAML:1.0\n---\ng: {x: 1, x: 2}\n", "duplicate key 'x'"},
      {"%YAML:1.0\n---\na:\n\tb: 1\n", "line 4, column 1: tabs are not allowed in indentation"},
      {"%YAML:1.0\n---\na: 1\rb: 2\n", "carriage return"},
      {"%YAML:1.0\n---\na: \"open\n", "line 3, column 4: a quoted string must end on its line"},
      {"%YAML:1.0\n---\na: \"\\q\"\n", "unknown escape"},
      {"%YAML:1.0\n---\na: [1, 2\n", "line 3, column 4: '[' is never closed"},
      {"%YAML:1.0\n---\na: [1, 2}\n", "expected ',' or ']'"},
      {"%YAML:1.0\n---\na: [1,, 2]\n", "an empty entry"},
      {"%YAML:1.0\n---\na: {b}\n", "expected 'key: value' in the flow map"},
      {"%YAML:1.0\n---\na: [1,\n2]\n", "line 4, column 1: a flow collection's lines must be indented"},
      {"%YAML:1.0\n---\na: b: c\n", "a map value must start on the line after its key"},
      {"%YAML:1.0\n---\na: - b\n", "a sequence must start on the line after its key"},
      {"%YAML:1.0\n---\na:\n  b: 1\n c: 2\n", "line 5, column 2: bad indentation"},
      {"%YAML:1.0\n---\na: 1\n  b: 2\n", "line 4, column 3: bad indentation"},
      {"%YAML:1.0\n---\n  a: 1\nb: 2\n", "less indented than the document's top level"},
      {"%YAML:1.0\n---\na: [1] x\n", "unexpected 'x' after the value"},
      {"%YAML:1.0\n---\n- 1\nb: 2\n", "expected '- '"},
      {"%YAML:1.0\n---\na: 1\n...\nb: 2\n", "content after the document's end"},
      {"%YAML:1.0\n--- a\n", "content after '---'"},
      {"%YAML:1.0\n---\n: 1\n", "an empty key"},
      {"%YAML:1.0\n---\na: ,b\n", "cannot start with ','"},
      {"%YAML:1.0\n---\na: !! 1\n", "an empty tag"},
  };
  for (const auto& c : cases) {
    const std::string error = refusal(c.text);
    EXPECT_NE(error.find(c.mentions), std::string::npos) << c.text << " -> " << error;
  }
  // A NUL inside the text (std::string, not a C string).
  const std::string nul = std::string("%YAML:1.0\n---\na: 1") + '\0' + "\n";
  EXPECT_NE(refusal(nul).find("line 3, column 5: control character 0x00"), std::string::npos);
}

TEST(YamlText, EmptyDocumentsHaveANullRoot) {
  EXPECT_EQ(parsed("%YAML:1.0\n---\n").root().kind, Kind::null);
  EXPECT_EQ(parsed("%YAML:1.0\n").root().kind, Kind::null);
  EXPECT_EQ(parsed("%YAML:1.0\n---\n- 1\n- 2\n").root().kind, Kind::seq);
  EXPECT_EQ(parsed("%YAML:1.0\n---\nplain\n").root().kind, Kind::scalar);
}

// Every prefix and every one-byte change of a real file ends in a document or an error, quickly.
TEST(YamlText, PrefixesAndMutationsTerminate) {
  const auto start = std::chrono::steady_clock::now();
  for (const std::string& text : {std::string(kCalib), std::string(kMeta)}) {
    for (std::size_t n = 0; n <= text.size(); ++n) {
      Document doc;
      std::string error;
      if (!parse(std::string_view(text).substr(0, n), doc, error)) {
        EXPECT_FALSE(error.empty());
      }
    }
    std::mt19937 rng(14);
    const char bytes[] = "[]{}:,-'\"#!&*|>?%@` \n\t\r\\0x.e";
    for (int k = 0; k < 20000; ++k) {
      std::string m = text;
      for (int e = 0; e < 3; ++e) {
        const std::size_t p = rng() % m.size();
        switch (rng() % 3) {
          case 0: m[p] = bytes[rng() % (sizeof bytes - 1)]; break;
          case 1: m.insert(p, 1, bytes[rng() % (sizeof bytes - 1)]); break;
          default: m.erase(p, 1 + rng() % 4); break;
        }
      }
      Document doc;
      std::string error;
      if (!parse(m, doc, error)) {
        EXPECT_EQ(error.rfind("line ", 0), 0u) << error;
      }
    }
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));  // native: 0.15 s
}

}  // namespace
}  // namespace dub4::yaml
