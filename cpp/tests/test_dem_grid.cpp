#include <doctest/doctest.h>

#include <algorithm>
#include <random>

#include "clumpcore/dem/grid.hpp"

using namespace clumpcore::dem;

TEST_CASE("cell grid finds exactly the brute-force pairs, radii spanning 100:1") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 1500;
  std::vector<double> x(n), y(n), r(n);
  for (int i = 0; i < n; ++i) {
    x[i] = u(rng) * 100, y[i] = u(rng) * 60;
    r[i] = i % 50 == 0 ? 5.0 : 0.05 + 0.45 * u(rng);  // a few large bodies among small
  }
  const double gap = 0.1;
  std::vector<std::pair<int32_t, int32_t>> brute;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double dx = x[j] - x[i], dy = y[j] - y[i], s = r[i] + r[j] + gap;
      if (dx * dx + dy * dy < s * s) brute.emplace_back(i, j);
    }
  CellGrid g;
  const auto p1 = g.pairs(x, y, r, gap, 1);
  const auto p2 = g.pairs(x, y, r, gap, 2);
  CHECK(p1 == brute);
  CHECK(p2 == brute);
  CHECK(brute.size() > 100);
  // a body far away does not blow up the grid
  x[3] = 1e6;
  const auto p3 = g.pairs(x, y, r, gap, 1);
  CHECK(g.cells() <= 3LL * (4 * n + 16));
  CHECK(std::none_of(p3.begin(), p3.end(), [](auto& p) { return p.first == 3 || p.second == 3; }));
}
