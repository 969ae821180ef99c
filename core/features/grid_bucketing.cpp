#include "core/features/grid_bucketing.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>

namespace dub4 {
namespace {

using CellIndex = std::array<std::uint32_t, kMaxBucketCells + 1>;

// Integer cell arithmetic, so that a pixel's cell never depends on float rounding.
struct Grid {
  int cols, rows, width, height;

  int cell(const Keypoint& k) const {
    const int cx = std::clamp(int(std::floor(k.x)) * cols / width, 0, cols - 1);
    const int cy = std::clamp(int(std::floor(k.y)) * rows / height, 0, rows - 1);
    return cy * cols + cx;
  }
};

// Groups kps by cell in place (American flag sort: each keypoint is swapped straight into its
// cell's region), filling start[c] .. start[c + 1] with cell c's keypoints. O(n), no scratch.
void group_by_cell(IVector<Keypoint>& kps, const Grid& grid, int cells, CellIndex& start) {
  start.fill(0);
  for (const Keypoint& k : kps) ++start[std::size_t(grid.cell(k) + 1)];
  for (int c = 0; c < cells; ++c) start[c + 1] += start[c];
  CellIndex next = start;  // first position of each cell not yet known to hold its own keypoints
  for (int c = 0; c < cells; ++c)
    while (next[c] < start[c + 1]) {
      const int home = grid.cell(kps[next[c]]);
      if (home == c)
        ++next[c];
      else
        std::swap(kps[next[c]], kps[next[home]++]);
    }
}

}  // namespace

bool bucket_keypoints(IVector<Keypoint>& kps, int width, int height, const BucketConfig& cfg,
                      IVector<Keypoint>& out) {
  out.clear();
  if (width <= 0 || height <= 0 || cfg.cols < 1 || cfg.rows < 1 || cfg.per_cell < 1 ||
      cfg.cols * cfg.rows > kMaxBucketCells)
    return false;
  const Grid grid{cfg.cols, cfg.rows, width, height};
  const int cells = cfg.cols * cfg.rows;
  CellIndex start;
  group_by_cell(kps, grid, cells, start);
  // Only each cell's per_cell strongest matter; bring them, in order, to the front of its region.
  for (int c = 0; c < cells; ++c) {
    Keypoint* first = kps.begin() + start[c];
    Keypoint* last = kps.begin() + start[c + 1];
    std::partial_sort(first, first + std::min<std::ptrdiff_t>(cfg.per_cell, last - first), last, stronger_keypoint);
  }

  for (std::uint32_t rank = 0; rank < std::uint32_t(cfg.per_cell); ++rank) {
    std::size_t candidates = 0;
    for (int c = 0; c < cells; ++c) candidates += (start[c + 1] - start[c] > rank);
    if (candidates == 0) break;
    const std::size_t room = out.capacity() - out.size();
    if (candidates <= room) {
      for (int c = 0; c < cells; ++c)
        if (start[c + 1] - start[c] > rank) out.push_back(kps[start[c] + rank]);
      continue;
    }
    // Last, partial rank: gather its candidates at the front by swapping (ranks < rank are already
    // copied, and every later candidate sits beyond the gathering position), then take the best.
    std::size_t j = 0;
    for (int c = 0; c < cells; ++c)
      if (start[c + 1] - start[c] > rank) std::swap(kps[j++], kps[start[c] + rank]);
    std::partial_sort(kps.begin(), kps.begin() + room, kps.begin() + candidates, stronger_keypoint);
    for (std::size_t i = 0; i < room; ++i) out.push_back(kps[i]);
    break;
  }
  return true;
}

}  // namespace dub4
