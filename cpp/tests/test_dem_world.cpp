// Verification of the DEM world against closed-form results.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <random>

#include "clumpcore/clump.hpp"
#include "clumpcore/dem/world.hpp"

using namespace clumpcore;
using namespace clumpcore::dem;

namespace {

constexpr double rho = 2650, mm = 1e-3;

Material frictionless(double beta) {
  Material m;
  m.friction = 0, m.beta_n = beta, m.beta_s = beta;
  return m;
}

// a box of walls [0, w] x [0, h]
void box(World& w, double width, double height) {
  w.add_wall({0, 0}, {width, 0});
  w.add_wall({width, 0}, {width, height});
  w.add_wall({width, height}, {0, height});
  w.add_wall({0, height}, {0, 0});
}

// n discs on a jittered lattice inside [0, width] x [y0, ...], radii in [r0, r1]
void lattice(World& w, int n, double width, double y0, double r0, double r1, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const double pitch = 2.2 * r1;
  const int per_row = static_cast<int>(width / pitch) - 1;
  for (int i = 0; i < n; ++i) {
    const double x = pitch * (1 + i % per_row) + 0.18 * r1 * (u(rng) - 0.5);
    const double y = y0 + pitch * (0.5 + i / per_row) + 0.18 * r1 * (u(rng) - 0.5);
    w.add_disc({x, y}, r0 + (r1 - r0) * u(rng), rho);
  }
}

// random translational velocities, normal with deviation sigma (m/s)
void shake(World& w, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0, sigma);
  for (int b = 0; b < w.n_bodies(); ++b) w.vel_[3 * b] = nd(rng), w.vel_[3 * b + 1] = nd(rng);
}

double total_weight(const World& w) {
  double m = 0;
  for (double x : w.mass_) m += x;
  return m * w.params().gravity.norm();
}

void settle(World& w, long long chunk, int rounds, double ratio) {
  for (int i = 0; i < rounds; ++i) {
    w.step(chunk);
    if (w.unbalanced_ratio() < ratio) return;
  }
}

}  // namespace

TEST_CASE("two discs, normal impact: restitution and contact time of the spring-dashpot") {
  for (double beta : {0.1, 0.5, 0.8}) {
    // the error is O(beta·omega·dt) and depends on where in a step the contact starts; at
    // safety 0.005 it is under 1 % for any phase (bench_dem.py tabulates it)
    Params p;
    p.gravity = {0, 0}, p.safety = 0.005;
    World w(p);
    w.set_material(false, frictionless(beta));
    const double r = 1 * mm, v0 = 0.1;
    w.add_disc({-r - 1e-6, 0}, r, rho);
    w.add_disc({r + 1e-6, 0}, r, rho);
    w.vel_[0] = v0, w.vel_[3] = -v0;
    // gap history, to find contact start and end by linear interpolation
    double prev_gap = 2e-6, t_on = -1, t_off = -1;
    for (int i = 0; i < 2000000 && t_off < 0; ++i) {
      w.step(1);
      const double gap = (w.pos_[3] - w.pos_[0]) - 2 * r;
      const double t1 = w.time(), t0 = t1 - w.dt();
      if (prev_gap > 0 && gap <= 0) t_on = t0 + w.dt() * prev_gap / (prev_gap - gap);
      if (prev_gap < 0 && gap >= 0) t_off = t0 + w.dt() * prev_gap / (prev_gap - gap);
      prev_gap = gap;
    }
    REQUIRE(t_off > 0);
    w.step(5);
    const double e = (w.vel_[3] - w.vel_[0]) / (2 * v0);
    const double e_exact = std::exp(-M_PI * beta / std::sqrt(1 - beta * beta));
    const double m = w.mass_[0], k = w.material(false).modulus * p.thickness;
    const double tc = M_PI / (std::sqrt(k / (m / 2)) * std::sqrt(1 - beta * beta));
    CAPTURE(beta);
    CHECK(e == doctest::Approx(e_exact).epsilon(0.01));
    CHECK(t_off - t_on == doctest::Approx(tc).epsilon(0.01));
  }
  CHECK(std::exp(-M_PI * 0.5 / std::sqrt(0.75)) == doctest::Approx(0.163).epsilon(0.003));
}

