// dub4-map: builds and inspects the host's experience map (SQLite).
//   build LOG... --map host.db   run VO over each log and append it as an experience: one node per
//                                metre (VO's node decision), odometry edges with VO transforms and
//                                covariances, the node's landmarks; each experience in one transaction
//   info host.db [--json]        experiences, nodes, edges, landmarks (opens the map read-only)
//   verify host.db               schema, foreign keys, edge and landmark checksums, edge values; opens
//                                the map read-only (never modifies it); non-zero exit on a fault
//   merge JOURNAL... --map host.db  bring pod journals' experiences and path memory into the map
//                                (mapstore/journal_merge.h, docs/JOURNAL.md); refuses a second merge
//   ingest LOG --out PART.db     build's first stage for one log, without loop closures (docs/FLEET.md)
//   close PART.db... --map host.db  build's second stage: the parts into the map with their loop closures
//   regions host.db [--json]     the map's regions (tiles); export --region C.IX.IY writes one's bundle
//   dump host.db [--hash]        the canonical dump (mapstore/map_dump.h): two maps with one dump are one map
//   vocab --out FILE MAP.db...   train the place-recognition vocabulary and Chow-Liu tree on the maps'
//                                SURF landmarks (docs/PLACE_RECOGNITION.md)
#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <ctime>
#include <cstring>
#include <string>
#include <vector>

#include "core/common/crc32.h"
#include "mapstore/export_bundle.h"
#include "hal/log/stereo_log.h"
#include "mapstore/journal_merge.h"
#include "mapstore/map_bundle.h"
#include "mapstore/map_db.h"
#include "mapstore/map_dump.h"
#include "mapstore/map_regions.h"
#include "tools/common/build_with_progress.h"
#include "tools/common/cue_list.h"
#include "tools/common/fleet_stages.h"
#include "firmware/config/cli_flags.h"
#include "tools/common/png_io.h"
#include "tools/common/progress.h"
#include "tools/common/vocab_stage.h"

