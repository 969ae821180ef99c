#include "tools/common/patch_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <memory>
#include <thread>

#include <sched.h>

namespace dub4::host {

// The CPUs this process may run on: its affinity mask (taskset, a Slurm task's CPUs, a cpuset), not
// every CPU of the machine; hardware_concurrency() where the mask cannot be read.
int usable_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
  return std::max(1, int(std::thread::hardware_concurrency()));
}

namespace {

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct FrameAcf {
  std::vector<std::uint8_t> left, right;
};

}  // namespace

mapstore::Result mine_patches(mapstore::MapDb& db, hal::RectifyingSource& src, const std::vector<Eigen::Isometry3d>& T_exp_frame,
                              const std::vector<StageNode>& nodes, const PatchStageConfig& cfg,
                              const std::function<void(const char*, int, int)>& progress, PatchStageSummary& sum) {
  const auto t0 = std::chrono::steady_clock::now();
  sum = PatchStageSummary{};
  if (nodes.empty()) return {};
  const StereoCalib& c = src.calib();
  const int ch = src.channels();
  const int n_frames = int(T_exp_frame.size());
  // Distance driven up to each frame (VO), and the places: every place_spacing_m, one node.
  std::vector<double> s(std::size_t(n_frames), 0.0);
  for (int i = 1; i < n_frames; ++i)
    s[std::size_t(i)] = s[std::size_t(i - 1)] + (T_exp_frame[std::size_t(i)].translation() - T_exp_frame[std::size_t(i - 1)].translation()).norm();
  std::vector<int> places;  // indices into nodes
  double last = -1e30;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const double d = s[std::size_t(nodes[k].frame)];
    if (d - last >= cfg.place_spacing_m) places.push_back(int(k)), last = d;
  }
  const double reach = cfg.mining.alias_m + 0.5;
  const int threads = std::max(1, cfg.threads > 0 ? cfg.threads : usable_cpus());
  std::vector<std::unique_ptr<PatchMiner>> miners;
  for (int t = 0; t < threads; ++t) miners.push_back(std::make_unique<PatchMiner>(c, cfg.mining));
  AcfExtractor acf(c.width, c.height);
  const std::size_t acf_bytes = AcfExtractor::output_bytes(c.width, c.height);
  std::map<int, FrameAcf> cache;
  std::vector<std::uint8_t> l(std::size_t(c.width) * c.height * ch), r(l.size());
  const bool order = rgb_channel_order(c);
  const auto load = [&](int i) -> mapstore::Result {
    if (cache.count(i)) return {};
    const ImageU8 lv = make_view(l.data(), c.width, c.height, ch), rv = make_view(r.data(), c.width, c.height, ch);
    if (auto st = src.read_frame(i, lv, rv); !st) return mapstore::Result::error(st.message);
    FrameAcf f;
    f.left.resize(acf_bytes);
    f.right.resize(acf_bytes);
    if (acf.compute(as_const(lv), order, f.left.data()).empty() || acf.compute(as_const(rv), order, f.right.data()).empty())
      return mapstore::Result::error("patch mining: frame " + std::to_string(i) + " has the wrong size for ACF");
    cache.emplace(i, std::move(f));
    return {};
  };
  const auto view = [&](const std::vector<std::uint8_t>& b) { return AcfView{b.data(), acf.cells_w(), acf.cells_h()}; };
  struct Job {
    int place = 0;  // index into nodes
    std::vector<MiningFrame> frames;
    int self = 0;
    std::vector<AcfView> elsewhere;
    std::vector<std::uint8_t> rgb, rgb_right;
    std::vector<PatchLandmark> bank;
    MiningStats stats;
    double cpu = 0;
  };
  std::vector<std::vector<PatchLandmark>> banks(places.size());
  for (std::size_t p0 = 0; p0 < places.size(); p0 += std::size_t(threads)) {
    const std::size_t p1 = std::min(places.size(), p0 + std::size_t(threads));
    std::vector<Job> jobs(p1 - p0);
    for (std::size_t p = p0; p < p1; ++p) {
      Job& j = jobs[p - p0];
      j.place = places[p];
      const StageNode& pn = nodes[std::size_t(j.place)];
      const double sp = s[std::size_t(pn.frame)];
      const Eigen::Isometry3d T_place_exp = T_exp_frame[std::size_t(pn.frame)].inverse();
      std::vector<int> idx;
      for (int i = pn.frame; i >= 0 && sp - s[std::size_t(i)] <= reach; --i) idx.push_back(i);
      for (int i = pn.frame + 1; i < n_frames && s[std::size_t(i)] - sp <= reach; ++i) idx.push_back(i);
      std::sort(idx.begin(), idx.end());
      // Negatives from about elsewhere_m behind and ahead.
      std::vector<int> far;
      for (double target : {sp - cfg.elsewhere_m, sp + cfg.elsewhere_m}) {
        if (target < 0 || target > s.back()) continue;
        const int i = int(std::lower_bound(s.begin(), s.end(), target) - s.begin());
        if (i < n_frames) far.push_back(i);
      }
      for (int i : idx)
        if (auto res = load(i); !res) return res;
      for (int i : far)
        if (auto res = load(i); !res) return res;
      for (int i : idx) {
        MiningFrame f;
        f.left = view(cache.at(i).left);
        f.right = view(cache.at(i).right);
        f.T_place_vehicle = T_place_exp * T_exp_frame[std::size_t(i)];
        if (i == pn.frame) j.self = int(j.frames.size());
        j.frames.push_back(f);
      }
      for (int i : far) j.elsewhere.push_back(view(cache.at(i).left));
      // The place's own image, for the synthetic variants.
      j.rgb.resize(l.size());
      j.rgb_right.resize(l.size());
      const ImageU8 lv = make_view(j.rgb.data(), c.width, c.height, ch), rv = make_view(j.rgb_right.data(), c.width, c.height, ch);
      if (auto st = src.read_frame(pn.frame, lv, rv); !st) return mapstore::Result::error(st.message);
    }
    std::vector<std::thread> pool;
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      const auto work = [&, k] {
        Job& j = jobs[k];
        const double c0 = cpu_seconds();
        const ConstImageU8 rgb{j.rgb.data(), c.width, c.height, ch, std::ptrdiff_t(c.width) * ch};
        const ConstImageU8 rgb_r{j.rgb_right.data(), c.width, c.height, ch, std::ptrdiff_t(c.width) * ch};
        j.bank = miners[k]->mine(rgb, rgb_r, order, j.frames.data(), int(j.frames.size()), j.self, j.elsewhere.data(),
                                 int(j.elsewhere.size()), std::uint64_t(nodes[std::size_t(j.place)].frame) * 0x9E3779B97F4A7C15ull + 1,
                                 &j.stats);
        j.cpu = cpu_seconds() - c0;
      };
      if (jobs.size() == 1) work();
      else pool.emplace_back(work);
    }
    for (auto& t : pool) t.join();
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      banks[p0 + k] = std::move(jobs[k].bank);
      sum.stats += jobs[k].stats;
      sum.mine_seconds += jobs[k].cpu;
    }
    // Frames behind every later place's window are not needed again.
    const double next_s = p1 < places.size() ? s[std::size_t(nodes[std::size_t(places[p1])].frame)] - reach - cfg.elsewhere_m - 1 : 1e30;
    for (auto it = cache.begin(); it != cache.end();)
      it = s[std::size_t(it->first)] < next_s ? cache.erase(it) : std::next(it);
    if (progress) progress("patches", int(p1), int(places.size()));
  }
  // Write the banks, then every node's nearest place (along the experience).
  std::vector<int> with_bank;
  for (std::size_t p = 0; p < places.size(); ++p) {
    if (banks[p].empty()) continue;
    if (auto res = db.put_patch_bank(nodes[std::size_t(places[p])].id, banks[p]); !res) return res;
    with_bank.push_back(places[p]);
    ++sum.places;
    sum.detectors += int(banks[p].size());
  }
  if (!with_bank.empty()) {
    std::size_t q = 0;
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const double d = s[std::size_t(nodes[k].frame)];
      while (q + 1 < with_bank.size() &&
             std::fabs(s[std::size_t(nodes[std::size_t(with_bank[q + 1])].frame)] - d) <=
                 std::fabs(s[std::size_t(nodes[std::size_t(with_bank[q])].frame)] - d))
        ++q;
      const StageNode& pn = nodes[std::size_t(with_bank[q])];
      const Eigen::Isometry3d T_node_place = nodes[k].T_exp_node.inverse() * pn.T_exp_node;
      if (auto res = db.put_patch_ref(nodes[k].id, pn.id, T_node_place); !res) return res;
    }
  }
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {};
}

}  // namespace dub4::host