TEST_CASE("block of three pebbles on an incline: slides at g(sin - mu cos), sticks below") {
  for (double theta_deg : {10.0, 30.0}) {
    const double th = theta_deg * M_PI / 180, mu = 0.3, g = 9.81, r = 1 * mm;
    Params p;
    p.gravity = {g * std::sin(th), -g * std::cos(th)};  // the floor is the incline
    World w(p);
    Material mw;
    mw.friction = mu;
    w.set_material(true, mw);
    w.add_wall({-1, 0}, {1, 0});
    w.add_clump({{{-1.5 * r, 0}, r}, {{0, 0}, r}, {{1.5 * r, 0}, r}}, {0, r}, 0, rho);
    w.step(20000);  // land and settle
    const double t1 = w.time(), v1 = w.vel_[0];
    w.step(40000);
    const double a = (w.vel_[0] - v1) / (w.time() - t1);
    CAPTURE(theta_deg);
    if (std::tan(th) > mu) {
      CHECK(a == doctest::Approx(g * (std::sin(th) - mu * std::cos(th))).epsilon(1e-3));
    } else {
      CHECK(std::fabs(a) < 1e-6 * g);
      CHECK(std::fabs(w.vel_[0]) < 1e-6);
    }
    CHECK(std::fabs(w.vel_[2]) < 1e-6);  // no rolling or tipping
  }
}

TEST_CASE("no damping, no friction: total energy drifts < 1e-4 over 1e5 steps") {
  // a collisional gas; each contact onset costs O((omega dt)^2) of the collision's energy, so
  // this needs a small step (bench_dem.py tabulates the drift against the safety factor)
  Params p;
  p.gravity = {0, 0}, p.safety = 0.02;
  World w(p);
  w.set_material(false, frictionless(0));
  w.set_material(true, frictionless(0));
  box(w, 30 * mm, 30 * mm);
  lattice(w, 60, 30 * mm, 1 * mm, 0.8 * mm, 1.2 * mm, 3);
  shake(w, 0.2, 5);
  w.step(0);
  const double e0 = w.energy().total();
  w.step(100000);
  const Energy e1 = w.energy();
  CHECK(w.rebuilds() > 10);
  CHECK(std::fabs(e1.total() - e0) / e0 < 1e-4);
}

TEST_CASE("angular momentum: a free spinning clump keeps it, a frictional collision conserves it") {
  Params p;
  p.gravity = {0, 0};
  World w(p);
  Material m;
  m.friction = 0.5;
  w.set_material(false, m);
  const std::vector<Circle> c = {{{0, 0}, 1 * mm}, {{1.2 * mm, 0.3 * mm}, 0.6 * mm}, {{-0.9 * mm, 0}, 0.5 * mm}};
  w.add_clump(c, {0, 0}, 0.3, rho);
  w.add_clump(c, {4 * mm, 0.9 * mm}, -1.0, rho);
  w.vel_[0] = 0.2, w.vel_[2] = 50.0;
  w.vel_[3] = -0.2, w.vel_[5] = -20.0;
  auto L = [&] {
    double l = 0;
    for (int b = 0; b < 2; ++b)
      l += w.mass_[b] * (w.pos_[3 * b] * w.vel_[3 * b + 1] - w.pos_[3 * b + 1] * w.vel_[3 * b]) +
           w.inertia_[b] * w.vel_[3 * b + 2];
    return l;
  };
  const double l0 = L();
  w.step(40000);
  CHECK(w.rebuilds() >= 1);
  CHECK(L() == doctest::Approx(l0).epsilon(1e-9));
  // a lone spinning clump: omega unchanged
  World f(p);
  f.add_clump(c, {0, 0}, 0, rho);
  f.vel_[2] = 123.0;
  f.step(1000);
  CHECK(f.vel_[2] == 123.0);
  CHECK(f.pos_[2] == doctest::Approx(123.0 * f.time()).epsilon(1e-12));
}

