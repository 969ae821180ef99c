#include "mapstore/map_dump.h"

#include <sqlite3.h>

#include <cinttypes>
#include <cstdio>
#include <vector>

namespace dub4::mapstore {

std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {

bool volatile_column(const std::string& table, const std::string& column) {
  return table == "experiences" && (column == "uuid" || column == "created");
}

struct Db {
  sqlite3* db = nullptr;
  ~Db() { sqlite3_close(db); }
};

struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const std::string& sql) { sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr); }
  ~Stmt() { sqlite3_finalize(s); }
};

// SQL identifiers from sqlite_master, quoted.
std::string quoted(const std::string& name) {
  std::string q(1, '"');
  for (char c : name) {
    if (c == '"') q.push_back('"');
    q.push_back(c);
  }
  q.push_back('"');
  return q;
}

}  // namespace

Result dump_map(const std::string& path, MapDump& out) {
  out = MapDump{};
  Db db;
  if (sqlite3_open_v2(path.c_str(), &db.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    return Result::error(path + ": cannot open: " + (db.db ? sqlite3_errmsg(db.db) : "out of memory"));
  const auto fail = [&](const std::string& what) { return Result::error(path + ": " + what + ": " + sqlite3_errmsg(db.db)); };
  {
    Stmt st(db.db, "SELECT value FROM map_meta WHERE key = 'format'");
    if (!st.s) return fail("not a dub4 map (no map_meta table)");
    const int rc = sqlite3_step(st.s);
    const unsigned char* v = rc == SQLITE_ROW ? sqlite3_column_text(st.s, 0) : nullptr;
    if (!v || std::string(reinterpret_cast<const char*>(v)) != "dub4-map")
      return Result::error(path + ": not a dub4 map (map_meta has no format 'dub4-map')");
  }
  std::vector<std::string> tables;
  {
    Stmt st(db.db, "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite\\_%' ESCAPE '\\' ORDER BY name");
    if (!st.s) return fail("schema");
    int rc;
    while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st.s, 0)));
    if (rc != SQLITE_DONE) return fail("schema");
  }
  {
    Stmt st(db.db, "PRAGMA user_version");
    if (!st.s || sqlite3_step(st.s) != SQLITE_ROW) return fail("schema version");
    out.text += "schema " + std::to_string(sqlite3_column_int64(st.s, 0)) + "\n";
  }
  for (const std::string& table : tables) {
    std::vector<std::string> columns;
    {
      Stmt st(db.db, "PRAGMA table_info(" + quoted(table) + ")");
      if (!st.s) return fail("columns of " + table);
      int rc;
      while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) columns.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st.s, 1)));
      if (rc != SQLITE_DONE) return fail("columns of " + table);
    }
    std::string select = "SELECT ", order;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      select.append(c ? ", " : "").append(quoted(columns[c]));
      order.append(c ? ", " : "").append(std::to_string(c + 1));
    }
    select += " FROM " + quoted(table) + " ORDER BY " + order;
    Stmt st(db.db, select);
    if (!st.s) return fail("rows of " + table);
    int rc;
    std::int64_t rows = 0;
    while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
      std::string line = table;
      for (std::size_t c = 0; c < columns.size(); ++c) {
        if (volatile_column(table, columns[c])) continue;
        line.append("|").append(columns[c]).append("=");
        const int i = int(c);
        char buf[64];
        switch (sqlite3_column_type(st.s, i)) {
          case SQLITE_INTEGER:
            std::snprintf(buf, sizeof buf, "%" PRId64, std::int64_t(sqlite3_column_int64(st.s, i)));
            line += buf;
            break;
          case SQLITE_FLOAT:
            std::snprintf(buf, sizeof buf, "%.17g", sqlite3_column_double(st.s, i));
            line += buf;
            break;
          case SQLITE_TEXT:
            line.append("'").append(reinterpret_cast<const char*>(sqlite3_column_text(st.s, i))).append("'");
            break;
          case SQLITE_BLOB: {
            const int n = sqlite3_column_bytes(st.s, i);
            std::snprintf(buf, sizeof buf, "%d:%016" PRIx64, n, fnv1a64(sqlite3_column_blob(st.s, i), std::size_t(n)));
            line += buf;
            break;
          }
          default:
            line += "NULL";
        }
      }
      out.text += line + "\n";
      ++rows;
    }
    if (rc != SQLITE_DONE) return fail("rows of " + table);
    out.text += "rows " + table + " " + std::to_string(rows) + "\n";
    out.rows += rows;
  }
  out.hash = fnv1a64(out.text.data(), out.text.size());
  char buf[48];
  std::snprintf(buf, sizeof buf, "hash %016" PRIx64 "\n", out.hash);
  out.text += buf;
  return {};
}

}  // namespace dub4::mapstore
