// PodConfig to and from YAML: nested maps of the table's dotted names. The file is read into memory
// (at most yaml::Limits{}.max_bytes) and parsed there by the YAML subset reader
// (core/common/yaml_text.h), which is robust against untrusted text (issue 14: OpenCV's FileStorage
// reader hung, aborted or overflowed its stack on small crafted files) and reads integers exactly
// (FileStorage kept them in 32 bits). Every key is looked up in the table, so a misspelt key is an
// error rather than a silently kept default.
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <limits>
#include <algorithm>
#include <set>
#include <vector>

#include "core/common/yaml_text.h"
#include "firmware/config/param_table.h"

namespace dub4::config {
namespace {

using yaml::Kind;
using yaml::Node;

bool read_text(const std::string& path, std::string& text, std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    error = path + ": cannot open (" + std::strerror(errno) + ")";
    return false;
  }
  const std::size_t max_bytes = yaml::Limits{}.max_bytes;
  char buf[8192];
  std::size_t n = 0;
  bool too_large = false;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
    if (text.size() + n > max_bytes) {
      too_large = true;
      break;
    }
    text.append(buf, n);
  }
  const bool failed = !too_large && std::ferror(f);
  const int err = errno;
  std::fclose(f);
  if (too_large) error = path + ": larger than " + std::to_string(max_bytes) + " bytes";
  if (failed) error = path + ": cannot read (" + std::strerror(err) + ")";
  return !failed && !too_large;
}

// True when some parameter's name starts with "section.".
bool is_section(const std::string& section) {
  for (const Param& p : pod_params())
    if (std::string_view(p.name).starts_with(section + ".")) return true;
  return false;
}

bool is_integer_type(const Param& p) {
  const std::string_view t = param_type(p);
  return t == "int" || t == "uint32" || t == "int64" || t == "microseconds";
}

bool is_real_type(const Param& p) {
  const std::string_view t = param_type(p);
  return t == "double" || t == "float";
}

// "010": YAML 1.1 (and OpenCV's reader) take it as octal 8, YAML 1.2 as 10; refused either way.
bool leading_zero(const Node& n) {
  std::string_view t = n.text;
  if (n.quoted || n.kind != Kind::scalar) return false;
  if (!t.empty() && (t[0] == '-' || t[0] == '+')) t.remove_prefix(1);
  return t.size() > 1 && t[0] == '0' && t.find_first_not_of("0123456789") == std::string_view::npos;
}

std::string at_line(const Node& n) { return "line " + std::to_string(n.line) + ": "; }

// The node as the text set_from_text reads, or false when its YAML type cannot be the parameter's.
bool scalar_text(const Param& p, const Node& n, std::string& text, std::string& error) {
  if (leading_zero(n)) {
    error = at_line(n) + p.name + ": " + n.text + " has a leading zero (YAML 1.1 reads it as octal)";
    return false;
  }
  if (yaml::is_integer(n) && (is_integer_type(p) || is_real_type(p))) {
    text = n.text[0] == '+' ? n.text.substr(1) : n.text;
    return true;
  }
  if (yaml::is_number(n) && (is_real_type(p) || std::string_view(param_type(p)) == "int64")) {
    text = yaml::number_text(n);
    return true;
  }
  if (n.kind == Kind::scalar && !is_integer_type(p) && !is_real_type(p) && (n.quoted || !yaml::is_number(n))) {
    text = n.text;
    return true;
  }
  const std::string allowed = allowed_values(p);
  const bool is_string = std::string_view(param_type(p)) == "string";
  const std::string expected = is_integer_type(p) ? "an integer in " + allowed
                               : is_real_type(p)  ? "a number in " + allowed
                               : is_string        ? std::string("a string")
                                                  : "one of " + allowed;
  error = at_line(n) + p.name + ": expects " + expected + ", got " + yaml::describe(n) +
          (is_string && yaml::is_number(n) ? " (quote it)" : "");
  return false;
}

