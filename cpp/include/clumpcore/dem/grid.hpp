// Broad phase on a uniform cell grid. Each body (a bounding disc) is filed in every cell its box
// overlaps, and a pair is reported only from the cell holding the low corner of the two boxes'
// intersection, so bodies of very different sizes share one grid and no pair is reported twice.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace clumpcore::dem {

class CellGrid {
 public:
  /// Pairs (i < j) whose discs (x, y, r) come within `gap` of each other, sorted. The cell size
  /// follows the median disc; `threads` only changes speed, never the result.
  std::vector<std::pair<int32_t, int32_t>> pairs(const std::vector<double>& x,
                                                 const std::vector<double>& y,
                                                 const std::vector<double>& r, double gap,
                                                 int threads);
  double cell_size() const { return cell_; }
  long long cells() const { return static_cast<long long>(nx_) * ny_; }

 private:
  double cell_ = 0, x0_ = 0, y0_ = 0;
  int nx_ = 0, ny_ = 0;
  std::vector<int32_t> start_, items_;
};

}  // namespace clumpcore::dem
