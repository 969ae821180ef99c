// The YAML subset reader (yaml_text.h). One pass over the text: an indentation stack for block
// collections and an explicit stack for flow collections, so nothing recurses. Every loop consumes at
// least one byte or ends the parse, so it terminates in O(text) steps (duplicate keys: O(n log n)).
#include "core/common/yaml_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <new>
#include <utility>

namespace dub4::yaml {

class Parser {
 public:
  Parser(std::string_view text, Document& doc, std::string& error, const Limits& limits)
      : s_(text), doc_(doc), error_(error), limits_(limits) {}

  bool run();

 private:
  struct Block {
    std::uint32_t node;  // index + 1
    int indent;          // column - 1 of its entries
    bool is_seq;
  };
  struct Flow {
    std::uint32_t node;   // the collection
    std::uint32_t entry;  // maps: the entry whose value comes next
    bool is_map;
    int state;
    int line, column;  // of the opening bracket
  };
  enum FlowState { kValueOrEnd, kCommaOrEnd, kKeyOrEnd, kColon, kMapValue };

  std::string_view s_;
  Document& doc_;
  std::string& error_;
  const Limits& limits_;
  std::size_t i_ = 0, line_start_ = 0;
  int line_ = 1;
  std::vector<Block> blocks_;
  std::vector<Flow> flows_;
  bool pending_ = false;  // the last entry's value starts on a following line (or is null)
  std::uint32_t pending_node_ = 0;
  int pending_indent_ = 0;
  bool pending_in_map_ = false;
  bool root_done_ = false;

  int column() const { return int(i_ - line_start_) + 1; }
  int column_of(std::size_t p) const { return int(p - line_start_) + 1; }
  char at(std::size_t p) const { return p < s_.size() ? s_[p] : '\0'; }
  bool eol(std::size_t p) const { return p >= s_.size() || s_[p] == '\n' || s_[p] == '\r'; }
  bool space(std::size_t p) const { return p < s_.size() && (s_[p] == ' ' || s_[p] == '\t'); }
  bool blank_or_eol(std::size_t p) const { return eol(p) || space(p); }
  // '#' starts a comment at a line's start or after a blank.
  bool comment(std::size_t p) const { return at(p) == '#' && (p == line_start_ || space(p - 1)); }
  bool dash_entry(std::size_t p) const { return at(p) == '-' && blank_or_eol(p + 1); }
  Node& node(std::uint32_t id) { return doc_.nodes_[id - 1]; }

  bool fail(int line, int col, const std::string& what) {
    error_ = "line " + std::to_string(line) + ", column " + std::to_string(col) + ": " + what;
    return false;
  }
  bool fail_here(const std::string& what) { return fail(line_, column(), what); }

  void skip_spaces() {
    while (space(i_)) ++i_;
  }
  void next_line() {
    while (!eol(i_)) ++i_;
    if (at(i_) == '\r') ++i_;
    if (at(i_) == '\n') ++i_;
    ++line_;
    line_start_ = i_;
  }
  // After a value: only blanks and a comment may follow on its line.
  bool end_of_line() {
    skip_spaces();
    if (!eol(i_) && !comment(i_)) return fail_here("unexpected '" + std::string(1, s_[i_]) + "' after the value");
    next_line();
    return true;
  }

  std::uint32_t new_node(Kind kind, int line, int col) {
    if (doc_.nodes_.size() >= limits_.max_nodes) {
      fail(line, col, "more than " + std::to_string(limits_.max_nodes) + " values");
      return 0;
    }
    Node n;
    n.kind = kind;
    n.line = line;
    n.column = col;
    doc_.nodes_.push_back(std::move(n));
    return std::uint32_t(doc_.nodes_.size());
  }
  void append(std::uint32_t parent, std::uint32_t child) {
    Node& p = node(parent);
    if (p.last_child)
      node(p.last_child).next_sibling = child;
    else
      p.first_child = child;
    p.last_child = child;
    ++p.size;
  }
  bool deeper(int line, int col) {
    if (int(blocks_.size() + flows_.size()) >= limits_.max_depth)
      return fail(line, col, "nested deeper than " + std::to_string(limits_.max_depth) + " levels");
    return true;
  }