TEST_CASE("mass properties come from the exact union, and an eccentric contact gives r x F") {
  Params p;
  p.gravity = {0, 0};
  World w(p);
  Material m = frictionless(0.0);
  w.set_material(true, m);
  const std::vector<Circle> c = {{{0, 0}, 1 * mm}, {{1.5 * mm, 0}, 0.5 * mm}};
  const UnionProps u = union_properties(c);
  w.add_clump(c, {0, 0}, 0, rho);
  CHECK(w.mass_[0] == doctest::Approx(rho * u.area * p.thickness).epsilon(1e-12));
  CHECK(w.inertia_[0] == doctest::Approx(rho * u.polar * p.thickness).epsilon(1e-12));
  // small pebble's world position
  w.step(0);
  const double px = w.world_[2], py = w.world_[3];
  // a wall just under the small pebble only, overlapping it by delta
  const double delta = 1e-6;
  World w2(p);
  w2.set_material(true, m);
  w2.add_clump(c, {0, 0}, 0, rho);
  w2.add_wall({px - 0.3 * mm, py - 0.5 * mm + delta}, {px + 0.3 * mm, py - 0.5 * mm + delta});
  w2.step(0);
  const double F = kn_wall(m, p.thickness) * delta;
  CHECK(w2.frc_[1] == doctest::Approx(F).epsilon(1e-9));
  CHECK(w2.frc_[0] == doctest::Approx(0).epsilon(1e-12));
  CHECK(w2.frc_[2] == doctest::Approx(px * F).epsilon(1e-9));  // (r x F)_z = rx Fy
  CHECK(w2.walls_[0].force.y() == doctest::Approx(-F).epsilon(1e-9));
}

TEST_CASE("an eccentric clump hitting a wall: the impulse turns it by r x J") {
  // a dumbbell tilted so that only its lower pebble strikes a frictionless floor
  Params p;
  p.gravity = {0, 0}, p.safety = 0.01;
  World w(p);
  w.set_material(true, frictionless(0.3));
  const double r = 0.5 * mm;
  w.add_clump({{{-1 * mm, 0}, r}, {{1 * mm, 0}, r}}, {0, 0}, 0.2, rho);
  const double floor_y = -1 * mm * std::sin(0.2) - r - 1e-6;  // 1 um under the lower pebble
  w.add_wall({-5 * mm, floor_y}, {5 * mm, floor_y});
  w.vel_[1] = -0.05;
  w.step(0);
  const double x_hit = w.world_[0];  // the lower pebble's centre (lever arm along x)
  const double vy0 = w.vel_[1], w0 = w.vel_[2];
  bool touched = false;
  for (int i = 0; i < 200000; ++i) {
    w.step(1);
    if (w.contacts() > 0) touched = true;
    else if (touched) break;  // the first impact is over
  }
  REQUIRE(touched);
  REQUIRE(w.contacts() == 0);
  const double J = w.mass_[0] * (w.vel_[1] - vy0);  // impulse on the body (vertical only)
  CHECK(w.vel_[0] == doctest::Approx(0).epsilon(1e-12));  // frictionless: no sideways kick
  // I·dω = (r x J)_z = x·J, with x the lever arm at impact (the body turns little meanwhile)
  CHECK(w.inertia_[0] * (w.vel_[2] - w0) == doctest::Approx(x_hit * J).epsilon(0.01));
  CHECK(x_hit < 0);
  CHECK(J > 0);
  CHECK(w.vel_[2] < 0);  // struck on its left end from below: turns clockwise
}

// 70 discs on a jittered lattice settled in an open box [0, 40] x [0, 40] mm (floor, right and
// left walls), particle friction 0.3, wall friction `wall_mu`, local damping 0.3
static void settled_pile(World& w, double wall_mu, long long chunk, int rounds, double ratio) {
  Material mp, mw;
  mp.friction = 0.3, mw.friction = wall_mu;
  w.set_material(false, mp);
  w.set_material(true, mw);
  const double width = 40 * mm, height = 40 * mm;
  w.add_wall({0, 0}, {width, 0});
  w.add_wall({width, 0}, {width, height});
  w.add_wall({0, height}, {0, 0});
  lattice(w, 70, width, 0.5 * mm, 0.6 * mm, 1.0 * mm, 11);
  settle(w, chunk, rounds, ratio);
}

static Params pile_params() {
  Params p;
  p.local_damping = 0.3;
  return p;
}

