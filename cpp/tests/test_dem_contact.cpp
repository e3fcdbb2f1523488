#include <doctest/doctest.h>

#include <cmath>

#include "clumpcore/dem/contact.hpp"
#include "clumpcore/geometry.hpp"

using namespace clumpcore;
using namespace clumpcore::dem;

TEST_CASE("linear contact: spring, dashpot and Coulomb limit") {
  Material m;
  m.friction = 0.3, m.beta_n = 0.5, m.beta_s = 0.5;
  const double kn = 1e6, meff = 2e-6, dt = 1e-7;
  double shear = 0;
  // at rest: normal force is the spring alone, no shear
  ContactForce f = linear_contact(m, kn, meff, 1e-6, 0, 0, dt, shear);
  CHECK(f.fn == doctest::Approx(1.0).epsilon(1e-15));
  CHECK(f.ft == 0);
  // approaching (vn < 0) adds the dashpot 2·beta·sqrt(meff·kn)·|vn|
  f = linear_contact(m, kn, meff, 1e-6, -0.1, 0, dt, shear);
  CHECK(f.fn == doctest::Approx(1.0 + 2 * 0.5 * std::sqrt(meff * kn) * 0.1).epsilon(1e-14));
  // a small slip loads the shear spring by -ks·vt·dt (plus the dashpot)
  shear = 0;
  f = linear_contact(m, kn, meff, 1e-6, 0, 1e-3, dt, shear);
  const double ks = kn / m.kappa;
  CHECK(shear == doctest::Approx(-ks * 1e-3 * dt).epsilon(1e-14));
  CHECK(f.ft == doctest::Approx(-ks * 1e-3 * dt - 2 * 0.5 * std::sqrt(meff * ks) * 1e-3).epsilon(1e-14));
  CHECK_FALSE(f.sliding);
  // a large slip is capped at mu·fn and the spring keeps the capped value minus the dashpot
  shear = 0;
  f = linear_contact(m, kn, meff, 1e-6, 0, 10.0, dt, shear);
  CHECK(f.sliding);
  CHECK(std::fabs(f.ft) == doctest::Approx(0.3 * 1.0).epsilon(1e-14));
  CHECK(std::fabs(shear) <= 0.3 + 1e-15);
  // frictionless: no shear history at all
  m.friction = 0;
  shear = 0;
  f = linear_contact(m, kn, meff, 1e-6, 0, 10.0, dt, shear);
  CHECK(f.ft == 0);
  CHECK(shear == 0);
}

TEST_CASE("critical step of the explicit spring-dashpot oscillator") {
  // integrate x'' = -w²x - 2bw x' with velocity Verlet (dashpot on the half-step velocity),
  // exactly as the world does, just below and just above the stated limit
  for (double beta : {0.0, 0.3, 0.7}) {
    const double w = 1.0, lim = critical_step(w, beta);
    auto grows = [&](double dt) {
      double x = 1, v = 0, f = -w * w * x;
      for (int i = 0; i < 4000; ++i) {
        v += 0.5 * dt * f;
        x += dt * v;
        f = -w * w * x - 2 * beta * w * v;
        v += 0.5 * dt * f;
        if (std::fabs(x) > 1e6) return true;
      }
      return false;
    };
    CHECK_FALSE(grows(0.99 * lim));
    CHECK(grows(1.01 * lim));
  }
  CHECK(critical_step(1.0, 0.0) == doctest::Approx(2.0));
}

TEST_CASE("material checks name the bad field") {
  Material m;
  m.beta_n = 1.2;
  CHECK_THROWS_WITH_AS(m.check("particle-wall"), doctest::Contains("beta_n"), InputError);
  m = Material{};
  m.modulus = -1;
  CHECK_THROWS_WITH_AS(m.check("particle-particle"), doctest::Contains("modulus"), InputError);
  m = Material{};
  m.friction = NAN;
  CHECK_THROWS_AS(m.check("x"), InputError);
  CHECK(kn_pebbles(Material{}, 1e-3, 1, 1) == doctest::Approx(5e5));
  CHECK(kn_pebbles(Material{}, 1e-3, 1, 3) == doctest::Approx(5e5 * 0.5));
}
