#include "clumpcore/dem/grid.hpp"

#include <algorithm>
#include <cmath>

namespace clumpcore::dem {

std::vector<std::pair<int32_t, int32_t>> CellGrid::pairs(const std::vector<double>& x,
                                                         const std::vector<double>& y,
                                                         const std::vector<double>& r,
                                                         double gap, int threads) {
  const int n = static_cast<int>(x.size());
  std::vector<std::pair<int32_t, int32_t>> out;
  if (n < 2) return out;
  const double h = 0.5 * gap;  // each box grows by half the gap
  // box of everything, cell size from the median box
  double xl = x[0], xh = x[0], yl = y[0], yh = y[0];
  std::vector<double> sizes(n);
  for (int i = 0; i < n; ++i) {
    xl = std::min(xl, x[i] - r[i]), xh = std::max(xh, x[i] + r[i]);
    yl = std::min(yl, y[i] - r[i]), yh = std::max(yh, y[i] + r[i]);
    sizes[i] = 2 * (r[i] + h);
  }
  std::nth_element(sizes.begin(), sizes.begin() + n / 2, sizes.end());
  cell_ = sizes[n / 2];
  // keep the grid to a few cells per body even when a body is far away
  const double w = xh - xl + 2 * h, hgt = yh - yl + 2 * h;
  const double max_cells = 4.0 * n + 16;
  if ((w / cell_) * (hgt / cell_) > max_cells) cell_ = std::sqrt(w * hgt / max_cells);
  if (std::min(w, hgt) < cell_) cell_ = std::max(cell_, std::max(w, hgt) / max_cells);
  x0_ = xl - h, y0_ = yl - h;
  nx_ = std::max(1, static_cast<int>(std::ceil(w / cell_)) + 1);
  ny_ = std::max(1, static_cast<int>(std::ceil(hgt / cell_)) + 1);
  auto cx = [&](double v) { return std::clamp(static_cast<int>((v - x0_) / cell_), 0, nx_ - 1); };
  auto cy = [&](double v) { return std::clamp(static_cast<int>((v - y0_) / cell_), 0, ny_ - 1); };

  // counting sort of (cell, body) entries
  const size_t ncell = static_cast<size_t>(nx_) * ny_;
  start_.assign(ncell + 1, 0);
  for (int i = 0; i < n; ++i)
    for (int j = cy(y[i] - r[i] - h); j <= cy(y[i] + r[i] + h); ++j)
      for (int k = cx(x[i] - r[i] - h); k <= cx(x[i] + r[i] + h); ++k)
        ++start_[static_cast<size_t>(j) * nx_ + k + 1];
  for (size_t c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
  items_.resize(start_[ncell]);
  std::vector<int32_t> fill(start_.begin(), start_.end() - 1);
  for (int i = 0; i < n; ++i)
    for (int j = cy(y[i] - r[i] - h); j <= cy(y[i] + r[i] + h); ++j)
      for (int k = cx(x[i] - r[i] - h); k <= cx(x[i] + r[i] + h); ++k)
        items_[fill[static_cast<size_t>(j) * nx_ + k]++] = i;

  // pairs per cell, each from the cell of its boxes' common low corner
  const long long nc = static_cast<long long>(ncell);
#pragma omp parallel num_threads(threads)
  {
    std::vector<std::pair<int32_t, int32_t>> mine;
#pragma omp for schedule(static) nowait
    for (long long c = 0; c < nc; ++c) {
      const int cxi = static_cast<int>(c % nx_), cyi = static_cast<int>(c / nx_);
      for (int32_t p = start_[c]; p < start_[c + 1]; ++p) {
        const int i = items_[p];
        for (int32_t q = p + 1; q < start_[c + 1]; ++q) {
          const int j = items_[q];
          const double lx = std::max(x[i] - r[i], x[j] - r[j]) - h;
          const double ly = std::max(y[i] - r[i], y[j] - r[j]) - h;
          if (cx(lx) != cxi || cy(ly) != cyi) continue;
          const double dx = x[j] - x[i], dy = y[j] - y[i], s = r[i] + r[j] + gap;
          if (dx * dx + dy * dy >= s * s) continue;
          mine.emplace_back(std::min(i, j), std::max(i, j));
        }
      }
    }
#pragma omp critical
    out.insert(out.end(), mine.begin(), mine.end());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace clumpcore::dem
