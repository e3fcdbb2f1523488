// The time step of a World: the critical step of its stiffest, lightest contact modes, and the
// stability guard that scales the inertia of bodies whose fastest mode would need less (the
// stepping itself is in world.cpp).
#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "clumpcore/dem/world.hpp"

#ifdef CLUMPCORE_OPENMP
#include <omp.h>
#endif

namespace clumpcore::dem {

// ---- time step -------------------------------------------------------------------------------

double World::critical_step() { return std::min(critical_step_particles(), critical_step_walls()); }

double World::critical_step_particles() { return critical_modes(true, false); }

double World::critical_step_walls() { return walls_.empty() ? INFINITY : critical_modes(false, true); }

double World::critical_modes(bool particles, bool walls) {
  // Each body against an identical partner (pebble pairs) and against a wall, normal and, with
  // friction, shear modes. The effective mass at a contact point of a rigid body is
  // 1/q = 1/(1/m + arm²/I); normal forces act through the pebble centre, shear at its rim.
  const double t = params_.thickness;
  double best = INFINITY;
  for (int b = 0; b < n_bodies(); ++b) {
    const double m = mass_[b], I = inertia_[b];
    double arm_n = 0, arm_t = 0;
    for (int p = first_[b]; p < first_[b + 1]; ++p) {
      const double l = std::hypot(local_[2 * p], local_[2 * p + 1]);
      arm_n = std::max(arm_n, l), arm_t = std::max(arm_t, l + rad_[p]);
    }
    const double qn = 1 / m + arm_n * arm_n / I, qt = 1 / m + arm_t * arm_t / I;
    auto mode = [&](double k, double pair, double q, double beta) {
      // pair = 2 for two identical bodies (1/m_mode = 2q, m_eff = m/2), 1 for a wall
      const double omega = std::sqrt(k * pair * q);
      const double beta_eff = beta * std::sqrt(m * q);
      best = std::min(best, dem::critical_step(omega, beta_eff));
    };
    const double kpp = mat_pp_.modulus * t;
    if (particles) {
      mode(kpp, 2, qn, mat_pp_.beta_n);
      if (mat_pp_.friction > 0) mode(kpp / mat_pp_.kappa, 2, qt, mat_pp_.beta_s);
    }
    if (walls && !walls_.empty()) {
      const double kw = kn_wall(mat_pw_, t);
      mode(kw, 1, qn, mat_pw_.beta_n);
      if (wall_friction_used()) mode(kw / mat_pw_.kappa, 1, qt, mat_pw_.beta_s);
    }
  }
  return best;
}

double World::dt() {
  if (!dt_valid_) {
    params_.check();
    const double ws = params_.wall_safety > 0 ? params_.wall_safety : params_.safety;
    dt_ = params_.dt > 0 ? params_.dt
                         : std::min(params_.safety * critical_step_particles(), ws * critical_step_walls());
    if (!std::isfinite(dt_)) dt_ = 0;
    dt_valid_ = true;
  }
  return dt_;
}

void World::update_guard() {
  // The time step comes from one contact per body (critical_modes). A body held by several
  // contacts in one direction (a flat face on a wall, a light clump wedged between two others)
  // has a faster mode, and a more damped one: its contacts' dashpots add up as their springs do,
  // and an explicit step is stable only below 2(sqrt(1+ζ²) − ζ)/ω. With K = Σ k·g·gᵀ and
  // C = Σ c·g·gᵀ over its contacts, g = (n, r×n) (and the tangent with friction), the fastest
  // mode is the top eigenpair (ω², v) of M^-½ K M^-½ and ζ = vᵀ M^-½ C M^-½ v / 2ω. Where dt
  // exceeds guard × that mode's stable step, the body's inertia (mass and moment alike; its
  // weight stays) is scaled until it is stable, as density scaling does in quasi-static DEM.
  // Computed at each neighbour-list rebuild from the listed pairs within a quarter skin (those
  // touching or about to). A particle contact counts for both partners: for body b with factor
  // 1 + m_b/m_other, at most 2 (an identical partner moving opposite, as critical_modes has it).
  // Each body sums its own contacts through the incidence lists (its particle contacts in list
  // order, then its wall contacts), so bodies are independent and the sums run in the order a
  // serial pass over the lists would add them: the same factors on any number of threads.
  const int n = n_bodies();
  stab_.assign(n, 1.0);
  guard_valid_ = true;
  if (!(params_.guard > 0) || !(dt_ > 0) || n == 0) return;
  const double t = params_.thickness;
  const bool fpp = mat_pp_.friction > 0;
  const double near = 0.25 * skin_;  // contacts touching or about to: most of a rebuild interval
  auto scaled = [](const double* m, double sm, double si) {
    Eigen::Matrix3d A;
    A << m[0] * sm * sm, m[1] * sm * sm, m[2] * sm * si,
         m[1] * sm * sm, m[3] * sm * sm, m[4] * sm * si,
         m[2] * sm * si, m[4] * sm * si, m[5] * si * si;
    return A;
  };
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads()) if (par_)
  for (int b = 0; b < n; ++b) {
    double K[6] = {0, 0, 0, 0, 0, 0}, C[6] = {0, 0, 0, 0, 0, 0};
    auto add = [&](double k, double c, double nx, double ny, double ax, double ay) {
      const double g[3] = {nx, ny, cross(Vec2(ax, ay), Vec2(nx, ny))};
      const double gg[6] = {g[0] * g[0], g[0] * g[1], g[0] * g[2], g[1] * g[1], g[1] * g[2], g[2] * g[2]};
      for (int e = 0; e < 6; ++e) K[e] += k * gg[e], C[e] += c * gg[e];
    };
    auto pair = [&](const Material& m, double k, double meff, bool fric, double nx, double ny, double ax,
                    double ay, double times) {
      add(times * k, times * 2 * m.beta_n * std::sqrt(meff * k), nx, ny, ax, ay);
      if (fric) {
        const double ks = k / m.kappa;
        add(times * ks, times * 2 * m.beta_s * std::sqrt(meff * ks), -ny, nx, ax, ay);
      }
    };
    for (int e = inc_first_[b]; e < inc_first_[b + 1]; ++e) {
      const int c = inc_[e] >> 1;
      const int p = pp_a_[c], q = pp_b_[c], i = owner_[p], j = owner_[q];
      const double dx = world_[2 * q] - world_[2 * p], dy = world_[2 * q + 1] - world_[2 * p + 1];
      const double reach = rad_[p] + rad_[q] + near, d2 = dx * dx + dy * dy;
      if (!(d2 > 0) || d2 > reach * reach) continue;
      const double d = std::sqrt(d2);
      const double nx = dx / d, ny = dy / d;
      const double cx = world_[2 * p] + nx * rad_[p], cy = world_[2 * p + 1] + ny * rad_[p];
      const double k = kn_pebbles(mat_pp_, t, rad_[p], rad_[q]);
      const double meff = mass_[i] * mass_[j] / (mass_[i] + mass_[j]);
      const double times = std::min(2.0, 1.0 + mass_[b] / mass_[b == i ? j : i]);
      pair(mat_pp_, k, meff, fpp, nx, ny, cx - pos_[3 * b], cy - pos_[3 * b + 1], times);
    }
    for (int e = winc_first_[b]; e < winc_first_[b + 1]; ++e) {
      const int c = winc_[e] >> 1;
      const Wall& wl = walls_[pw_w_[c]];
      const int p = pw_p_[c];
      const Vec2 x(world_[2 * p], world_[2 * p + 1]);
      const Vec2 c0 = closest_on_segment(wl.a, wl.b, x);
      const double d = (x - c0).norm();
      if (!(d > 0) || d > rad_[p] + near) continue;
      const double nx = (x.x() - c0.x()) / d, ny = (x.y() - c0.y()) / d;
      const double ax = x.x() - nx * rad_[p] - pos_[3 * b], ay = x.y() - ny * rad_[p] - pos_[3 * b + 1];
      const double mu = wl.friction >= 0 ? wl.friction : mat_pw_.friction;
      pair(mat_pw_, kn_wall(mat_pw_, t), mass_[b], mu > 0, nx, ny, ax, ay, 1.0);
    }
    if (K[0] + K[3] + K[5] == 0) continue;
    const double sm = 1 / std::sqrt(mass_[b]), si = 1 / std::sqrt(inertia_[b]);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scaled(K, sm, si));
    const double lam = es.eigenvalues()(2);
    if (!(lam > 0)) continue;
    const Eigen::Vector3d v = es.eigenvectors().col(2);
    const double omega = std::sqrt(lam);
    // scaling the inertia by s divides ω by √s; the dashpots damp the scaled mass (world.cpp),
    // so they grow by √s and ζ stays: find the smallest stable s
    const double zeta = std::max(0.0, v.dot(scaled(C, sm, si) * v)) / (2 * omega);
    auto stable = [&](double s) {
      return dt_ <= params_.guard * dem::critical_step(omega / std::sqrt(s), zeta);
    };
    if (stable(1.0)) continue;
    double lo = 1.0, hi = 2.0;
    while (!stable(hi)) lo = hi, hi *= 2;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      (stable(mid) ? hi : lo) = mid;
    }
    stab_[b] = hi;
  }
}

}  // namespace clumpcore::dem
