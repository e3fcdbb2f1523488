#include <doctest/doctest.h>

#include <vector>

#include "clumpcore/contour.hpp"

using namespace clumpcore;

TEST_CASE("marching squares: a single pixel is a diamond of area 1/2") {
  std::vector<std::uint8_t> m(9, 0);
  m[4] = 1;
  const Polygon p = trace_outline(m.data(), 3, 3);
  CHECK(p.size() == 4);
  CHECK(signed_area(p) == doctest::Approx(0.5));
}

TEST_CASE("marching squares: an n x n block has area n^2 - 1/2 and a ring has two loops") {
  const int n = 6, w = 10;
  std::vector<std::uint8_t> m(w * w, 0);
  for (int i = 2; i < 2 + n; ++i)
    for (int j = 2; j < 2 + n; ++j) m[i * w + j] = 1;
  const Polygon p = trace_outline(m.data(), w, w);
  CHECK(signed_area(p) == doctest::Approx(n * n - 0.5));  // four corners cut by 1/8 each
  CHECK(p.size() == 8);                                    // collinear vertices merged
  CHECK(count_loops(m.data(), w, w) == 1);
  m[4 * w + 4] = 0;  // punch a hole
  CHECK(count_loops(m.data(), w, w) == 2);
  CHECK(signed_area(trace_outline(m.data(), w, w)) == doctest::Approx(n * n - 0.5));
}

TEST_CASE("marching squares: diagonal neighbours form one outline; empty mask throws") {
  std::vector<std::uint8_t> m(16, 0);
  m[5] = m[10] = 1;  // (1,1) and (2,2)
  CHECK(count_loops(m.data(), 4, 4) == 1);
  std::vector<std::uint8_t> z(16, 0);
  CHECK_THROWS_AS(trace_outline(z.data(), 4, 4), InputError);
}