  bool header();
  bool block_line(int indent);
  bool entries();
  bool value(std::uint32_t id, int owner_indent);
  bool flow(std::uint32_t id, int owner_indent);
  bool flow_item(std::uint32_t id);
  bool skip_flow_blanks(int owner_indent);
  bool tag(std::uint32_t id);
  bool quoted(std::string& out);
  bool plain_key(std::size_t& end, bool in_flow) const;
  bool key_ahead() const;
  bool check_duplicates();
};

bool Parser::header() {
  const std::string_view first = s_.substr(0, s_.find_first_of("\r\n"));
  std::size_t p = 0;
  if (first.starts_with("%YAML:1.") || first.starts_with("%YAML 1.")) {
    p = 8;
    while (p < first.size() && first[p] >= '0' && first[p] <= '9') ++p;
  }
  i_ = p;
  if (p == 0 || p == 8 || (!eol(i_) && !space(i_)) || (skip_spaces(), !eol(i_) && !comment(i_)))
    return fail(1, 1, "the first line must be %YAML:1.0");
  next_line();
  while (i_ < s_.size()) {
    std::size_t q = i_;
    while (space(q)) ++q;
    if (eol(q) || (at(q) == '#')) {
      next_line();
      continue;
    }
    if (q == i_ && at(q) == '%') return fail(line_, 1, "only the %YAML directive is supported");
    if (q == i_ && s_.substr(q).starts_with("---") && blank_or_eol(q + 3)) {
      i_ = q + 3;
      skip_spaces();
      if (!eol(i_) && !comment(i_)) return fail_here("content after '---' is not supported (start it on the next line)");
      next_line();
    }
    return true;
  }
  return true;
}

bool Parser::run() {
  if (s_.size() > limits_.max_bytes) {
    error_ = std::to_string(s_.size()) + " bytes: larger than the " + std::to_string(limits_.max_bytes) +
             " bytes a YAML text may have";
    return false;
  }
  // Characters first, so the scanner only ever sees printable bytes, tabs and line ends.
  {
    int line = 1;
    std::size_t start = 0;
    for (std::size_t p = 0; p < s_.size(); ++p) {
      const unsigned char c = static_cast<unsigned char>(s_[p]);
      if (c == '\n') {
        ++line;
        start = p + 1;
      } else if (c == '\r' && at(p + 1) != '\n') {
        return fail(line, int(p - start) + 1, "a carriage return not followed by a line feed");
      } else if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", c);
        return fail(line, int(p - start) + 1, std::string("control character ") + hex + " is not allowed");
      }
    }
  }
  if (!header()) return false;
  while (i_ < s_.size()) {
    std::size_t p = i_;
    while (at(p) == ' ') ++p;
    if (at(p) == '\t') return fail(line_, column_of(p), "tabs are not allowed in indentation");
    if (eol(p) || at(p) == '#') {
      next_line();
      continue;
    }
    const int indent = int(p - line_start_);
    const std::string_view rest = s_.substr(p);
    if (indent == 0 && rest.starts_with("---") && blank_or_eol(p + 3))
      return fail(line_, 1, "a second document is not supported");
    if (indent == 0 && rest.starts_with("...") && blank_or_eol(p + 3)) {
      i_ = p + 3;
      if (!end_of_line()) return false;
      while (i_ < s_.size()) {  // only blanks and comments after the document's end
        skip_spaces();
        if (!eol(i_) && !comment(i_)) return fail_here("content after the document's end '...'");
        next_line();
      }
      break;
    }
    i_ = p;
    if (!block_line(indent)) return false;
  }
  return check_duplicates();
}