namespace {

namespace cli = dub4::cli;

// One table per command: the parser and --help both come from it.
struct Options {
  std::vector<std::string> inputs;  // LOG... / host.db / JOURNAL
  std::string map, out, calib;
  std::string vocab = dub4::host::shipped_vocabulary_path();
  bool vocab_given = false;  // --vocab on the command line: it replaces the map's own
  bool json = false;
  bool skip_merged = false;  // merge: a journal already merged is skipped
  std::string region;        // export: one region's bundle ("" the whole map)
  dub4::mapstore::RegionConfig regions;
  bool cues[dub4::kFeatureTypeCount] = {true, true, true, true, true};
  dub4::host::VocabTrainConfig train;
  std::uint64_t max_descriptors = 0;
  int min_nodes = dub4::host::BuildConfig{}.min_nodes;  // build: an experience too little tracked is refused
  double min_tracked = dub4::host::BuildConfig{}.min_tracked_fraction;
};

cli::Command with_inputs(cli::Command c, Options& o, const char* what, int min, int max) {
  c.positionals = what;
  c.positional = [&o](const std::string& v, std::string&) {
    o.inputs.push_back(v);
    return true;
  };
  c.min_positionals = min;
  c.max_positionals = max;
  return c;
}

cli::Flag vocab_flag(Options& o) {
  return cli::custom("--vocab", "FILE",
                     "the place-recognition vocabulary the map keeps (dub4-map vocab); a map that has one "
                     "keeps it unless --vocab is given; none: store none",
                     o.vocab, [&o](const std::string& v, std::string& e) {
                       if (v.empty()) return e = "--vocab: empty path", false;
                       o.vocab = v;
                       o.vocab_given = true;
                       return true;
                     });
}

cli::Command build_command(Options& o) {
  return with_inputs({"dub4-map build", "",
                      "runs VO over each stereo log and appends it to the map as one experience (one node per metre,\n"
                      "odometry edges with VO covariances, the nodes' landmarks, loop closures into the map it joins);\n"
                      "each experience in one transaction. Without a log, only --vocab: gives the map that vocabulary",
                      {cli::required(cli::value("--map", "host.db", "the host map (SQLite), created if missing", o.map)),
                       dub4::host::cues_flag(o.cues), vocab_flag(o),
                       cli::value("--min-nodes", "N",
                                  "a log whose VO gives fewer nodes is refused: nothing of it written, non-zero exit",
                                  o.min_nodes, 1, 1000000),
                       cli::value("--min-tracked", "F",
                                  "a log whose VO tracks less than this fraction of its frame pairs is refused the same way",
                                  o.min_tracked, 0, 1)},
                      nullptr, 0, 0},
                     o, "[LOG...]", 0, -1);
}

// The regions' tiling (mapstore/map_regions.h), for `regions` and `export --region`.
cli::Flag tile_flag(Options& o) { return cli::value("--tile-m", "M", "the regions' tile side", o.regions.tile_m, 1, 1e6); }
cli::Flag margin_flag(Options& o) {
  return cli::value("--margin-m", "M", "nodes of neighbouring tiles this close belong to a region's bundle too",
                    o.regions.margin_m, 0, 1e6);
}

cli::Command export_command(Options& o) {
  return with_inputs({"dub4-map export", "",
                      "writes the pod's compressed map bundle (docs/MAP_BUNDLE.md) from a verified host map: the\n"
                      "whole map, or one region of it (dub4-map regions, docs/FLEET.md)",
                      {cli::required(cli::value("--out", "pod.dub4map", "the bundle to write", o.out)),
                       cli::value("--region", "C.IX.IY", "only this region's nodes (dub4-map regions lists them)", o.region),
                       tile_flag(o), margin_flag(o)},
                      nullptr, 0, 0},
                     o, "host.db", 1, 1);
}

cli::Command regions_command(Options& o) {
  return with_inputs({"dub4-map regions", "",
                      "lists the map's regions (mapstore/map_regions.h): square tiles of each connected component's\n"
                      "chained node poses; per region its own nodes and, with the margin, what its bundle holds",
                      {tile_flag(o), margin_flag(o), cli::flag("--json", "print one JSON object", o.json)},
                      nullptr, 0, 0},
                     o, "host.db", 1, 1);
}

cli::Command info_command(Options& o) {
  return with_inputs({"dub4-map info", "",
                      "experiences, nodes, edges, landmarks and bytes of a host map or a bundle; words, bytes and\n"
                      "provenance of a vocabulary file",
                      {cli::flag("--json", "print one JSON object", o.json)}, nullptr, 0, 0},
                     o, "host.db|pod.dub4map|FILE.d4voc", 1, 1);
}

cli::Command verify_command(Options& o) {
  return with_inputs({"dub4-map verify", "",
                      "checks schema, foreign keys and landmark checksums (host map), every record (bundle) or\n"
                      "every section (vocabulary); non-zero exit on a fault",
                      {}, nullptr, 0, 0},
                     o, "host.db|pod.dub4map|FILE.d4voc", 1, 1);
}

cli::Command vocab_command(Options& o) {
  auto& v = o.train.vocabulary;
  return with_inputs(
      {"dub4-map vocab", "",
       "trains the place-recognition vocabulary (hierarchical k-means over the SURF descriptors of every node's\n"
       "landmarks, both SURF cues) and the Chow-Liu tree over the nodes' word bags, on the given host maps, and\n"
       "writes them to one file (docs/PLACE_RECOGNITION.md). Use maps of a world the evaluation does not use.",
       {cli::required(cli::value("--out", "FILE.d4voc", "the vocabulary file to write", o.out)),
        cli::value("--branching", "K", "children per vocabulary node (k of each k-means)", v.branching, 2, 64),
        cli::value("--depth", "D", "levels below the root: up to K^D words", v.depth, 1, 8),
        cli::value("--iterations", "N", "Lloyd iterations per k-means", v.iterations, 1, 100),
        cli::value("--seed", "S", "k-means++ seeding", v.seed, 0, UINT64_MAX),
        cli::value("--max-descriptors", "N", "k-means trains on at most N descriptors, evenly strided (0: all)",
                   o.max_descriptors, 0, UINT64_MAX),
        cli::value("--note", "TEXT", "added to the file's provenance (how the training logs were made)", o.train.note)},
       nullptr, 0, 0},
      o, "MAP.db...", 1, -1);
}

cli::Command merge_command(Options& o) {
  return with_inputs({"dub4-map merge", "",
                      "brings pod journals' new experiences and path memory into the host map (docs/JOURNAL.md),\n"
                      "with loop closures along each new experience wherever it matches older nodes; the journals one\n"
                      "after the other, in the order given (a fleet's night: many pods' journals at once). A journal\n"
                      "already merged is refused, and the run stops there, unless --skip-merged",
                      {cli::required(cli::value("--map", "host.db", "the host map to merge into", o.map)),
                       cli::value("--calib", "calib.yml",
                                  "the pod camera, for a journal that records none (schema 1-2): loop closures along",
                                  o.calib),
                       cli::flag("--skip-merged",
                                 "a journal already merged is skipped, not refused (a run of many cut short, run again)",
                                 o.skip_merged)},
                      nullptr, 0, 0},
                     o, "JOURNAL...", 1, -1);
}

cli::Command ingest_command(Options& o) {
  return with_inputs({"dub4-map ingest", "",
                      "the first stage of build, for one log (docs/FLEET.md): VO, nodes, every cue's landmarks and\n"
                      "patch mining into a new part map, without loop closures. Written under a temporary name and\n"
                      "renamed when done; run again, it writes the same part",
                      {cli::required(cli::value("--out", "PART.db", "the part map to write (replaced)", o.out)),
                       dub4::host::cues_flag(o.cues)},
                      nullptr, 0, 0},
                     o, "LOG", 1, 1);
}

cli::Command close_command(Options& o) {
  return with_inputs({"dub4-map close", "",
                      "the second stage of build (docs/FLEET.md): brings the parts' experiences into the host map in\n"
                      "the order given, each with its loop closures into the map before it. The parts' logs must be\n"
                      "where ingest read them (their camera). An experience already in the map is skipped, so a close\n"
                      "cut short can be run again",
                      {cli::required(cli::value("--map", "host.db", "the host map (SQLite), created if missing", o.map)),
                       vocab_flag(o)},
                      nullptr, 0, 0},
                     o, "PART.db...", 1, -1);
}

cli::Command dump_command(Options& o) {
  return with_inputs({"dub4-map dump", "",
                      "prints the map's canonical dump (mapstore/map_dump.h): every row of every table, BLOBs as\n"
                      "length and hash, without the columns that record when and by which process a row was written;\n"
                      "its last line is the hash of the rest. Two maps with the same dump are the same map",
                      {cli::flag("--hash", "print only the hash line", o.json)},
                      nullptr, 0, 0},
                     o, "host.db", 1, 1);
}

int give_vocabulary(dub4::mapstore::MapDb& db, const std::string& map_path, const std::string& vocab, bool vocab_given) {
  if (vocab == "none") return 0;
  std::string what;
  if (auto r = dub4::host::give_map_vocabulary(db, vocab, vocab_given, what); !r) {
    std::fprintf(stderr, "dub4-map: %s (nothing built)\n", r.message.c_str());
    return 1;
  }
  if (!what.empty()) std::printf("%s: %s\n", map_path.c_str(), what.c_str());
  return 0;
}

int ingest(const std::string& log, const std::string& part, const bool (&cues)[dub4::kFeatureTypeCount]) {
  const dub4::host::PngDecoder png;
  dub4::host::BuildConfig config;  // as build: the pod's defaults, with --cues
  std::copy(cues, cues + dub4::kPointCueCount, config.cues.enabled);
  config.patches = cues[int(dub4::FeatureType::Patch)];
  dub4::host::BuildSummary sum;
  if (auto r = dub4::host::ingest_log(log, part, &png, sum, config); !r) {
    std::fprintf(stderr, "dub4-map: %s (%s not written)\n", r.message.c_str(), part.c_str());
    return 1;
  }
  std::printf("%s: %d nodes into %s\n", log.c_str(), sum.nodes, part.c_str());
  return 0;
}

int close_map(const std::vector<std::string>& parts, const std::string& map_path, const std::string& vocab, bool vocab_given) {
  dub4::mapstore::MapDb db;
  if (auto r = db.open(map_path, true); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  if (int rc = give_vocabulary(db, map_path, vocab, vocab_given); rc) return rc;
  const dub4::host::PngDecoder png;
  dub4::host::CloseSummary sum;
  const dub4::mapstore::Result r = dub4::host::close_parts(db, parts, &png, sum);
  std::printf("%s: %d experiences closed in (%d nodes, %d loop closures, %d match attempts, %d whole-map sweeps), %d "
              "already there\n",
              map_path.c_str(), sum.experiences, sum.nodes, sum.closures, sum.match_attempts, sum.global_sweeps, sum.skipped);
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s (that experience not written)\n", r.message.c_str());
    return 1;
  }
  return 0;
}

int dump(const std::string& path, bool hash_only) {
  dub4::mapstore::MapDump d;
  if (auto r = dub4::mapstore::dump_map(path, d); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  if (hash_only) {
    const std::size_t last = d.text.rfind("hash ");
    std::fputs(d.text.c_str() + last, stdout);
  } else {
    std::fwrite(d.text.data(), 1, d.text.size(), stdout);
  }
  return std::fflush(stdout) == 0 ? 0 : 1;
}

int build(const std::vector<std::string>& logs, const std::string& map_path, const bool (&cues)[dub4::kFeatureTypeCount],
          const std::string& vocab, bool vocab_given, int min_nodes, double min_tracked) {
  dub4::mapstore::MapDb db;
  if (auto r = db.open(map_path, true); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  if (int rc = give_vocabulary(db, map_path, vocab, vocab_given); rc) return rc;
  const dub4::host::PngDecoder png;
  dub4::host::BuildConfig config;  // the pod's defaults (VoConfig{}, PointCueConfig{}), with --cues
  std::copy(cues, cues + dub4::kPointCueCount, config.cues.enabled);
  config.patches = cues[int(dub4::FeatureType::Patch)];
  config.min_nodes = min_nodes;
  config.min_tracked_fraction = min_tracked;
  for (const std::string& dir : logs) {
    dub4::host::BuildSummary sum;
    if (auto r = dub4::host::build_experience_with_progress(db, dir, &png, sum, config); !r) {
      std::fprintf(stderr, "dub4-map: %s (experience not written)\n", r.message.c_str());
      return 1;
    }
    if (sum.vo_failures)
      std::fprintf(stderr, "dub4-map: warning: %s: VO failed on %d of %d frame pairs (the experience is written: %d nodes)\n",
                   dir.c_str(), sum.vo_failures, std::max(sum.frames - 1, 0), sum.nodes);
    std::printf("%s: experience %lld, %d nodes, %d loop closures (%d match attempts, %d whole-map sweeps); VO failed on "
                "%d of %d frame pairs\n",
                dir.c_str(), (long long)sum.experience, sum.nodes, sum.closures, sum.match_attempts, sum.global_sweeps,
                sum.vo_failures, std::max(sum.frames - 1, 0));
    if (config.patches) {
      const auto& p = sum.patches;
      std::printf("%s: %d patch detectors at %d places, in %.1f s (mining %.2f s CPU per place); seeds %d, stereo %d, "
                  "consistent %d, retrained %d, unaliased %d\n",
                  dir.c_str(), p.detectors, p.places, p.seconds, p.places ? p.mine_seconds / p.places : 0.0, p.stats.seeds,
                  p.stats.stereo, p.stats.consistent, p.stats.retrained, p.stats.unaliased);
    }
  }
  return 0;
}

bool is_bundle(const std::string& path) {
  char magic[8] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  const bool yes = f && std::fread(magic, 1, 8, f) == 8 && std::memcmp(magic, dub4::mapstore::bundle::kMagic, 8) == 0;
  if (f) std::fclose(f);
  return yes;
}

int regions(const std::string& map_path, const dub4::mapstore::RegionConfig& cfg, bool json) {
  dub4::mapstore::MapDb db;
  std::vector<dub4::mapstore::MapRegion> rs;
  dub4::mapstore::Result r = db.open_read_only(map_path);
  if (r) r = dub4::mapstore::map_regions(db, cfg, rs);
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  if (json) {
    std::printf("{\"tile_m\": %.17g, \"margin_m\": %.17g, \"regions\": [", cfg.tile_m, cfg.margin_m);
    for (std::size_t i = 0; i < rs.size(); ++i)
      std::printf("%s{\"name\": \"%s\", \"component\": %d, \"ix\": %d, \"iy\": %d, \"home_nodes\": %zu, \"nodes\": %zu}",
                  i ? ", " : "", rs[i].name.c_str(), rs[i].component, rs[i].ix, rs[i].iy, rs[i].home.size(),
                  rs[i].nodes.size());
    std::printf("]}\n");
    return 0;
  }
  std::printf("%s: %zu regions (tiles of %.0f m, margin %.0f m)\n", map_path.c_str(), rs.size(), cfg.tile_m, cfg.margin_m);
  for (const auto& x : rs) std::printf("  %-16s %6zu nodes of its own, %6zu in its bundle\n", x.name.c_str(), x.home.size(), x.nodes.size());
  return 0;
}

int export_map(const std::string& map_path, const std::string& out, const std::string& region,
               const dub4::mapstore::RegionConfig& cfg) {
  dub4::mapstore::MapDb db;
  dub4::mapstore::ExportReport rep;
  std::vector<std::string> notes;
  dub4::mapstore::Result r = db.open_read_only(map_path);  // export never modifies the host map
  if (r) r = db.verify(&notes);
  for (const std::string& n : notes) std::fprintf(stderr, "dub4-map: %s: %s\n", map_path.c_str(), n.c_str());
  std::vector<dub4::mapstore::MapRegion> rs;
  const std::vector<std::int64_t>* only = nullptr;
  if (r && !region.empty()) {
    r = dub4::mapstore::map_regions(db, cfg, rs);
    for (const auto& x : rs)
      if (x.name == region) only = &x.nodes;
    if (r && !only) r = dub4::mapstore::Result::error(map_path + ": no region " + region + " (dub4-map regions lists them)");
  }
  dub4::host::ProgressReporter progress("export " + out, "nodes");
  if (r)
    r = dub4::mapstore::export_bundle(db, out, rep, [&](std::uint32_t d, std::uint32_t t) { progress.update(long(d), long(t)); },
                                      only);
  progress.finish(r ? "" : "failed");
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s (%s not written)\n", r.message.c_str(), out.c_str());
    return 1;
  }
  const double per_m = rep.odometry_m > 0 ? double(rep.bytes) / rep.odometry_m : 0;
  std::printf("%s: %u experiences, %u nodes, %u edges, %llu landmarks, %llu patch detectors at %u places, %llu bytes "
              "(%.0f bytes per node, %.0f bytes per metre per experience over %.0f m), revision %llu, calibration %s\n",
              out.c_str(), rep.experiences, rep.nodes, rep.edges, (unsigned long long)rep.landmarks,
              (unsigned long long)rep.patch_detectors, rep.patch_places,
              (unsigned long long)rep.bytes, rep.nodes ? double(rep.bytes) / rep.nodes : 0.0, per_m, rep.odometry_m,
              (unsigned long long)rep.revision, dub4::host::hex64(rep.calib_hash).c_str());
  if (rep.vocabulary_words)
    std::printf("%s: place recognition: %u words, %llu node words; vocabulary %llu, tree %llu, word lists %llu, inverted "
                "index %llu bytes\n",
                out.c_str(), rep.vocabulary_words, (unsigned long long)rep.place_words,
                (unsigned long long)rep.vocabulary_bytes, (unsigned long long)rep.tree_bytes,
                (unsigned long long)rep.place_words_bytes, (unsigned long long)rep.inverted_index_bytes);
  else
    std::printf("%s: no place recognition (the map holds no vocabulary: dub4-map build --vocab)\n", out.c_str());
  return 0;
}

int vocab(const std::vector<std::string>& maps, const std::string& out, dub4::host::VocabTrainConfig config,
          std::uint64_t max_descriptors) {
  config.max_descriptors = std::size_t(max_descriptors);
  dub4::mapstore::PlaceVocabulary v;
  dub4::host::VocabTrainSummary sum;
  dub4::mapstore::Result r = dub4::host::train_place_vocabulary_with_progress(maps, config, v, sum);
  if (r) r = dub4::mapstore::write_vocabulary_file(out, v);
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s (%s not written)\n", r.message.c_str(), out.c_str());
    return 1;
  }
  const std::size_t vocab_bytes = v.vocabulary.nodes.size() * sizeof(dub4::VocabNode);
  const std::size_t tree_bytes = v.tree.size() * sizeof(dub4::ChowLiuNode);
  std::printf("%s: %u words (%u vocabulary nodes, branching %d, depth %d) from %zu of %zu SURF descriptors of %zu nodes "
              "(%zu experiences, %zu maps); Chow-Liu tree over %zu node bags (%.1f words a bag); %zu bytes (vocabulary "
              "%zu, tree %zu, provenance %zu); read %.1f s, k-means %.1f s, bags %.1f s, Chow-Liu %.1f s\n",
              out.c_str(), sum.words, sum.vocabulary_nodes, config.vocabulary.branching, config.vocabulary.depth,
              sum.trained_on, sum.descriptors, sum.nodes, sum.experiences, sum.maps, sum.nodes,
              sum.nodes ? double(sum.bag_words) / double(sum.nodes) : 0.0,
              dub4::mapstore::kVocabularyHeaderBytes + vocab_bytes + tree_bytes + v.provenance.size(), vocab_bytes,
              tree_bytes, v.provenance.size(), sum.read_seconds, sum.kmeans_seconds, sum.bags_seconds, sum.tree_seconds);
  return 0;
}

bool is_vocabulary(const std::string& path) {
  char magic[8] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  const bool yes = f && std::fread(magic, 1, 8, f) == 8 && std::memcmp(magic, dub4::mapstore::kVocabularyMagic, 8) == 0;
  if (f) std::fclose(f);
  return yes;
}

int vocabulary_info(const std::string& path, bool json, bool verify) {
  dub4::mapstore::PlaceVocabulary v;
  if (auto r = dub4::mapstore::read_vocabulary_file(path, v); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  const std::size_t vocab_bytes = v.vocabulary.nodes.size() * sizeof(dub4::VocabNode);
  const std::size_t tree_bytes = v.tree.size() * sizeof(dub4::ChowLiuNode);
  if (verify) {
    std::printf("%s: ok\n", path.c_str());
  } else if (json) {
    std::string prov;
    for (const char c : v.provenance) {
      if (c == '"' || c == '\\') prov += '\\', prov += c;
      else if (c == '\n') prov += "\\n";
      else if (static_cast<unsigned char>(c) < 0x20) prov += ' ';
      else prov += c;
    }
    std::printf("{\"format\": \"d4voc\", \"format_version\": %u, \"words\": %u, \"vocabulary_nodes\": %zu, "
                "\"vocabulary_bytes\": %zu, \"tree_bytes\": %zu, \"provenance\": \"%s\"}\n",
                unsigned(dub4::mapstore::kVocabularyVersion), v.vocabulary.word_count, v.vocabulary.nodes.size(), vocab_bytes,
                tree_bytes, prov.c_str());
  } else {
    std::printf("%s: dub4 vocabulary v%u: %u words, %zu nodes; vocabulary %zu bytes, Chow-Liu tree %zu bytes\n%s\n",
                path.c_str(), unsigned(dub4::mapstore::kVocabularyVersion), v.vocabulary.word_count, v.vocabulary.nodes.size(),
                vocab_bytes, tree_bytes, v.provenance.c_str());
  }
  return 0;
}

// A one-node, one-bank cache big enough for this bundle's largest node and place (from its header,
// when that is intact; else any node and open() names what is wrong): enough to check and describe it.
dub4::mapstore::BundleCapacity describing_capacity(const std::string& path) {
  namespace bundle = dub4::mapstore::bundle;
  dub4::mapstore::BundleCapacity c{1, bundle::kMaxLandmarksPerNode, 16, 1, 1};
  bundle::Header h{};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  const bool read = f && std::fread(&h, sizeof h, 1, f) == 1;
  if (f) std::fclose(f);
  if (read && h.format_version == bundle::kFormatVersion && dub4::crc32(&h, offsetof(bundle::Header, header_crc)) == h.header_crc &&
      h.max_node_landmarks <= bundle::kMaxLandmarksPerNode && h.max_node_patches <= bundle::kMaxLandmarksPerNode) {
    c.max_landmarks_per_node = std::max<std::uint32_t>(h.max_node_landmarks, 1);
    c.max_patches_per_place = std::max<std::uint32_t>(h.max_node_patches, 1);
  }
  return c;
}

int bundle_info(const std::string& path, bool json, bool verify) {
  dub4::mapstore::MapBundle b(describing_capacity(path));
  dub4::mapstore::BundleStatus s = b.open(path.c_str(), 0);
  if (s && verify) s = b.verify_records();
  if (!s) {
    std::fprintf(stderr, "dub4-map: %s\n", s.message);
    return 1;
  }
  const auto& h = b.header();
  const std::uint64_t landmarks = h.landmark_count;
  std::uint32_t closures = 0;
  const dub4::GraphView g = b.graph();
  for (std::uint32_t k = 0; k < h.edge_count; ++k) closures += g.edges[k].kind == dub4::EdgeKind::LoopClosure;
  if (verify) {
    std::printf("%s: ok\n", path.c_str());
  } else if (json) {
    std::printf("{\"format\": \"dub4map\", \"format_version\": %u, \"revision\": %llu, \"calib_hash\": \"%s\", "
                "\"experiences\": %u, \"nodes\": %u, \"edges\": %u, \"loop_closures\": %u, \"landmarks\": %llu, "
                "\"patch_detectors\": %u, \"patch_places\": %u, \"path_edges\": %u, \"vocabulary_words\": %u, "
                "\"place_words\": %u, \"vocabulary_bytes\": %llu, \"tree_bytes\": %llu, \"place_words_bytes\": %llu, "
                "\"inverted_index_bytes\": %llu, \"bytes\": %llu}\n",
                h.format_version, (unsigned long long)h.map_revision, dub4::host::hex64(h.calib_hash).c_str(), h.experience_count,
                h.node_count, h.edge_count / 2, closures / 2, (unsigned long long)landmarks, h.patch_count,
                h.patch_place_count, h.path_edge_count, h.vocab_word_count, h.place_word_count,
                (unsigned long long)h.vocabulary_bytes, (unsigned long long)h.tree_bytes,
                (unsigned long long)h.place_words_bytes, (unsigned long long)h.inverted_index_bytes,
                (unsigned long long)h.file_bytes);
  } else {
    std::printf("%s: dub4 map bundle v%u, revision %llu, calibration %s: %u experiences, %u nodes, %u edges (%u loop "
                "closures), %llu landmarks, %u patch detectors at %u places, %u path edges, %llu bytes\n",
                path.c_str(), h.format_version, (unsigned long long)h.map_revision, dub4::host::hex64(h.calib_hash).c_str(),
                h.experience_count, h.node_count, h.edge_count / 2, closures / 2, (unsigned long long)landmarks,
                h.patch_count, h.patch_place_count, h.path_edge_count, (unsigned long long)h.file_bytes);
    if (h.vocab_node_count)
      std::printf("  place recognition: %u words, %u node words; vocabulary %llu, tree %llu, word lists %llu, inverted "
                  "index %llu bytes\n",
                  h.vocab_word_count, h.place_word_count, (unsigned long long)h.vocabulary_bytes,
                  (unsigned long long)h.tree_bytes, (unsigned long long)h.place_words_bytes,
                  (unsigned long long)h.inverted_index_bytes);
    else
      std::printf("  no place recognition (exported from a map without a vocabulary)\n");
  }
  return 0;
}

int info(const std::string& path, bool json) {
  if (is_bundle(path)) return bundle_info(path, json, false);
  if (is_vocabulary(path)) return vocabulary_info(path, json, false);
  dub4::mapstore::MapDb db;
  std::vector<dub4::mapstore::ExperienceInfo> exps;
  dub4::mapstore::GraphArrays g;
  dub4::mapstore::Result r = db.open_read_only(path);  // info never modifies the file
  if (r) r = db.experiences(exps);
  if (r) r = db.load_graph(g);
  std::size_t landmarks = 0;
  std::vector<dub4::mapstore::StoredLandmark> lms;
  for (std::size_t i = 0; r && i < g.node_ids.size(); ++i) {
    r = db.landmarks(g.node_ids[i], lms);
    landmarks += lms.size();
  }
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  std::int64_t patch_detectors = 0;
  std::vector<std::int64_t> places;
  if (r) r = db.patch_detector_count(patch_detectors);
  if (r) r = db.patch_places(places);
  dub4::mapstore::PlaceVocabulary vocabulary;
  bool has_vocabulary = false;
  if (r) r = db.vocabulary(vocabulary, has_vocabulary);
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  std::vector<std::pair<std::string, std::int64_t>> sizes;
  if (auto s = db.bytes_by_table(sizes); !s) std::fprintf(stderr, "dub4-map: %s\n", s.message.c_str());
  std::int64_t total = 0;
  for (const auto& [name, bytes] : sizes) total += bytes;
  if (json) {
    std::printf("{\"schema_version\": %d, \"experiences\": %zu, \"nodes\": %zu, \"edges\": %zu, \"landmarks\": %zu, "
                "\"patch_detectors\": %lld, \"patch_places\": %zu, \"vocabulary_words\": %u, \"bytes\": %lld, "
                "\"bytes_by_table\": {",
                db.schema_version(), exps.size(), g.node_ids.size(), g.edges.size() / 2, landmarks,
                (long long)patch_detectors, places.size(), vocabulary.vocabulary.word_count, (long long)total);
    for (std::size_t i = 0; i < sizes.size(); ++i)
      std::printf("%s\"%s\": %lld", i ? ", " : "", sizes[i].first.c_str(), (long long)sizes[i].second);
    std::printf("}}\n");
  } else {
    std::printf("%s: %zu experiences, %zu nodes, %zu edges, %zu landmarks, %lld patch detectors at %zu places, %lld bytes\n",
                path.c_str(), exps.size(), g.node_ids.size(), g.edges.size() / 2, landmarks, (long long)patch_detectors,
                places.size(), (long long)total);
    if (const int v = db.schema_version(); v < dub4::mapstore::kSchemaVersion)
      std::printf("  schema %d, older than this build's %d: read as it is (the next dub4-map build or merge migrates it)\n", v,
                  dub4::mapstore::kSchemaVersion);
    if (has_vocabulary)
      std::printf("  vocabulary: %u words; %s\n", vocabulary.vocabulary.word_count, vocabulary.provenance.c_str());
    else
      std::printf("  no vocabulary (no place recognition in its bundles: dub4-map build --vocab)\n");
    for (const auto& [name, bytes] : sizes) std::printf("  %-28s %12lld bytes\n", name.c_str(), (long long)bytes);
  }
  return 0;
}

int merge(const std::vector<std::string>& journals, const std::string& map_path, const std::string& calib_path,
          bool skip_merged) {
  dub4::mapstore::MergeOptions options;
  dub4::StereoCalib calib;
  if (!calib_path.empty()) {
    if (auto st = dub4::hal::read_calib(calib_path, calib); !st) {
      std::fprintf(stderr, "dub4-map: %s\n", st.message);
      return 1;
    }
    options.calibration = &calib;
  }
  dub4::mapstore::MapDb db;
  if (auto r = db.open(map_path, false); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  for (const std::string& journal : journals) {
    dub4::host::Heartbeat beat("merge " + journal);  // the merge reports no progress of its own
    const dub4::mapstore::MergeReport rep = dub4::mapstore::merge_journal(db, journal, options);
    beat.stop(rep.ok() ? "done" : "failed");
    if (!rep.ok() && skip_merged && rep.error == dub4::mapstore::MergeError::AlreadyMerged) {
      std::printf("%s: already merged into %s, skipped\n", journal.c_str(), map_path.c_str());
      continue;
    }
    if (!rep.ok()) {
      std::fprintf(stderr, "dub4-map: merge: %s: %s\n", dub4::mapstore::merge_error_name(rep.error), rep.message.c_str());
      return 1;
    }
    std::printf("%s: journal %s (pod %s, map revision %llu): %d experiences, %d nodes, %lld landmarks, %d loop closures, "
                "%d path edges merged into %s",
                journal.c_str(), rep.uuid.c_str(), rep.pod_id.c_str(), (unsigned long long)rep.map_revision, rep.experiences,
                rep.nodes, rep.landmarks, rep.loop_closures, rep.path_edges, map_path.c_str());
    if (rep.already_present) std::printf(" (%d experiences were already there from an interrupted merge)", rep.already_present);
    if (rep.path_edges_skipped)  // edges into experiences the pod could not write (e.g. its flash was full)
      std::printf("; %d path edges skipped, %d bridges over them", rep.path_edges_skipped, rep.path_bridges);
    std::printf("\n");
    if (rep.closures_searched)
      std::printf("%s: %d loop closures along the new experiences (%d node matches tried), besides their anchor and resume "
                  "links\n",
                  journal.c_str(), rep.closures_along, rep.closure_attempts);
    else
      std::printf("%s: %s\n", journal.c_str(), rep.closures_note.c_str());
  }
  return 0;
}

int usage_error(const std::string& what, const cli::Command* c = nullptr) { return cli::usage_error(what, c, "dub4-map"); }

}  // namespace

static int program_main(int argc, char** argv) {
  Options o;
  const cli::Command commands[] = {build_command(o), export_command(o), info_command(o), verify_command(o),
                                   merge_command(o), vocab_command(o), ingest_command(o), close_command(o),
                                   dump_command(o), regions_command(o)};
  const std::string name = argc > 1 ? argv[1] : "";
  if (name == "--help" || name == "-h") {
    std::vector<const cli::Command*> all;
    for (const auto& c : commands) all.push_back(&c);
    std::printf("%s", cli::help("dub4-map", "Builds, exports, inspects and merges into the experience map.", all).c_str());
    return 0;
  }
  const cli::Command* c = nullptr;
  for (const auto& k : commands)
    if (k.name == "dub4-map " + name) c = &k;
  if (!c) return usage_error(name.empty() ? "dub4-map: no command" : "dub4-map: unknown command " + name);
  if (cli::wants_help(argc - 2, argv + 2)) {
    std::printf("%s", cli::help(*c).c_str());
    return 0;
  }
  if (std::string error; !cli::parse(*c, argc - 2, argv + 2, error)) return usage_error(error, c);
  if (name == "build" && o.inputs.empty() && !o.vocab_given)
    return usage_error("dub4-map build: no log (without a log, name a --vocab to give the map)", c);
  if (name == "build") return build(o.inputs, o.map, o.cues, o.vocab, o.vocab_given, o.min_nodes, o.min_tracked);
  if (name == "vocab") return vocab(o.inputs, o.out, o.train, o.max_descriptors);
  if (name == "export") return export_map(o.inputs[0], o.out, o.region, o.regions);
  if (name == "regions") return regions(o.inputs[0], o.regions, o.json);
  if (name == "info") return info(o.inputs[0], o.json);
  if (name == "merge") return merge(o.inputs, o.map, o.calib, o.skip_merged);
  if (name == "ingest") return ingest(o.inputs[0], o.out, o.cues);
  if (name == "close") return close_map(o.inputs, o.map, o.vocab, o.vocab_given);
  if (name == "dump") return dump(o.inputs[0], o.json);
  const std::string& path = o.inputs[0];  // verify
  if (is_bundle(path)) return bundle_info(path, false, true);
  if (is_vocabulary(path)) return vocabulary_info(path, false, true);
  std::vector<std::string> notes;
  if (auto r = dub4::mapstore::verify_map_file(path, &notes); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  for (const std::string& n : notes) std::printf("%s: note: %s\n", path.c_str(), n.c_str());
  std::printf("%s: ok\n", path.c_str());
  return 0;
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-map", argc, argv, program_main); }
