// The floor broad phase: near() of mobman/core/distances/broad_phase.py on the arrays that module builds
// (floor_grid): the obstacles filed in the cells a rectangle meets, and the ones of every query, increasing.
// Shared by the kernels (Pr's detour) and the distances (footprint and arm pairs).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace mobman_grid {

constexpr int64_t kHalfRange = int64_t(1) << 20;  // broad_phase._HALF_RANGE

struct FloorGrid {
  bool active = false;  // false: no grid, every obstacle is a candidate
  double cell = 0.5;    // [m]
  std::vector<int64_t> keys, starts, members, always;

  // broad_phase._cell_range
  void cell_range(double low, double high, int64_t& first, int64_t& last) const {
    first = std::isfinite(low) ? static_cast<int64_t>(std::floor(low / cell)) : -kHalfRange;
    last = std::isfinite(high) ? static_cast<int64_t>(std::floor(high / cell)) : kHalfRange - 1;
    first = std::max(first, -kHalfRange), last = std::min(last, kHalfRange - 1);
  }

  static int64_t key(int64_t ix, int64_t iy) { return (ix + kHalfRange) * (2 * kHalfRange) + (iy + kHalfRange); }

  void add_cell(size_t row, std::vector<int>& out) const {
    for (int64_t j = starts[row]; j < starts[row + 1]; ++j) out.push_back(static_cast<int>(members[j]));
  }

  // the candidates near [x0, x1] x [y0, y1] in W [m] into out (cleared first), increasing, each once
  void near(double x0, double y0, double x1, double y1, std::vector<int>& out) const {
    out.clear();
    for (int64_t k : always) out.push_back(static_cast<int>(k));
    int64_t ix0, ix1, iy0, iy1;
    cell_range(x0, x1, ix0, ix1);
    cell_range(y0, y1, iy0, iy1);
    if (ix1 < ix0 || iy1 < iy0 || keys.empty()) return;
    const size_t added = out.size();
    if (static_cast<double>(ix1 - ix0 + 1) * static_cast<double>(iy1 - iy0 + 1) > static_cast<double>(keys.size())) {
      for (size_t row = 0; row < keys.size(); ++row) {  // a rectangle larger than the world's filed cells
        const int64_t ix = keys[row] / (2 * kHalfRange) - kHalfRange, iy = keys[row] % (2 * kHalfRange) - kHalfRange;
        if (ix >= ix0 && ix <= ix1 && iy >= iy0 && iy <= iy1) add_cell(row, out);
      }
    } else {
      for (int64_t ix = ix0; ix <= ix1; ++ix) {
        auto from = std::lower_bound(keys.begin(), keys.end(), key(ix, iy0));
        for (auto it = from; it != keys.end() && *it <= key(ix, iy1); ++it) add_cell(it - keys.begin(), out);
      }
    }
    if (out.size() == added) return;  // the always list alone is increasing
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }
};

}  // namespace mobman_grid