// One block-context line whose content starts at i_ (column indent + 1).
bool Parser::block_line(int indent) {
  if (pending_) {
    pending_ = false;
    const bool seq_here = dash_entry(i_);
    if (indent > pending_indent_ || (indent == pending_indent_ && pending_in_map_ && seq_here)) {
      if (!deeper(line_, column())) return false;
      if (!seq_here && !key_ahead()) return value(pending_node_, pending_indent_);  // "key:\n  value"
      node(pending_node_).kind = seq_here ? Kind::seq : Kind::map;
      blocks_.push_back({pending_node_, indent, seq_here});
      return entries();
    }
    // Otherwise the entry had no value: it stays null.
  }
  while (!blocks_.empty() && blocks_.back().indent > indent) blocks_.pop_back();
  // "key:\n- a\n- b\nnext: 1": a sequence at its key's indentation ends at the next key.
  if (blocks_.size() >= 2 && blocks_.back().is_seq && blocks_.back().indent == indent && !dash_entry(i_) &&
      !blocks_[blocks_.size() - 2].is_seq && blocks_[blocks_.size() - 2].indent == indent)
    blocks_.pop_back();
  if (blocks_.empty()) {
    if (root_done_) return fail_here("less indented than the document's top level");
    root_done_ = true;
    const bool seq_here = dash_entry(i_);
    if (!seq_here && !key_ahead()) return value(1, -1);  // a lone scalar or flow collection
    node(1).kind = seq_here ? Kind::seq : Kind::map;
    node(1).line = line_;
    node(1).column = column();
    blocks_.push_back({1, indent, seq_here});
    return entries();
  }
  if (blocks_.back().indent != indent)
    return fail_here("bad indentation: column " + std::to_string(indent + 1) + " matches no enclosing block (at column " +
                     std::to_string(blocks_.back().indent + 1) + ")");
  return entries();
}

// Entries of the innermost block starting at i_: one, or several nested on one line ("- - x", "- k: v").
bool Parser::entries() {
  for (;;) {
    const Block b = blocks_.back();
    if (b.is_seq) {
      if (!dash_entry(i_)) return fail_here("expected '- ' (an entry of the sequence at column " +
                                            std::to_string(b.indent + 1) + ")");
      const std::uint32_t item = new_node(Kind::null, line_, column());
      if (!item) return false;
      append(b.node, item);
      ++i_;
      skip_spaces();
      if (eol(i_) || comment(i_)) {
        pending_ = true;
        pending_node_ = item;
        pending_indent_ = b.indent;
        pending_in_map_ = false;
        next_line();
        return true;
      }
      node(item).line = line_;
      node(item).column = column();
      const bool nested_seq = dash_entry(i_);
      if (!nested_seq && !key_ahead()) return value(item, b.indent);
      if (!deeper(line_, column())) return false;
      node(item).kind = nested_seq ? Kind::seq : Kind::map;
      blocks_.push_back({item, column() - 1, nested_seq});
      continue;
    }
    // A map entry: key, ':', value.
    const int key_line = line_, key_col = column();
    std::string key;
    if (at(i_) == '"' || at(i_) == '\'') {
      if (!quoted(key)) return false;
    } else {
      std::size_t end = 0;
      if (!plain_key(end, false)) {
        if (dash_entry(i_)) return fail_here("a sequence entry where the map at column " + std::to_string(b.indent + 1) +
                                             " expects 'key: value'");
        return fail_here("expected 'key: value'");
      }
      std::size_t e = end;
      while (e > i_ && space(e - 1)) --e;
      key.assign(s_.substr(i_, e - i_));
      i_ = end;
    }
    skip_spaces();
    if (at(i_) != ':' || !blank_or_eol(i_ + 1)) return fail_here("expected ':' after the key");
    if (key.empty()) return fail(key_line, key_col, "an empty key");
    ++i_;
    const std::uint32_t entry = new_node(Kind::null, key_line, key_col);
    if (!entry) return false;
    node(entry).key = std::move(key);
    append(b.node, entry);
    skip_spaces();
    if (at(i_) == '!' && !tag(entry)) return false;
    if (eol(i_) || comment(i_)) {
      pending_ = true;
      pending_node_ = entry;
      pending_indent_ = b.indent;
      pending_in_map_ = true;
      next_line();
      return true;
    }
    if (dash_entry(i_)) return fail_here("a sequence must start on the line after its key");
    if (key_ahead()) return fail_here("a map value must start on the line after its key");
    return value(entry, b.indent);
  }
}

