#pragma once
// JSON text for the host tools' --json output (dub4-eval, dub4-place): a quoted, escaped string and a
// number as %.6g (non-finite as null, which JSON has instead of NaN and infinity), and the object
// writer that puts the separators between keys.
#include <string>

namespace dub4::eval {

std::string json_string(const std::string& s);
std::string json_number(double v);

// Appends "key": value with the separator that precedes every key but the first of an object.
class ObjectWriter {
 public:
  explicit ObjectWriter(std::string& out, const char* separator = ", ") : out_(out), separator_(separator) {}
  void raw(const char* key, const std::string& value) {
    if (!first_) out_ += separator_;
    first_ = false;
    out_ += json_string(key) + ": " + value;
  }
  void num(const char* key, double v) { raw(key, json_number(v)); }
  void integer(const char* key, long long v) { raw(key, std::to_string(v)); }
  void str(const char* key, const std::string& v) { raw(key, json_string(v)); }

 private:
  std::string& out_;
  const char* separator_;
  bool first_ = true;
};

}  // namespace dub4::eval
