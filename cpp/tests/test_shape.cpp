#include <doctest/doctest.h>

#include <cmath>

#include "clumpcore/shape.hpp"

using namespace clumpcore;

TEST_CASE("loess on a closed curve reproduces straight runs and is exact on a parabola") {
  // a local quadratic fit reproduces any quadratic; check on a long straight edge segment
  Polygon p;
  for (int i = 0; i < 200; ++i) p.push_back({double(i), 0.002 * (i - 100) * (i - 100)});
  for (int i = 199; i >= 0; --i) p.push_back({double(i), 100.0});
  const Polygon s = loess_closed(p, 0.05);
  for (int i = 20; i < 180; ++i) {  // away from the two corners
    CHECK(s[i].x() == doctest::Approx(p[i].x()).epsilon(1e-9));
    CHECK(s[i].y() == doctest::Approx(p[i].y()).epsilon(1e-9));
  }
}

TEST_CASE("circle fit recovers a circle from a short noisy-free arc") {
  Polygon arc;
  for (int i = 0; i < 30; ++i) {
    const double t = 0.3 + 0.02 * i;
    arc.push_back({5 + 7 * std::cos(t), -2 + 7 * std::sin(t)});
  }
  const Circle c = fit_circle(arc);
  CHECK(c.r == doctest::Approx(7).epsilon(1e-9));
  CHECK(c.c.x() == doctest::Approx(5).epsilon(1e-9));
  CHECK(c.c.y() == doctest::Approx(-2).epsilon(1e-9));
}

TEST_CASE("a smooth disc measures R = 1, S = 1 and d exactly") {
  Polygon p;
  for (int i = 0; i < 720; ++i) {
    const double t = 2 * M_PI * i / 720;
    p.push_back({100 * std::cos(t), 100 * std::sin(t)});
  }
  const Measurement m = measure(p);
  CHECK(m.R == doctest::Approx(1.0).epsilon(1e-3));
  CHECK(m.S == doctest::Approx(1.0).epsilon(1e-3));
  CHECK(m.d == doctest::Approx(200).epsilon(1e-3));
}

TEST_CASE("a rounded square measures R = rc / r_ins") {
  // square of half side 60 grown by rc = 30: r_ins = 90, R = 1/3
  Polygon p;
  const double a = 60, rc = 30;
  for (int k = 0; k < 4; ++k) {
    const double th0 = k * M_PI / 2;
    const Vec2 c(a * (k == 0 || k == 3 ? 1 : -1), a * (k < 2 ? 1 : -1));
    for (int i = 0; i <= 60; ++i) {
      const double t = th0 + (M_PI / 2) * i / 60.0;
      p.push_back(c + rc * Vec2(std::cos(t), std::sin(t)));
    }
  }
  const Measurement m = measure(p);
  CHECK(m.mic.r == doctest::Approx(90).epsilon(1e-9));
  CHECK(m.R == doctest::Approx(1.0 / 3).epsilon(0.02));
  CHECK(m.corners.size() == 4);
}

TEST_CASE("corners of different radii count alike in the mean") {
  // square of half side 60 (r_ins = 60) whose corners have radii 0, 15, 30 and 42 (up to 0.7
  // r_ins): Wadell's R = mean / r_ins = 0.3625. A weighting that favours sharp corners would
  // show here (version 0.2's corner settings read 0.320; these 0.362)
  const double h = 60, radii[4] = {0, 15, 30, 42};
  Polygon p;
  for (int k = 0; k < 4; ++k) {
    const double th0 = k * M_PI / 2, r = radii[k];
    const Vec2 sgn(k == 0 || k == 3 ? 1 : -1, k < 2 ? 1 : -1);
    const Vec2 c = sgn * (h - r);
    if (r == 0) {
      p.push_back(c);
      continue;
    }
    for (int i = 0; i <= 60; ++i) {
      const double t = th0 + (M_PI / 2) * i / 60.0;
      p.push_back(c + r * Vec2(std::cos(t), std::sin(t)));
    }
  }
  const Measurement m = measure(p);
  CHECK(m.mic.r == doctest::Approx(h).epsilon(1e-9));
  CHECK(std::abs(m.R - 21.75 / 60) <= 0.03);
}