TEST_CASE("a settled pile: wall reactions equal its weight, and a servo holds its stress") {
  const Params p = pile_params();
  World w(p);
  const double width = 40 * mm;
  settled_pile(w, 0.3, 20000, 40, 1e-7);
  REQUIRE(w.unbalanced_ratio() < 1e-7);
  double fy = 0;
  for (const auto& wl : w.walls_) fy += wl.force.y();
  const double W = total_weight(w);
  CHECK(std::fabs(-fy - W) / W < 1e-4);
  double top = 0;
  for (int b = 0; b < w.n_bodies(); ++b) {
    CHECK(w.pos_[3 * b] > 0);
    CHECK(w.pos_[3 * b] < width);
    CHECK(w.pos_[3 * b + 1] > 0);
    top = std::max(top, w.pos_[3 * b + 1] + 1 * mm);
  }
  CHECK(w.coordination() > 2.5);

  // a lid just above the pile under servo control, 50 kPa over the box width
  const int lid = w.add_wall({0, top + 0.2 * mm}, {width, top + 0.2 * mm});
  Servo s;
  s.walls = {lid};
  s.direction = {0, -1};
  s.target = 50e3, s.length = width, s.vmax = 0.2;
  w.add_servo(s);
  for (int i = 0; i < 40; ++i) {
    w.step(10000);
    if (std::fabs(w.servos_[0].stress - s.target) < 1e-3 * s.target && w.unbalanced_ratio() < 1e-4) break;
  }
  w.step(10000);
  CHECK(w.servos_[0].stress == doctest::Approx(s.target).epsilon(0.01));
  CHECK(w.walls_[lid].moved.y() < -0.2 * mm);  // the lid came down onto the pile
  CHECK(w.walls_[lid].force.y() == doctest::Approx(s.target * width * p.thickness).epsilon(0.01));
}

TEST_CASE("nothing escapes a closed box") {
  Params p;
  p.gravity = {0, -50};
  World w(p);
  w.set_material(false, frictionless(0.05));
  w.set_material(true, frictionless(0.05));
  box(w, 15 * mm, 15 * mm);
  lattice(w, 40, 15 * mm, 1 * mm, 0.5 * mm, 0.7 * mm, 2);
  shake(w, 1.0, 9);
  for (int i = 0; i < 10; ++i) {
    w.step(10000);
    for (int b = 0; b < w.n_bodies(); ++b) {
      REQUIRE(w.pos_[3 * b] > 0);
      REQUIRE(w.pos_[3 * b] < 15 * mm);
      REQUIRE(w.pos_[3 * b + 1] > 0);
      REQUIRE(w.pos_[3 * b + 1] < 15 * mm);
    }
  }
}

TEST_CASE("extremes stay stable: radius ratio 100, wall stiffness x100, friction 0 and 10") {
  struct Case {
    const char* name;
    double ratio, wall_factor, mu;
  };
  for (const Case& c : {Case{"radius 100:1", 100, 10, 0.3}, Case{"wall/particle 100", 1, 100, 0.3},
                        Case{"mu 0", 1, 10, 0.0}, Case{"mu 10", 1, 10, 10.0}}) {
    CAPTURE(c.name);
    World w;
    Material mp, mw;
    mp.friction = mw.friction = c.mu;
    mw.modulus = c.wall_factor * mp.modulus;
    w.set_material(false, mp);
    w.set_material(true, mw);
    box(w, 10 * mm, 20 * mm);
    lattice(w, 24, 10 * mm, 0.3 * mm, 0.5 * mm, 0.8 * mm, 4);
    if (c.ratio > 1) {
      // clumps holding a pebble 100x smaller, and loose tiny discs
      const double r = 0.8 * mm, rs = r / c.ratio;
      for (int i = 0; i < 4; ++i) {
        w.add_clump({{{0, 0}, r}, {{r + 0.5 * rs, 0}, rs}}, {(2 + 2 * i) * mm, 15 * mm}, 0.1 * i, rho);
        w.add_disc({(2.5 + 2 * i) * mm, 17 * mm}, rs, rho);
      }
    }
    CHECK_NOTHROW(w.step(30000));
    const Energy e = w.energy();
    CHECK(std::isfinite(e.total()));
    for (int b = 0; b < w.n_bodies(); ++b) CHECK(w.pos_[3 * b + 1] > 0);
  }
}

