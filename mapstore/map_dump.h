#pragma once
// The canonical dump of a host map: what two maps must share to be "the same map", whatever machine,
// process or order of jobs made them (issue 15: the Slurm pipeline against `dub4-map build`).
//
// Every dub4 table (sqlite_master, sorted by name), each row as "table|column=value|..." with the
// columns in declared order and the rows sorted by every column; integers and text as they are, reals
// with 17 significant digits (exact for doubles), NULL as NULL, and BLOBs as "<length>:<FNV-1a 64 of
// the bytes>" so that the dump of a map with megabytes of landmarks stays small. Left out, because they
// say when and by which process a row was written, not what the map is: experiences.uuid and
// experiences.created. The last line is "hash <FNV-1a 64 of every line before it>".
//
// The file is opened read-only (SQLITE_OPEN_READONLY): dumping never changes it.
#include <cstdint>
#include <string>

#include "mapstore/map_db.h"

namespace dub4::mapstore {

// FNV-1a, 64 bits, continuing from `h` (the offset basis by default).
std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t h = 0xcbf29ce484222325ull);

struct MapDump {
  std::string text;        // every line, "\n"-terminated, the hash line included
  std::uint64_t hash = 0;  // of the lines before the hash line
  std::int64_t rows = 0;
};

Result dump_map(const std::string& path, MapDump& out);

}  // namespace dub4::mapstore