// An inline value at i_ (not blank): a flow collection, a quoted or a plain scalar; then end of line.
bool Parser::value(std::uint32_t id, int owner_indent) {
  if (at(i_) == '!') {
    if (!tag(id)) return false;
    if (eol(i_) || comment(i_)) {  // "- !!tag" with the collection on the next lines
      if (blocks_.empty()) return fail_here("a tag alone at the top level");
      pending_ = true;
      pending_node_ = id;
      pending_indent_ = owner_indent;
      pending_in_map_ = false;
      next_line();
      return true;
    }
  }
  const char c = at(i_);
  if (c == '[' || c == '{') return flow(id, owner_indent);
  if (c == '|' || c == '>') return fail_here("block scalars (| and >) are not supported");
  if (c == '&' || c == '*') return fail_here("anchors and aliases are not supported");
  if (c == '?' && blank_or_eol(i_ + 1)) return fail_here("complex keys (?) are not supported");
  if (c == ']' || c == '}' || c == ',' || c == '%' || c == '@' || c == '`')
    return fail_here(std::string("a plain value cannot start with '") + c + "' (quote it)");
  Node& n = node(id);
  n.kind = Kind::scalar;
  if (c == '"' || c == '\'') {
    std::string text;
    if (!quoted(text)) return false;
    node(id).text = std::move(text);
    node(id).quoted = true;
    return end_of_line();
  }
  const std::size_t start = i_;
  while (!eol(i_) && !comment(i_)) {
    if (s_[i_] == ':' && blank_or_eol(i_ + 1)) return fail_here("':' in a plain value (quote the value)");
    ++i_;
  }
  std::size_t e = i_;
  while (e > start && space(e - 1)) --e;
  n.text.assign(s_.substr(start, e - start));
  next_line();
  return true;
}

// "!tag" or "!!tag" at i_, then blanks.
bool Parser::tag(std::uint32_t id) {
  std::size_t p = i_ + 1;
  if (at(p) == '!') ++p;
  const std::size_t start = p;
  while (!blank_or_eol(p) && at(p) != ',' && at(p) != '[' && at(p) != ']' && at(p) != '{' && at(p) != '}') ++p;
  if (p == start) return fail_here("an empty tag");
  node(id).tag.assign(s_.substr(start, p - start));
  i_ = p;
  skip_spaces();
  return true;
}

// A quoted scalar at i_ on one line; i_ ends after the closing quote.
bool Parser::quoted(std::string& out) {
  const char q = s_[i_];
  const int line = line_, col = column();
  ++i_;
  out.clear();
  for (;;) {
    if (eol(i_)) return fail(line, col, "a quoted string must end on its line");
    const char c = s_[i_];
    if (q == '\'') {
      if (c == '\'') {
        if (at(i_ + 1) != '\'') break;
        ++i_;
      }
      out += s_[i_++];
      continue;
    }
    if (c == '"') break;
    if (c != '\\') {
      out += c;
      ++i_;
      continue;
    }
    const char e = at(i_ + 1);
    switch (e) {
      case '\\': case '"': case '\'': case '/': out += e; break;
      case 'n': out += '\n'; break;
      case 'r': out += '\r'; break;
      case 't': out += '\t'; break;
      case '0': out += '\0'; break;
      case 'x': {
        int v = 0;
        for (int k = 2; k < 4; ++k) {
          const char h = at(i_ + k);
          const int d = h >= '0' && h <= '9' ? h - '0' : h >= 'a' && h <= 'f' ? h - 'a' + 10 : h >= 'A' && h <= 'F' ? h - 'A' + 10 : -1;
          if (d < 0) return fail_here("\\x needs two hex digits");
          v = v * 16 + d;
        }
        out += char(v);
        i_ += 2;
        break;
      }
      default:
        return fail_here(eol(i_ + 1) ? "a quoted string must end on its line"
                                     : std::string("unknown escape '\\") + e + "'");
    }
    i_ += 2;
  }
  ++i_;
  return true;
}