// The document's maps, flattened onto dotted names. Iterative (an explicit stack), though the
// reader's depth limit would bound recursion too.
bool read_tree(const yaml::Document& doc, PodConfig& cfg, std::string& error) {
  std::set<std::string> seen;
  struct Item {
    const Node* node;
    std::string name;
  };
  std::vector<Item> todo;
  for (const Node* c = doc.first(doc.root()); c; c = doc.next(*c)) todo.push_back({c, c->key});
  std::reverse(todo.begin(), todo.end());
  while (!todo.empty()) {
    const Item item = todo.back();
    todo.pop_back();
    const Node& node = *item.node;
    const std::string& name = item.name;
    const Param* p = find_param(name);
    if (node.kind == Kind::map && !p) {
      if (!is_section(name)) {
        error = at_line(node) + "unknown key '" + name + "'";
        return false;
      }
      std::vector<Item> children;
      for (const Node* c = doc.first(node); c; c = doc.next(*c)) children.push_back({c, name + "." + c->key});
      todo.insert(todo.end(), children.rbegin(), children.rend());
      continue;
    }
    if (!p) {
      error = at_line(node) + (is_section(name) ? "'" + name + "' must be a map of " + name + ".* parameters"
                                                : "unknown key '" + name + "'");
      return false;
    }
    if (!seen.insert(name).second) {
      error = at_line(node) + "duplicate key '" + name + "'";
      return false;
    }
    std::string text;
    if (!scalar_text(*p, node, text, error)) return false;
    if (!set_from_text(*p, text, cfg, error)) {
      error = at_line(node) + error;
      return false;
    }
  }
  return true;
}

std::string yaml_scalar(const Param& p, const PodConfig& cfg) {
  const std::string v = format_value(p, cfg);
  const std::string_view type = param_type(p);
  if (type != "string") return v;
  std::string q = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

}  // namespace

bool parse_pod_config_text(std::string_view text, const std::string& name, PodConfig& cfg, std::string& error) {
  try {
    if (text.empty()) {
      error = name + ": empty file";
      return false;
    }
    yaml::Document doc;
    std::string why;
    if (!yaml::parse(text, doc, why)) {
      error = name + ": malformed YAML: " + why;
      return false;
    }
    if (doc.root().kind != Kind::map) {
      error = name + ": not a YAML map of pod parameters";
      return false;
    }
    PodConfig loaded = cfg;
    if (!read_tree(doc, loaded, error)) {
      error = name + ": " + error;
      return false;
    }
    cfg = loaded;
    return true;
  } catch (const std::exception& e) {  // allocation failure: an error, never an abort
    error = name + ": cannot read the configuration: " + e.what();
    return false;
  }
}

bool load_pod_config(const std::string& path, PodConfig& cfg, std::string& error) {
  std::string text;
  if (!read_text(path, text, error)) return false;
  return parse_pod_config_text(text, path, cfg, error);
}

std::string pod_config_yaml(const PodConfig& cfg) {
  std::string out =
      "%YAML:1.0\n"
      "# dub4 pod configuration, written from the parameter table (firmware/config/param_table.cpp):\n"
      "# every parameter with its meaning and allowed values. A key left out keeps its default; an\n"
      "# unknown key is refused; validate_pod_config checks the values against each other.\n"
      "---\n";
  std::vector<std::string_view> open;  // sections of the previous key
  for (const Param& p : pod_params()) {
    std::vector<std::string_view> parts;
    for (std::string_view rest = p.name;;) {
      const std::size_t dot = rest.find('.');
      parts.push_back(rest.substr(0, dot));
      if (dot == std::string_view::npos) break;
      rest.remove_prefix(dot + 1);
    }
    const std::string_view key = parts.back();
    parts.pop_back();
    std::size_t common = 0;
    while (common < open.size() && common < parts.size() && open[common] == parts[common]) ++common;
    if (common == 0 && !open.empty()) out += "\n";  // a blank line between top-level sections
    for (std::size_t d = common; d < parts.size(); ++d) out += std::string(2 * d, ' ') + std::string(parts[d]) + ":\n";
    open = parts;
    const std::string indent(2 * parts.size(), ' ');
    const std::string allowed = allowed_values(p);
    out += indent + "# " + p.doc + (allowed == "text" ? "" : ". " + allowed) + "\n";
    out += indent + std::string(key) + ": " + yaml_scalar(p, cfg) + "\n";
  }
  return out;
}

bool write_pod_config(const std::string& path, const PodConfig& cfg, std::string& error) {
  const std::string text = pod_config_yaml(cfg);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    error = path + ": cannot create (" + std::strerror(errno) + ")";
    return false;
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0;
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed) error = path + ": cannot write (" + std::strerror(written ? errno : err) + ")";
  return written && closed;
}

}  // namespace dub4::config