TEST_CASE("time step at the stability limit runs, past it the run stops with a blow-up error") {
  // one persistent contact (its fastest mode): a disc pressed onto a floor by strong gravity,
  // started at rest 1 % off its static overlap; the step is factor × the critical step (a
  // safety factor above 1 is refused, so past the limit the step is given explicitly)
  auto pressed = [](double factor, double guard = 0.0) {
    auto build = [](Params p) {
      p.gravity = {0, -1e4};
      auto w = std::make_unique<World>(p);
      w->set_material(true, frictionless(0.5));
      const double r = 1 * mm;
      w->add_disc({0, 0}, r, rho);
      w->add_wall({-1 * mm, -r}, {1 * mm, -r});
      return w;
    };
    Params p;
    p.safety = 1.0;
    p.guard = guard;  // the raw integrator's limit: the stability guard off unless asked
    const double dc = build(p)->critical_step();
    p.dt = factor * dc;
    auto w = build(p);
    const double delta0 = w->mass_[0] * 1e4 / kn_wall(w->material(true), p.thickness);
    w->pos_[1] = -1.01 * delta0;
    w->step(20000);
    return std::fabs(w->pos_[1] + delta0) / delta0;
  };
  CHECK(pressed(0.98) < 1e-6);  // the 1 % offset has died out
  // the guard scales the disc's inertia until the mode is stable: the same step then settles
  CHECK(pressed(1.3, 0.8) < 1e-6);
  CHECK(pressed(0.7, 0.8) == pressed(0.7));  // inside the margin (0.8 of the limit): untouched
  // growing oscillation: caught as a deep overlap or as the disc thrown out of the domain
  CHECK_THROWS_AS(pressed(1.3), SimulationError);
  try {
    pressed(1.3);
  } catch (const SimulationError& e) {
    CHECK(e.body == 0);
    CHECK(e.step > 0);
    CHECK(std::string(e.what()).find("body 0") != std::string::npos);
  }
  // a safety factor past the limit is refused up front
  Params bad;
  bad.safety = 1.3;
  CHECK_THROWS_WITH_AS(World{bad}, doctest::Contains("(0, 1]"), InputError);
  bad.safety = 0.5, bad.wall_safety = 2;
  CHECK_THROWS_WITH_AS(World{bad}, doctest::Contains("wall safety"), InputError);
}

TEST_CASE("bad scenes and bodies leaving the domain give clear errors") {
  World w;
  CHECK_THROWS_WITH_AS(w.step(1), doctest::Contains("no bodies"), InputError);
  CHECK_THROWS_AS(w.add_disc({0, 0}, -1, rho), InputError);
  CHECK_THROWS_AS(w.add_disc({NAN, 0}, 1, rho), InputError);
  CHECK_THROWS_AS(w.add_wall({0, 0}, {0, 0}), InputError);
  w.add_disc({0, 0}, 1 * mm, rho);
  w.set_domain({-0.01, -0.01}, {0.01, 0.01});
  CHECK_THROWS_WITH_AS(w.step(100000), doctest::Contains("left the domain"), SimulationError);
  // the automatic domain grows with bodies added between runs (raining in stages)
  World r;
  r.add_disc({0, 0}, 1 * mm, rho);
  r.step(10);
  r.add_disc({0, 0.5}, 1 * mm, rho);  // far above the first scene's box
  CHECK_NOTHROW(r.step(10));
  Params bad;
  bad.local_damping = 1.5;
  CHECK_THROWS_AS(World{bad}, InputError);
}

TEST_CASE("determinism: same state hash on 1 and 2 threads and across runs") {
  auto run = [](int threads) {
    Params p;
    p.threads = threads, p.parallel_min = 1;  // thread even the short loops of a small scene
    World w(p);
    Material m;
    m.friction = 0.5;
    w.set_material(false, m);
    w.set_material(true, m);
    box(w, 20 * mm, 40 * mm);
    lattice(w, 80, 20 * mm, 0.5 * mm, 0.5 * mm, 0.8 * mm, 1);
    for (int i = 0; i < 20; ++i) {
      const double x = (1.5 + 1.8 * (i % 10)) * mm;
      w.add_clump({{{0, 0}, 0.4 * mm}, {{0.5 * mm, 0}, 0.3 * mm}}, {x, (30 + 2 * (i / 10)) * mm}, i, rho);
    }
    w.step(30000);
    return w.state_hash();
  };
  const uint64_t h1 = run(1), h2 = run(2), h1b = run(1);
  CHECK(h1 == h2);
  CHECK(h1 == h1b);
}

TEST_CASE("a wall's own friction overrides the particle-wall material's") {
  // a disc sliding on a floor under gravity: Coulomb deceleration mu·g with the wall's mu
  auto slide = [](double wall_mu) {
    Params p;
    p.gravity = {0, -9.81}, p.safety = 0.1;
    World w(p);
    Material m = frictionless(0.5);
    w.set_material(true, m);
    const double r = 1 * mm;
    w.add_disc({0, 0}, r, rho);
    const int floor = w.add_wall({-1, -r}, {1, -r});
    w.set_wall_friction(floor, wall_mu);
    w.pos_[1] = -w.mass_[0] * 9.81 / kn_wall(m, p.thickness);  // resting overlap
    w.vel_[0] = 0.05;
    w.step(20000);
    return (0.05 - w.vel_[0]) / w.time();
  };
  CHECK(slide(-1) == doctest::Approx(0).epsilon(1e-6));   // the material's: frictionless
  // while it slides (the first v0/(3 mu g) = 5.7 ms) a disc decelerates at mu g
  CHECK(slide(0.3) == doctest::Approx(0.3 * 9.81).epsilon(0.03));
  World w;
  CHECK_THROWS_AS(w.set_wall_friction(0, 0.3), InputError);
}