// A plain key starting at i_: true with `end` at its ':' (a ':' followed by a blank, a line end or,
// in flow context, by ',', ']' or '}'); false when there is no such key on the line.
bool Parser::plain_key(std::size_t& end, bool in_flow) const {
  const char c = at(i_);
  if (std::string_view("[]{},#&*!|>'\"%@`").find(c) != std::string_view::npos) return false;
  if ((c == '-' || c == '?') && blank_or_eol(i_ + 1)) return false;
  for (std::size_t p = i_; !eol(p); ++p) {
    if (comment(p)) return false;
    if (in_flow && (s_[p] == ',' || s_[p] == ']' || s_[p] == '}' || s_[p] == '[' || s_[p] == '{')) return false;
    if (s_[p] == ':' && (blank_or_eol(p + 1) || (in_flow && std::string_view(",]}").find(at(p + 1)) != std::string_view::npos))) {
      end = p;
      return true;
    }
  }
  return false;
}

// Whether the content at i_ is "key: ..." (plain or quoted key) rather than a value.
bool Parser::key_ahead() const {
  const char c = at(i_);
  if (c == '"' || c == '\'') {
    std::size_t p = i_ + 1;
    while (!eol(p)) {
      if (s_[p] == c) {
        if (c == '\'' && at(p + 1) == '\'') {
          p += 2;
          continue;
        }
        break;
      }
      p += (c == '"' && s_[p] == '\\') ? 2 : 1;
    }
    if (eol(p)) return false;
    ++p;
    while (space(p)) ++p;
    return at(p) == ':' && blank_or_eol(p + 1);
  }
  std::size_t end = 0;
  return plain_key(end, false);
}

// Blanks, comments and line ends inside a flow collection; continuation lines must be indented
// more than the block entry that holds the collection.
bool Parser::skip_flow_blanks(int owner_indent) {
  for (;;) {
    skip_spaces();
    if (comment(i_)) {
      while (!eol(i_)) ++i_;
    }
    if (i_ >= s_.size()) {
      const Flow& f = flows_.back();
      return fail(f.line, f.column, std::string("'") + (f.is_map ? '{' : '[') + "' is never closed");
    }
    if (!eol(i_)) return true;
    next_line();
    std::size_t p = i_;
    while (space(p)) ++p;
    if (!eol(p) && at(p) != '#' && int(p - line_start_) <= owner_indent)
      return fail(line_, column_of(p), "a flow collection's lines must be indented more than its key");
  }
}

// A flow collection at i_ ('[' or '{'), to its closing bracket and the end of that line.
bool Parser::flow(std::uint32_t id, int owner_indent) {
  if (!flow_item(id)) return false;
  while (!flows_.empty()) {
    if (!skip_flow_blanks(owner_indent)) return false;
    Flow& f = flows_.back();
    const char c = s_[i_];
    const char close = f.is_map ? '}' : ']';
    switch (f.state) {
      case kValueOrEnd:
      case kKeyOrEnd:
        if (c == close) break;
        if (c == ',') return fail_here("an empty entry");
        if (f.state == kValueOrEnd) {
          const std::uint32_t item = new_node(Kind::null, line_, column());
          if (!item) return false;
          append(f.node, item);
          f.state = kCommaOrEnd;
          if (!flow_item(item)) return false;  // may push (invalidates f)
        } else {
          const int key_line = line_, key_col = column();
          std::string key;
          if (c == '"' || c == '\'') {
            if (!quoted(key)) return false;
          } else {
            std::size_t end = 0;
            if (!plain_key(end, true)) return fail_here("expected 'key: value' in the flow map");
            std::size_t e = end;
            while (e > i_ && space(e - 1)) --e;
            key.assign(s_.substr(i_, e - i_));
            i_ = end;
          }
          if (key.empty()) return fail(key_line, key_col, "an empty key");
          const std::uint32_t entry = new_node(Kind::null, key_line, key_col);
          if (!entry) return false;
          node(entry).key = std::move(key);
          append(f.node, entry);
          f.entry = entry;
          f.state = kColon;
        }
        continue;
      case kColon:
        if (c != ':') return fail_here("expected ':' after the key");
        ++i_;
        f.state = kMapValue;
        continue;
      case kMapValue:
        f.state = kCommaOrEnd;
        if (c == ',' || c == '}') continue;  // "{a: }": no value
        if (!flow_item(f.entry)) return false;
        continue;
      case kCommaOrEnd:
        if (c == ',') {
          ++i_;
          f.state = f.is_map ? kKeyOrEnd : kValueOrEnd;
          continue;
        }
        if (c != close) return fail_here(std::string("expected ',' or '") + close + "'");
        break;
    }
    ++i_;  // the closing bracket
    flows_.pop_back();
  }
  return end_of_line();
}

