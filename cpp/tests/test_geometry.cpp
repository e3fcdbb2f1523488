#include <doctest/doctest.h>

#include <cmath>
#include <random>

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

TEST_CASE("rotating-calipers min-area rectangle equals the all-edges search on random hulls") {
  // the reference: every hull edge against every vertex, O(h^2)
  auto brute = [](const Polygon& hull) {
    double best = INFINITY, wid = 0, len = 0;
    for (size_t i = 0; i < hull.size(); ++i) {
      Vec2 e = hull[(i + 1) % hull.size()] - hull[i];
      if (e.norm() == 0) continue;
      e.normalize();
      const Vec2 nrm(-e.y(), e.x());
      double lo = INFINITY, hi = -INFINITY, lo2 = INFINITY, hi2 = -INFINITY;
      for (const Vec2& v : hull)
        lo = std::min(lo, v.dot(e)), hi = std::max(hi, v.dot(e)), lo2 = std::min(lo2, v.dot(nrm)),
        hi2 = std::max(hi2, v.dot(nrm));
      if ((hi - lo) * (hi2 - lo2) < best)
        best = (hi - lo) * (hi2 - lo2), wid = std::min(hi - lo, hi2 - lo2), len = std::max(hi - lo, hi2 - lo2);
    }
    return std::pair{wid, len};
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const int m = 3 + trial % 60 * (trial % 7 == 0 ? 20 : 1);
    const double sx = 0.2 + std::fabs(u(rng)), rot = 3 * u(rng);
    Polygon pts;
    for (int k = 0; k < m; ++k) {
      const double x = u(rng) * sx, y = u(rng);
      pts.push_back(Vec2(std::cos(rot) * x - std::sin(rot) * y, std::sin(rot) * x + std::cos(rot) * y));
    }
    Polygon h = convex_hull(pts);
    if (h.size() < 3) continue;
    if (trial % 2) std::reverse(h.begin(), h.end());  // either orientation
    std::rotate(h.begin(), h.begin() + trial % h.size(), h.end());
    const Rect r = min_area_rect(h);
    const auto [w, l] = brute(h);
    CHECK(r.width * r.length == doctest::Approx(w * l).epsilon(1e-12));
    CHECK(r.width == doctest::Approx(w).epsilon(1e-9));
  }
  // a million-vertex hull (a dense circle) is now a linear sweep: the exact square of side 2
  Polygon circle;
  const int big = 1000000;
  for (int k = 0; k < big; ++k) circle.push_back(Vec2(std::cos(2 * M_PI * k / big), std::sin(2 * M_PI * k / big)));
  const Rect r = min_area_rect(circle);
  CHECK(r.width == doctest::Approx(2).epsilon(1e-9));
  CHECK(r.length == doctest::Approx(2).epsilon(1e-9));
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
