#include <doctest/doctest.h>

#include <cmath>

#include "clumpcore/clump.hpp"

using namespace clumpcore;

namespace {
// circular segment cut from a circle of radius r by a chord at half-angle a (about the centre
// on the axis through the chord's midpoint): area, first moment along the axis, polar moment
struct Seg {
  double area, m1, polar;
};
Seg segment(double r, double a) {
  const double sa = std::sin(a), ca = std::cos(a);
  return {r * r * (a - sa * ca), 2.0 / 3 * r * r * r * sa * sa * sa,
          r * r * r * r * a / 2 - r * r * r * r * sa * ca * (2 + std::cos(2 * a)) / 6};
}
}  // namespace

TEST_CASE("union of two overlapping circles matches the closed form") {
  const double r1 = 1.0, r2 = 0.7, d = 1.2;
  const std::vector<Circle> cs = {{{0.3, -0.2}, r1}, {{0.3 + d, -0.2}, r2}};
  const UnionProps u = union_properties(cs);
  // lens = segment of circle 1 (toward 2) + segment of circle 2 (toward 1)
  const double a1 = std::acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1));
  const double a2 = std::acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2));
  const Seg s1 = segment(r1, a1), s2 = segment(r2, a2);
  const double lens = s1.area + s2.area;
  const double area = M_PI * (r1 * r1 + r2 * r2) - lens;
  CHECK(u.area == doctest::Approx(area).epsilon(1e-12));
  // first moments along x about circle 1's centre
  const double mx = M_PI * r2 * r2 * d - (s1.m1 + (s2.area * d - s2.m1));
  CHECK(u.centroid.x() - 0.3 == doctest::Approx(mx / area).epsilon(1e-11));
  CHECK(u.centroid.y() == doctest::Approx(-0.2).epsilon(1e-12));
  // polar moment about circle 1's centre, then shifted to the centroid
  const double j2 = M_PI * r2 * r2 * r2 * r2 / 2 + M_PI * r2 * r2 * d * d;
  const double seg2 = s2.polar - 2 * d * s2.m1 + s2.area * d * d;  // about circle 1's centre
  const double j = M_PI * r1 * r1 * r1 * r1 / 2 + j2 - s1.polar - seg2;
  const double cx = mx / area;
  CHECK(u.polar == doctest::Approx(j - area * cx * cx).epsilon(1e-11));
}

TEST_CASE("three circles in a row (neighbours overlap) match the closed form") {
  const double d = 1.5;
  const std::vector<Circle> cs = {{{0, 0}, 1}, {{d, 0}, 1}, {{2 * d, 0}, 1}};
  const UnionProps u = union_properties(cs);
  const double a = std::acos(d / 2);
  const Seg s = segment(1, a);
  const double lens = 2 * s.area;
  CHECK(u.area == doctest::Approx(3 * M_PI - 2 * lens).epsilon(1e-12));
  CHECK(u.centroid.x() == doctest::Approx(d).epsilon(1e-12));
  CHECK(u.centroid.y() == doctest::Approx(0).epsilon(1e-12));
  // lens polar moment about its own centre (midway between the two circle centres)
  const double lens_j = 2 * (s.polar - d * s.m1 + s.area * d * d / 4);
  const double j = 3 * M_PI / 2 + M_PI * 2 * d * d - 2 * (lens_j + lens * (d / 2) * (d / 2));
  CHECK(u.polar == doctest::Approx(j).epsilon(1e-11));
}

TEST_CASE("nested and duplicate circles add nothing") {
  const std::vector<Circle> nest = {{{0, 0}, 1}, {{0.2, 0.1}, 0.3}, {{0, 0}, 1}};
  const UnionProps n = union_properties(nest);
  CHECK(n.area == doctest::Approx(M_PI).epsilon(1e-13));
  CHECK(n.polar == doctest::Approx(M_PI / 2).epsilon(1e-13));
}

TEST_CASE("a disc grain becomes one circle") {
  Polygon p;
  for (int i = 0; i < 720; ++i) {
    const double t = 2 * M_PI * i / 720;
    p.push_back({100 * std::cos(t), 100 * std::sin(t)});
  }
  const Clump c = make_clump(p);
  CHECK(c.circles.size() == 1);
  CHECK(c.ar == doctest::Approx(1.0).epsilon(1e-3));
}