// One flow value at i_ into node id: a nested collection (pushed) or a scalar.
bool Parser::flow_item(std::uint32_t id) {
  if (at(i_) == '!') {
    if (!tag(id)) return false;
    if (eol(i_)) return fail_here("a tag must be followed by its value on the same line");
  }
  const char c = at(i_);
  if (c == '[' || c == '{') {
    if (!deeper(line_, column())) return false;
    node(id).kind = c == '{' ? Kind::map : Kind::seq;
    flows_.push_back({id, 0, c == '{', c == '{' ? kKeyOrEnd : kValueOrEnd, line_, column()});
    ++i_;
    return true;
  }
  if (c == '|' || c == '>') return fail_here("block scalars (| and >) are not supported");
  if (c == '&' || c == '*') return fail_here("anchors and aliases are not supported");
  if (c == '?' && blank_or_eol(i_ + 1)) return fail_here("complex keys (?) are not supported");
  if (c == '%' || c == '@' || c == '`' || c == ':' || c == '#' || (c == '-' && blank_or_eol(i_ + 1)))
    return fail_here(std::string("a plain value cannot start with '") + c + "' (quote it)");
  node(id).kind = Kind::scalar;
  if (c == '"' || c == '\'') {
    std::string text;
    if (!quoted(text)) return false;
    node(id).text = std::move(text);
    node(id).quoted = true;
    return true;
  }
  const std::size_t start = i_;
  while (!eol(i_) && !comment(i_) && s_[i_] != ',' && s_[i_] != ']' && s_[i_] != '}' && s_[i_] != '[' &&
         s_[i_] != '{' && !(s_[i_] == ':' && (blank_or_eol(i_ + 1) || std::string_view(",]}").find(at(i_ + 1)) != std::string_view::npos)))
    ++i_;
  std::size_t e = i_;
  while (e > start && space(e - 1)) --e;
  if (e == start) return fail_here("an empty value");
  node(id).text.assign(s_.substr(start, e - start));
  return true;
}

bool Parser::check_duplicates() {
  std::vector<std::pair<std::string_view, std::uint32_t>> keys;
  for (std::uint32_t id = 1; id <= doc_.nodes_.size(); ++id) {
    const Node& m = node(id);
    if (m.kind != Kind::map || m.size < 2) continue;
    keys.clear();
    for (std::uint32_t c = m.first_child; c; c = node(c).next_sibling) keys.emplace_back(node(c).key, c);
    std::sort(keys.begin(), keys.end());
    for (std::size_t k = 1; k < keys.size(); ++k)
      if (keys[k].first == keys[k - 1].first) {
        const Node& later = node(std::max(keys[k].second, keys[k - 1].second));
        return fail(later.line, later.column, "duplicate key '" + std::string(keys[k].first) + "'");
      }
  }
  return true;
}

const Node* Document::find(const Node& map, std::string_view key) const {
  if (map.kind != Kind::map) return nullptr;
  for (const Node* c = first(map); c; c = next(*c))
    if (c->key == key) return c;
  return nullptr;
}

