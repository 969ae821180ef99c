#pragma once
// The pod's configuration (issue #6): every capacity and parameter the pod runtime sets at init, in
// one place. PodConfig aggregates the modules' own Config structs (their in-class defaults are the
// defaults); the parameter table (param_table.h) names each field once with its type, default, range
// and documentation, and drives YAML load/write, command-line overrides, describe and validation.
// The modules never read files: only this layer does.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/localise/localiser.h"
#include "core/vo/visual_odometry.h"
#include "firmware/journal/journal_types.h"
#include "firmware/pipeline/frame_pipeline.h"
#include "firmware/runtime/worker_pool.h"
#include "mapstore/map_bundle.h"

namespace dub4::config {

// The frame path's clock (firmware/runtime/frame_clock.h): the wall clock on a vehicle; the virtual
// clock, which charges modelled costs against the same budget, for deterministic replay and tests.
enum class FrameClockKind : std::uint8_t { wall, virtual_clock };
const char* frame_clock_name(FrameClockKind k);  // "wall" | "virtual"

struct PodSettings {
  double rate_hz = 16;             // camera frames per second the frame loop runs at
  double status_rate_hz = 10;      // status frames per second on CAN
  int sensor_timeout_periods = 3;  // frame periods without a frame before the camera counts as lost
  // Bundle node where the pod starts; -1: wherever place recognition (the map's FAB-MAP) finds it,
  // or node 0 when the map has no vocabulary.
  long long start_node = -1;
  std::string camera;              // "log:DIR" (live cameras later); empty: not set
  std::string can = "none";        // "socketcan:IFACE" | "candump:FILE" | "none"
  bool mlockall = true;            // lock every page after init so no frame ever page-faults
  double publish_margin_ms = 2;    // kept free at the end of the frame period for CAN output
  FrameClockKind clock = FrameClockKind::wall;
  // The run's records, fixed whatever the run's length: the last pose_records poses (also the queue
  // in front of the pose log file), and frame latencies as a histogram of latency_bin_us bins up to
  // latency_range_ms (beyond it: counted in the last bin; the maximum is kept exactly).
  std::uint32_t pose_records = 4096;
  std::uint32_t latency_bin_us = 50;
  std::uint32_t latency_range_ms = 1000;
  // What init may reserve for the capacities (pod_memory_budget), MiB: a configuration that needs
  // more is refused by validate_pod_config before anything is allocated (issue 14: a 6 GB map cache
  // passed validation and ended in std::bad_alloc). The default pod.yml needs about 200 MiB.
  std::uint32_t memory_ceiling_mb = 512;
};

// The frame pipeline's own parameters (firmware/pipeline/frame_pipeline.h, whose defaults these are):
// coasting on a constant-velocity model when VO fails.
struct PipelineSettings {
  double coast_sigma_fraction = pipeline::PipelineConfig{}.coast_sigma_fraction;
  double coast_sigma_m = pipeline::PipelineConfig{}.coast_sigma_m;
  double coast_sigma_deg = pipeline::PipelineConfig{}.coast_sigma_deg;
  bool cue_thread = pipeline::PipelineConfig{}.cue_thread;
  double lost_after_blind_s = pipeline::PipelineConfig{}.lost_after_blind_s;
  // Unreadable camera frames in a row before the pod stops (firmware/pod/pod_runtime.h); 0: never.
  int max_consecutive_bad_frames = 32;
  pipeline::PatchCueConfig patches;  // the patch cue's switch and ACF parameters (cues.patch.*)
};

struct MapSettings {
  std::string path;                   // the pod map bundle; empty: not set
  mapstore::BundleCapacity capacity;  // node cache and prefetch region
  double prefetch_radius_m = 17;      // search radius plus 5 m: the robot moves before the next prefetch
};

struct JournalSettings {
  std::string path;                   // the on-board journal of new experiences; empty: none
  journal::JournalCapacity capacity;  // what it holds until its writer thread catches up
  double min_experience_m = 5;        // shorter failed stretches are bridged by VO (as dub4-eval scores it)
};

struct PodConfig {
  PodSettings pod;
  VoConfig vo;
  PointCueConfig cues;  // the point cues the localiser matches (brief-gray is VO's own)
  LocaliserConfig localiser;
  PipelineSettings pipeline;
  MapSettings map;
  runtime::PoolConfig pool;
  JournalSettings journal;
};

// Reads a YAML file (%YAML:1.0, nested maps of the table's dotted names) onto cfg: missing keys keep
// the value cfg has. Unknown or duplicate keys, wrong types, out-of-range values, malformed YAML, a
// file over yaml::Limits{}.max_bytes and an unreadable file are errors naming the file, the line, the
// key and the allowed range; cfg is then unchanged. The reader is core/common/yaml_text.h's (bounded,
// no recursion, never throws: docs/HARDENING.md).
bool load_pod_config(const std::string& path, PodConfig& cfg, std::string& error);
// The same from memory, `name` starting every error (the fuzz target's entry point, issue 14; keep
// the name stable). Never throws, hangs or crashes on any text.
bool parse_pod_config_text(std::string_view text, const std::string& name, PodConfig& cfg, std::string& error);
// Every parameter with its documentation as comments; load_pod_config of it gives cfg back exactly.
std::string pod_config_yaml(const PodConfig& cfg);
bool write_pod_config(const std::string& path, const PodConfig& cfg, std::string& error);

// "NAME=VALUE" with a table name, e.g. "localiser.search_radius_m=15"; the same types and ranges as
// the YAML. Bool: true|false; enums by name; strings as written (no quotes). cfg unchanged on error.
bool apply_override(std::string_view assignment, PodConfig& cfg, std::string& error);

// One line per parameter: name, value (with the default when it differs), documentation.
std::string describe_pod_config(const PodConfig& cfg);

// Every field's range and form, then the cross-field constraints (pool vs localiser capacities, VO vs
// localiser vs map vs journal capacities, prefetch radius vs search radius). One message per problem,
// each naming the parameters involved; empty when the configuration is usable.
std::vector<std::string> validate_pod_config(const PodConfig& cfg);

// What init reserves for the capacities, in bytes: the buffers each module sizes from them (see
// memory_budget.cpp), not fixed-size members or allocator overhead. Image-sized buffers are counted
// only when the image size is given (it comes from the camera at open).
struct PodMemoryBudget {
  std::uint64_t map_cache = 0;   // MapBundle's node cache: equals MapBundle::cache_bytes()
  std::uint64_t map_search = 0;  // MapBundle's prefetch graph search
  std::uint64_t localiser = 0;   // candidate search, ranking, path memory, recent attempts, matchers
  std::uint64_t vo = 0;          // VisualOdometry's per-feature buffers and image planes
  std::uint64_t cues = 0;        // PointCues: the other cues' images, features and SURF extractor
  std::uint64_t patches = 0;     // the patch cue's ACF extractor and channels (FramePipeline); 0 when off
  std::uint64_t journal = 0;     // PodJournal's experience slots and path rings; 0 without journal.path
  std::uint64_t records = 0;     // the pod's pose ring and latency histogram (pod.pose_records, pod.latency_*)
  std::uint64_t total() const { return map_cache + map_search + localiser + vo + cues + patches + journal + records; }
};
PodMemoryBudget pod_memory_budget(const PodConfig& cfg, int image_width = 0, int image_height = 0);
std::uint64_t pod_memory_budget_bytes(const PodConfig& cfg, int image_width = 0, int image_height = 0);
// The budget against pod.memory_ceiling_mb: empty when it fits, else one message with the figures:
// "pod.memory_ceiling_mb: the capacities need N bytes (X MiB) at init, more than the ceiling of M MiB:
// map cache A, ..., records R bytes". validate_pod_config runs it without an image size; `dub4 run`
// again with the camera's, before init.
std::string memory_ceiling_problem(const PodConfig& cfg, int image_width = 0, int image_height = 0);

}  // namespace dub4::config
