#pragma once
// Spreads features over the image: at most `per_cell` strongest keypoints in each cell of a
// cols x rows grid, so that a textured patch cannot take the whole feature budget (VO
// conditioning needs features everywhere).
#include "core/common/fixed_vector.h"
#include "core/features/keypoint.h"
#include "core/features/keypoint_order.h"

namespace dub4 {

constexpr int kMaxBucketCells = 1024;

struct BucketConfig {
  int cols = 8;
  int rows = 6;
  int per_cell = 8;
};

// Writes the kept keypoints of `kps` (an image of width x height) to `out`, which is cleared first.
// Output order is by rank: the best of every non-empty cell (cells in raster order), then every
// cell's second best, and so on. If out.capacity() is reached in the middle of a rank, that rank's
// strongest candidates are taken; so a small `out` still covers as many cells as it can.
// `kps` is permuted (grouped by cell) but keeps all its elements. O(n log per_cell + cells),
// in place, no heap.
// False (out empty) if the grid is empty or has more than kMaxBucketCells cells, or per_cell < 1.
bool bucket_keypoints(IVector<Keypoint>& kps, int width, int height, const BucketConfig& cfg,
                      IVector<Keypoint>& out);

}  // namespace dub4