bool parse(std::string_view text, Document& out, std::string& error, const Limits& limits) {
  try {
    Document doc;
    Parser parser(text, doc, error, limits);
    if (!parser.run()) return false;
    out = std::move(doc);
    return true;
  } catch (const std::bad_alloc&) {
    error = "out of memory while reading " + std::to_string(text.size()) + " bytes of YAML";
  } catch (const std::exception& e) {
    error = std::string("YAML reader failed: ") + e.what();
  }
  return false;
}

namespace {

bool digits(std::string_view t, std::size_t& p) {
  const std::size_t start = p;
  while (p < t.size() && t[p] >= '0' && t[p] <= '9') ++p;
  return p > start;
}

bool integer_form(std::string_view t) {
  std::size_t p = (!t.empty() && (t[0] == '+' || t[0] == '-')) ? 1 : 0;
  const std::size_t first = p;
  if (!digits(t, p) || p != t.size()) return false;
  return t[first] != '0' || p == first + 1;  // "0", not "010"
}

// [+-]? (digits ('.' digits?)? | '.' digits) ([eE] [+-]? digits)?
bool decimal_form(std::string_view t) {
  std::size_t p = (!t.empty() && (t[0] == '+' || t[0] == '-')) ? 1 : 0;
  const bool whole = digits(t, p);
  if (p < t.size() && t[p] == '.') {
    ++p;
    const bool fraction = digits(t, p);
    if (!whole && !fraction) return false;
  } else if (!whole) {
    return false;
  }
  if (p < t.size() && (t[p] == 'e' || t[p] == 'E')) {
    ++p;
    if (p < t.size() && (t[p] == '+' || t[p] == '-')) ++p;
    if (!digits(t, p)) return false;
  }
  return p == t.size();
}

// .inf/.Inf/.INF with an optional sign, .nan/.NaN/.NAN/.Nan: "inf", "-inf", "nan"; else "".
std::string special_form(std::string_view t) {
  std::string_view sign;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    if (t[0] == '-') sign = "-";
    t.remove_prefix(1);
    if (t == ".inf" || t == ".Inf" || t == ".INF") return std::string(sign) + "inf";
    return "";
  }
  if (t == ".inf" || t == ".Inf" || t == ".INF") return "inf";
  if (t == ".nan" || t == ".NaN" || t == ".NAN" || t == ".Nan") return "nan";
  return "";
}

}  // namespace

bool is_integer(const Node& n) {
  long long v = 0;
  return as_integer(n, v);
}

bool as_integer(const Node& n, long long& out) {
  if (n.kind != Kind::scalar || n.quoted || !integer_form(n.text)) return false;
  std::string_view t = n.text;
  if (t[0] == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

std::string number_text(const Node& n) {
  if (n.kind != Kind::scalar || n.quoted) return "";
  std::string_view t = n.text;
  if (decimal_form(t)) {
    if (t[0] == '+') t.remove_prefix(1);
    return std::string(t);
  }
  return special_form(t);
}

bool is_number(const Node& n) { return !number_text(n).empty(); }

bool as_number(const Node& n, double& out) {
  const std::string t = number_text(n);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  // Beyond double's range (or subnormal) from_chars reports out of range; strtod gives the value a
  // YAML reader would (+-inf beyond the range, so callers that require finite values refuse it).
  if (r.ec == std::errc::result_out_of_range && r.ptr == t.data() + t.size()) {
    out = std::strtod(t.c_str(), nullptr);  // subnormal, or +-HUGE_VAL as a YAML reader gives
    return true;
  }
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

std::string describe(const Node& n) {
  switch (n.kind) {
    case Kind::map: return "a map";
    case Kind::seq: return "a sequence";
    case Kind::null: return "no value";
    case Kind::scalar: break;
  }
  if (is_integer(n)) return "the integer " + n.text;
  if (is_number(n)) return "the number " + n.text;
  return "the string '" + n.text + "'";
}

}  // namespace dub4::yaml
