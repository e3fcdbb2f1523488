#include <doctest/doctest.h>

#include <cmath>

#include "clumpcore/geometry.hpp"

using namespace clumpcore;

namespace {
Polygon rect(double w, double h, double ang, Vec2 c = {0, 0}) {
  Polygon p;
  const double cs = std::cos(ang), sn = std::sin(ang);
  for (auto [x, y] : {std::pair{w / 2, h / 2}, {-w / 2, h / 2}, {-w / 2, -h / 2}, {w / 2, -h / 2}})
    p.push_back(c + Vec2(cs * x - sn * y, sn * x + cs * y));
  return p;
}
}  // namespace

TEST_CASE("moments of a rotated, shifted rectangle match closed forms") {
  const double w = 3, h = 1.5, a = 0.4;
  const Moments m = moments(rect(w, h, a, {10, -7}));
  CHECK(m.area == doctest::Approx(w * h).epsilon(1e-12));
  CHECK(m.centroid.x() == doctest::Approx(10).epsilon(1e-12));
  CHECK(m.centroid.y() == doctest::Approx(-7).epsilon(1e-12));
  // polar moment is rotation invariant: A (w^2 + h^2) / 12
  CHECK(m.ixx + m.iyy == doctest::Approx(w * h * (w * w + h * h) / 12).epsilon(1e-12));
  // principal values from the tensor
  const double tr = m.ixx + m.iyy, det = m.ixx * m.iyy - m.ixy * m.ixy;
  const double l1 = tr / 2 + std::sqrt(tr * tr / 4 - det);
  CHECK(l1 == doctest::Approx(h * w * w * w / 12).epsilon(1e-10));
}

TEST_CASE("min-area rectangle and enclosing circle of a rotated rectangle") {
  const Polygon p = rect(4, 1, 0.7);
  const Rect r = min_area_rect(convex_hull(p));
  CHECK(r.length == doctest::Approx(4).epsilon(1e-12));
  CHECK(r.width == doctest::Approx(1).epsilon(1e-12));
  CHECK(r.angle == doctest::Approx(0.7).epsilon(1e-12));
  const Circle c = min_enclosing_circle(p);
  CHECK(c.r == doctest::Approx(std::hypot(2.0, 0.5)).epsilon(1e-12));
}

TEST_CASE("tie-averaged sphericity: plain minimum at sigma 0, rotation invariant, small-angle bias") {
  const double sigma = 0.05, L = 200, W = 50;
  const double s0 = tie_averaged_sphericity(convex_hull(rect(L, W, 0.0)), sigma);
  for (double ang : {0.3, 1.1, 2.9}) {
    const Polygon h = convex_hull(rect(L, W, ang, {5, -3}));
    CHECK(tie_averaged_sphericity(h, 0.0) == doctest::Approx(W / L).epsilon(1e-12));
    CHECK(tie_averaged_sphericity(h, sigma) == doctest::Approx(s0).epsilon(1e-10));
  }
  // near the minimum the excess area is A (L/W + W/L) |t| and S grows by (1 - S^2) |t|, so the
  // weighted mean exceeds W/L by (1 - S^2) delta / (A (L/W + W/L)), delta = sigma · perimeter
  const double delta = sigma * 2 * (L + W), S = W / L;
  CHECK(s0 - S == doctest::Approx((1 - S * S) * delta / (L * W * (L / W + W / L))).epsilon(0.02));
  // a square's bounding box is a square at every orientation, so even a wide average gives 1
  CHECK(tie_averaged_sphericity(convex_hull(rect(10, 10, 0.2)), 10.0) == doctest::Approx(1).epsilon(1e-12));
}

TEST_CASE("validate_polygon rejects bad outlines with a named reason") {
  CHECK_THROWS_AS(validate_polygon({{0, 0}, {1, 0}}), InputError);
  CHECK_THROWS_AS(validate_polygon({{0, 0}, {1, 0}, {2, 0}}), InputError);
  CHECK_THROWS_AS(validate_polygon({{0, 0}, {1, 1}, {1, 0}, {0, 1}}), InputError);  // bow tie
  CHECK_THROWS_AS(validate_polygon({{0, 0}, {NAN, 0}, {1, 1}}), InputError);
  // clockwise input is reoriented; duplicates and the closing vertex removed
  const Polygon q = validate_polygon({{0, 0}, {0, 1}, {1, 1}, {1, 1}, {1, 0}, {0, 0}});
  CHECK(q.size() == 4);
  CHECK(signed_area(q) == doctest::Approx(1.0));
}

TEST_CASE("convex hull drops collinear and interior points") {
  const Polygon h = convex_hull({{0, 0}, {1, 0}, {2, 0}, {2, 2}, {1, 1}, {0, 2}});
  CHECK(h.size() == 4);
  CHECK(signed_area(h) == doctest::Approx(4.0));
}

TEST_CASE("douglas-peucker keeps every dropped vertex within tolerance") {
  Polygon p;
  for (int i = 0; i < 400; ++i) {
    const double t = 2 * M_PI * i / 400;
    p.push_back({std::cos(t) * (1 + 0.2 * std::cos(5 * t)), std::sin(t) * (1 + 0.2 * std::cos(5 * t))});
  }
  const Polygon s = simplify_closed(p, 0.01);
  CHECK(s.size() < p.size());
  for (const Vec2& v : p) CHECK(dist_to_boundary(s, v) <= 0.01 + 1e-12);
}