TEST_CASE("split plane: wall forces from the bodies above it, the rest from those below") {
  Params p;
  p.thickness = 1 * mm;
  World w(p);
  box(w, 6 * mm, 20 * mm);
  for (int i = 0; i < 12; ++i) w.add_disc({(1 + 2 * (i % 3)) * mm, (1 + 2 * (i / 3)) * mm}, 0.9 * mm, rho);
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0, 0.05);
  for (int b = 0; b < w.n_bodies(); ++b) w.vel_[3 * b] = nd(rng), w.vel_[3 * b + 1] = nd(rng);
  w.params().gravity = {0, -200};
  w.touch();
  w.set_split(-1.0);  // every body above: the whole of each wall's force
  w.step(400);
  for (const Wall& x : w.walls()) CHECK(x.force_above == x.force);
  w.set_split(1.0);   // none above
  w.step(1);
  for (const Wall& x : w.walls()) CHECK(x.force_above.norm() == 0.0);
  w.set_split(4 * mm);  // between: the part from bodies above, and the mass above recorded
  w.record().every = 5;
  w.step(50);
  const Record& r = w.record();
  CHECK(r.above_mass.size() == r.step.size());
  CHECK(r.wall_above_mean.size() == 2 * w.walls().size() * r.step.size());
  double m_above = 0;
  for (int b = 0; b < w.n_bodies(); ++b)
    if (w.pos_[3 * b + 1] > 4 * mm) m_above += w.mass_[b];
  CHECK(r.above_mass.back() == doctest::Approx(m_above));
  CHECK(m_above > 0);
  CHECK_THROWS_AS(w.set_split(INFINITY), InputError);
}

TEST_CASE("band stress: a pile at rest reads its walls' and weights' stress, stacked bands add up") {
  // at rest every body's contact forces balance its weight, so the Love-Weber sum over a
  // rectangle holding every body is sum over wall contacts f (x) c + sum over bodies m g (x) X:
  // with smooth walls, the floor at y = 0 and the left wall at x = 0, syy A t = -g sum m Y and
  // sxx A t = -F_right W (the right wall's push times its distance from the origin)
  const Params p = pile_params();
  World w(p);
  const double width = 40 * mm, height = 40 * mm;
  settled_pile(w, 0.0, 20000, 150, 1e-6);   // smooth walls settle slower than rough ones
  REQUIRE(w.unbalanced_ratio() < 1e-6);
  const double g = -p.gravity.y(), area = width * height * p.thickness;
  double mY = 0, top = 0;
  for (int b = 0; b < w.n_bodies(); ++b) mY += w.mass_[b] * w.pos_[3 * b + 1], top = std::max(top, w.pos_[3 * b + 1]);
  const auto s = w.band_stress(0, width, 0, height);
  CHECK(s[3] == doctest::Approx(-g * mY / area).epsilon(1e-4));
  CHECK(s[0] == doctest::Approx(-std::fabs(w.walls_[1].force.x()) * width / area).epsilon(1e-3));
  CHECK(std::fabs(s[1] - s[2]) < 1e-4 * std::fabs(s[3]));
  // bands stacked inside the pile add up, weighted by their heights, to the band they make
  const double y0 = 0.1 * top, y1 = 0.45 * top, y2 = 0.8 * top, x0 = 0.2 * width, x1 = 0.8 * width;
  const auto a = w.band_stress(x0, x1, y0, y1), b = w.band_stress(x0, x1, y1, y2), c = w.band_stress(x0, x1, y0, y2);
  for (int i = 0; i < 4; ++i)
    CHECK(a[i] * (y1 - y0) + b[i] * (y2 - y1) == doctest::Approx(c[i] * (y2 - y0)).epsilon(1e-10));
  CHECK(c[3] < 0);
  CHECK_THROWS_AS(w.band_stress(1, 0, 0, 1), InputError);
}
