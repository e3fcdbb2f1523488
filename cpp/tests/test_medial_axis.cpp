#include <doctest/doctest.h>

#include <cmath>

#include "clumpcore/medial_axis.hpp"

using namespace clumpcore;

TEST_CASE("inscribed circle of a triangle is its incircle") {
  const Polygon t = {{0, 0}, {4, 0}, {0, 3}};
  const Circle c = max_inscribed_circle(t);
  // r = area / semiperimeter = 6 / 6, centre (r, r)
  CHECK(c.r == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(c.c.x() == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(c.c.y() == doctest::Approx(1.0).epsilon(1e-12));
}

TEST_CASE("inscribed circle of a rectangle with collinear pixel runs") {
  // 20 x 6 rectangle, every unit step a vertex (the degenerate case of pixel outlines)
  Polygon p;
  for (int x = 0; x < 20; ++x) p.push_back({double(x), 0});
  for (int y = 0; y < 6; ++y) p.push_back({20, double(y)});
  for (int x = 20; x > 0; --x) p.push_back({double(x), 6});
  for (int y = 6; y > 0; --y) p.push_back({0, double(y)});
  const MedialAxis ma = medial_axis(validate_polygon(p));
  CHECK(ma.mic.r == doctest::Approx(3.0).epsilon(1e-12));
  CHECK(ma.mic.c.y() == doctest::Approx(3.0).epsilon(1e-12));
  for (const Vec2& v : ma.vertices) {
    CHECK(v.x() > 0);  // no vertex leaks outside
    CHECK(v.x() < 20);
  }
  CHECK(!ma.edges.empty());
}

TEST_CASE("inscribed circle of an L shape touches the reflex corner region correctly") {
  // L: 10x10 square minus the 6x6 top-right block; the largest disc sits in the corner arm
  const Polygon l = {{0, 0}, {10, 0}, {10, 4}, {4, 4}, {4, 10}, {0, 10}};
  const Circle c = max_inscribed_circle(l);
  // disc tangent to x=0, y=0 and centred on the diagonal, touching the reflex vertex (4,4):
  // |(r,r)-(4,4)| = r  ->  r = 8 - 4*sqrt(2)... larger than 2 (half arm width): r = 4(2-sqrt2)
  CHECK(c.r == doctest::Approx(4 * (2 - std::sqrt(2.0))).epsilon(1e-12));
}

TEST_CASE("vertices closer than the snapping grid merge instead of tripping CGAL") {
  // found by the hypothesis fuzz test: (0, 2.7e-71) and (0, 0) snap to one grid point
  const Polygon p = validate_polygon({{0, 2.7305787887122264e-71}, {0, 1}, {1, 0}, {0, 0}});
  const Circle c = max_inscribed_circle(p);
  const double r = 1 / (2 + std::sqrt(2.0));  // incircle of the right triangle (0,0) (1,0) (0,1)
  CHECK(c.r == doctest::Approx(r).epsilon(1e-9));
  CHECK(c.c.x() == doctest::Approx(r).epsilon(1e-9));
  CHECK(c.c.y() == doctest::Approx(r).epsilon(1e-9));
}
