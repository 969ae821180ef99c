// dub4-map: builds and inspects the host's experience map (SQLite).
//   build LOG... --map host.db   run VO over each log and append it as an experience: one node per
//                                metre (VO's node decision), odometry edges with VO transforms and
//                                covariances, the node's landmarks; each experience in one transaction
//   info host.db [--json]        experiences, nodes, edges, landmarks
//   verify host.db               schema, foreign keys, landmark checksums; non-zero exit on a fault
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <cstring>
#include <string>
#include <vector>

#include "core/vo/visual_odometry.h"
#include "hal/camera/rectifying_source.h"
#include "mapstore/map_db.h"
#include "tools/common/png_io.h"

namespace {

const char* kUsage =
    "usage: dub4-map build LOG... --map host.db\n"
    "       dub4-map info host.db [--json]\n"
    "       dub4-map verify host.db\n";

int build(const std::vector<std::string>& logs, const std::string& map_path) {
  dub4::mapstore::MapDb db;
  if (auto r = db.open(map_path, true); !r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  const dub4::host::PngDecoder png;
  for (const std::string& dir : logs) {
    dub4::hal::RectifyingSource src;
    if (auto st = dub4::hal::RectifyingSource::open(dir, src, &png); !st) {
      std::fprintf(stderr, "dub4-map: %s\n", st.message);
      return 1;
    }
    const auto& c = src.calib();
    const int ch = src.channels();
    std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * ch), r(l.size());
    dub4::VisualOdometry vo(c, dub4::VoConfig{});
    std::int64_t exp = 0, prev_node = -1;
    const std::string uuid = dir + "@" + std::to_string(::getpid()) + "-" + std::to_string(std::time(nullptr));
    if (auto res = db.begin_experience(uuid, src.log().meta().condition, dir, exp); !res) {
      std::fprintf(stderr, "dub4-map: %s\n", res.message.c_str());
      return 1;
    }
    Eigen::Isometry3d T_node_k = Eigen::Isometry3d::Identity();  // live frame in the last node's frame
    Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
    int nodes = 0;
    const bool tty = isatty(2);
    for (int i = 0; i < src.frame_count(); ++i) {
      if (auto st = src.read_frame(i, dub4::make_view(l.data(), c.width, c.height, ch),
                                   dub4::make_view(r.data(), c.width, c.height, ch));
          !st) {
        std::fprintf(stderr, "dub4-map: %s (experience not written)\n", st.message);
        db.rollback();
        return 1;
      }
      const dub4::VoResult v = vo.process(dub4::as_const(dub4::make_view(l.data(), c.width, c.height, ch)),
                                          dub4::as_const(dub4::make_view(r.data(), c.width, c.height, ch)),
                                          std::uint64_t(i));
      if (v.status == dub4::VoStatus::Ok) {
        T_node_k = T_node_k * v.T_k_km1.inverse();
        cov += v.covariance;  // first-order: per-frame uncertainties add along the chain
      }
      if (!v.new_node) continue;
      std::int64_t node = 0;
      dub4::mapstore::Result res = db.add_node(exp, nodes++, src.log().time(i), node);
      if (res && prev_node >= 0) res = db.add_edge(prev_node, node, dub4::EdgeKind::Odometry, T_node_k, cov);
      if (res) {
        const dub4::VoFrameView f = vo.last_frame();
        std::vector<dub4::mapstore::StoredLandmark> lms;
        for (std::size_t k = 0; k < f.count; ++k) {
          if (!f.has_descriptor[k] || f.landmarks[k].w() == 0) continue;
          dub4::mapstore::StoredLandmark s;
          s.X = f.landmarks[k].cast<float>();
          s.descriptor = f.descriptors[k];
          lms.push_back(s);
        }
        res = db.put_landmarks(node, lms);
      }
      if (!res) {
        std::fprintf(stderr, "dub4-map: %s (experience not written)\n", res.message.c_str());
        db.rollback();
        return 1;
      }
      prev_node = node;
      T_node_k = Eigen::Isometry3d::Identity();
      cov.setZero();
      if (tty && nodes % 20 == 0) std::fprintf(stderr, "\r%s: frame %d/%d, %d nodes", dir.c_str(), i + 1, src.frame_count(), nodes);
    }
    if (auto res = db.commit_experience(); !res) {
      std::fprintf(stderr, "dub4-map: %s\n", res.message.c_str());
      return 1;
    }
    if (tty) std::fprintf(stderr, "\n");
    std::printf("%s: experience %lld, %d nodes\n", dir.c_str(), (long long)exp, nodes);
  }
  return 0;
}

int info(const std::string& path, bool json) {
  dub4::mapstore::MapDb db;
  std::vector<dub4::mapstore::ExperienceInfo> exps;
  dub4::mapstore::GraphArrays g;
  dub4::mapstore::Result r = db.open(path, false);
  if (r) r = db.experiences(exps);
  if (r) r = db.load_graph(g);
  if (!r) {
    std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
    return 1;
  }
  std::size_t landmarks = 0;
  for (std::int64_t id : g.node_ids) {
    std::vector<dub4::mapstore::StoredLandmark> lms;
    if (db.landmarks(id, lms)) landmarks += lms.size();
  }
  std::vector<std::pair<std::string, std::int64_t>> sizes;
  if (auto s = db.bytes_by_table(sizes); !s) std::fprintf(stderr, "dub4-map: %s\n", s.message.c_str());
  std::int64_t total = 0;
  for (const auto& [name, bytes] : sizes) total += bytes;
  if (json) {
    std::printf("{\"experiences\": %zu, \"nodes\": %zu, \"edges\": %zu, \"landmarks\": %zu, \"bytes\": %lld, "
                "\"bytes_by_table\": {",
                exps.size(), g.node_ids.size(), g.edges.size() / 2, landmarks, (long long)total);
    for (std::size_t i = 0; i < sizes.size(); ++i)
      std::printf("%s\"%s\": %lld", i ? ", " : "", sizes[i].first.c_str(), (long long)sizes[i].second);
    std::printf("}}\n");
  } else {
    std::printf("%s: %zu experiences, %zu nodes, %zu edges, %zu landmarks, %lld bytes\n", path.c_str(), exps.size(),
                g.node_ids.size(), g.edges.size() / 2, landmarks, (long long)total);
    for (const auto& [name, bytes] : sizes) std::printf("  %-28s %12lld bytes\n", name.c_str(), (long long)bytes);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  for (const auto& a : args)
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
  if (args.empty()) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  if (args[0] == "build") {
    std::vector<std::string> logs;
    std::string map;
    for (std::size_t i = 1; i < args.size(); ++i) {
      if (args[i] == "--map" && i + 1 < args.size()) map = args[++i];
      else logs.push_back(args[i]);
    }
    if (map.empty() || logs.empty()) {
      std::fprintf(stderr, "dub4-map: build needs LOG... and --map FILE\n%s", kUsage);
      return 2;
    }
    return build(logs, map);
  }
  if (args[0] == "info" && args.size() >= 2) return info(args[1], args.size() > 2 && args[2] == "--json");
  if (args[0] == "verify" && args.size() == 2) {
    dub4::mapstore::MapDb db;
    dub4::mapstore::Result r = db.open(args[1], false);
    if (r) r = db.verify();
    if (!r) {
      std::fprintf(stderr, "dub4-map: %s\n", r.message.c_str());
      return 1;
    }
    std::printf("%s: ok\n", args[1].c_str());
    return 0;
  }
  std::fprintf(stderr, "%s", kUsage);
  return 2;
}