// a regular hexagon of apothem `ap` whose corners are rounded with radius rc, its boundary moved
// along the normal by `amp` times a fixed sum of sinusoids (wavelengths 9-23 px)
static Polygon rounded_hexagon(double ap, double rc, double amp) {
  Polygon p;
  const double a = ap - rc;  // apothem of the core polygon
  for (int k = 0; k < 6; ++k) {
    const double th0 = (k - 0.5) * M_PI / 3;
    const Vec2 c = (a / std::cos(M_PI / 6)) * Vec2(std::cos(th0 + M_PI / 6), std::sin(th0 + M_PI / 6));
    const Vec2 next = (a / std::cos(M_PI / 6)) * Vec2(std::cos(th0 + M_PI / 2), std::sin(th0 + M_PI / 2));
    for (int i = 0; i < 40; ++i) {  // the arc
      const double t = th0 + (M_PI / 3) * i / 40.0;
      p.push_back(c + rc * Vec2(std::cos(t), std::sin(t)));
    }
    const Vec2 nrm(std::cos(th0 + M_PI / 3), std::sin(th0 + M_PI / 3));
    for (int i = 0; i < 200; ++i) p.push_back(c + rc * nrm + (next - c) * (i / 200.0));  // the flat
  }
  double s = 0;
  Polygon q(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    if (i) s += (p[i] - p[i - 1]).norm();
    const Vec2 n = p[i].normalized();
    q[i] = p[i] + amp * (0.5 * std::sin(s / 9 * 2 * M_PI) + 0.35 * std::sin(s / 14 * 2 * M_PI + 1) +
                         0.3 * std::sin(s / 23 * 2 * M_PI + 2)) * n;
  }
  return q;
}

TEST_CASE("gentle corners between straight flanks are fitted as rounded wedges") {
  // apothem 100, corners of radius 13: R = 0.13. A circle fitted where the curvature is high
  // takes in part of the flats on a widened window (noise_px 0.4 widens it 3x): too round
  const Polygon p = rounded_hexagon(100, 13, 0.6);
  RoundnessParams prm;
  prm.noise_px = 0.4;  // given, so the window widening and the arc merge both apply
  const Measurement with = measure(p, prm);
  prm.corner_wedge_flank = 0;
  const Measurement without = measure(p, prm);
  CHECK(with.corners.size() == 6);
  CHECK(std::abs(with.R - 0.13) <= 0.025);
  CHECK(without.R - 0.13 > 0.03);
  // and on the clean outline
  const Measurement clean = measure(rounded_hexagon(100, 13, 0.0));
  CHECK(std::abs(clean.R - 0.13) <= 0.015);
}

TEST_CASE("bad parameters are named") {
  RoundnessParams w;
  w.corner_wedge_flank = -1;
  CHECK_THROWS_WITH_AS(w.check(), doctest::Contains("corner_wedge_flank"), InputError);
  RoundnessParams f;
  f.noise_merge_floor_px = 0;
  CHECK_THROWS_WITH_AS(f.check(), doctest::Contains("noise_merge_floor_px"), InputError);
  RoundnessParams p;
  p.loess_span = -1;
  CHECK_THROWS_WITH_AS(p.check(), doctest::Contains("loess_span"), InputError);
  RoundnessParams q;
  q.run_hysteresis = 1.0;
  CHECK_THROWS_WITH_AS(q.check(), doctest::Contains("run_hysteresis"), InputError);
  RoundnessParams r;
  r.smoothing_phases = 0;
  CHECK_THROWS_WITH_AS(r.check(), doctest::Contains("smoothing_phases"), InputError);
}
