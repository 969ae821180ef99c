#pragma once
// A small YAML subset reader for dub4's own files (calib.yml, meta.yml, pod.yml, EuRoC's sensor.yaml),
// robust by construction against untrusted input (issue 14: OpenCV's FileStorage reader hung on a
// 52-byte file, threw std::length_error on a 16-byte one and overflowed the stack at 40 000 levels).
//
// Why here (core/common): it is a pure function from an in-memory buffer to a tree, with no file I/O,
// threads or platform code, so it meets core's rules; hal (calib.yml, meta.yml), firmware/config
// (pod.yml) and the host tools all link dub4_core already, so one implementation serves all of them
// without a new dependency edge between hal and firmware. Callers read the file (bounded by
// Limits::max_bytes) and hand the text in. docs/HARDENING.md has the reasons and the subset.
//
// Robust by construction:
//   - bounded: the text's size, the nesting depth and the node count are checked (Limits) before
//     anything grows beyond them;
//   - no recursion: block structure is an indentation stack, flow collections an explicit stack, so
//     depth costs heap bounded by Limits, never the call stack; destroying a Document is a flat loop;
//   - always terminates: every step of the scanner consumes input or ends the parse;
//   - no exceptions escape parse() (an allocation failure is reported as an error too);
//   - every error names its line and column: "line L, column C: what".
//
// The subset (what OpenCV's writer and our tools produce, and what EuRoC ships):
//   - the first line is the directive %YAML:1.x or %YAML 1.x; then an optional "---"; one document,
//     optionally ended by "...";
//   - block maps "key: value" (plain or quoted keys), block sequences "- value" (also "- key: v" and
//     "key:" followed by "- ..." at the key's indentation); spaces only for indentation;
//   - flow sequences [a, b] and maps {k: v}, nested, spanning lines (more indented than their key);
//   - scalars: plain (one line), 'single' ('' escapes) and "double" quoted (\\ \" \' \/ \n \r \t \0
//     \xHH escapes), one line each;
//   - tags such as !!opencv-matrix are kept on the node (Node::tag, without the "!!"); comments "#".
// Refused with an error: anchors and aliases, block scalars (| >), complex keys (?), multi-line
// plain or quoted scalars, other directives, a second document, duplicate keys in one map, tabs in
// indentation, control characters (other than tab, LF, CR before LF).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace dub4::yaml {

struct Limits {
  std::size_t max_bytes = std::size_t(4) << 20;  // larger texts are refused before parsing
  int max_depth = 32;                            // open collections at once (block and flow)
  std::size_t max_nodes = std::size_t(1) << 17;  // every scalar, map and sequence counts one
};

enum class Kind : std::uint8_t { null, scalar, map, seq };

struct Node {
  Kind kind = Kind::null;
  bool quoted = false;  // scalars: written in quotes, so always a string, never a number or bool
  int line = 0, column = 0;  // 1-based, where the node starts (a map entry: where its key starts)
  std::string key;           // the key when the node is a map entry
  std::string text;          // scalars: the value (quotes removed, escapes decoded)
  std::string tag;           // e.g. "opencv-matrix" for !!opencv-matrix; empty when none
  std::uint32_t first_child = 0, next_sibling = 0, last_child = 0;  // indices + 1; 0: none
  std::uint32_t size = 0;                                             // children of a map or seq
};

class Document {
 public:
  const Node& root() const { return nodes_[0]; }
  // The map entry with this key, or nullptr (also when `map` is not a map).
  const Node* find(const Node& map, std::string_view key) const;
  // Children in order: for (const Node* c = doc.first(n); c; c = doc.next(*c)).
  const Node* first(const Node& n) const { return n.first_child ? &nodes_[n.first_child - 1] : nullptr; }
  const Node* next(const Node& n) const { return n.next_sibling ? &nodes_[n.next_sibling - 1] : nullptr; }
  std::size_t node_count() const { return nodes_.size(); }

 private:
  friend class Parser;
  std::vector<Node> nodes_ = std::vector<Node>(1);  // [0] is the root
};

// Parses text onto out (replaced). false with "line L, column C: what" (or "N bytes: ..." for the
// size) in error; never throws.
bool parse(std::string_view text, Document& out, std::string& error, const Limits& limits = {});

// Scalar interpretation, YAML 1.1 style as OpenCV reads it, for unquoted scalars only.
// An integer: [+-]?digits (no leading zeros but "0", no hex or octal), fitting in 64 bits.
bool is_integer(const Node& n);
bool as_integer(const Node& n, long long& out);
// A number: an integer, a decimal or exponent form ("1.", ".5", "4.9e+02"), or .inf/.nan forms.
bool is_number(const Node& n);
bool as_number(const Node& n, double& out);
// The number as std::from_chars reads it ("+" dropped, ".inf" -> "inf"), "" when not a number.
std::string number_text(const Node& n);
// What the node is, for messages: "the integer 5", "the number 2.5", "the string 'x'", "a map", ...
std::string describe(const Node& n);

}  // namespace dub4::yaml
