// Linear contact law: normal and shear springs, viscous dashpots, Coulomb limit.
#pragma once

#include <cmath>

namespace clumpcore::dem {

/// Contact parameters of one pair kind (particle–particle or particle–wall).
struct Material {
  double modulus = 5e8;    // effective modulus E* (Pa)
  double kappa = 1.5;      // normal-to-shear stiffness ratio kn/ks
  double friction = 0.0;   // Coulomb coefficient mu
  double beta_n = 0.5;     // normal dashpot, fraction of critical
  double beta_s = 0.5;     // shear dashpot, fraction of critical
  /// Throws InputError naming the bad field; `what` names the pair kind.
  void check(const char* what) const;
};

/// Pebble–pebble normal stiffness: E*·t·2·r_min/(r1+r2) (equal pebbles: E*·t).
inline double kn_pebbles(const Material& m, double t, double r1, double r2) {
  return m.modulus * t * 2.0 * std::fmin(r1, r2) / (r1 + r2);
}

/// Pebble–wall normal stiffness: 2·E*_w·t.
inline double kn_wall(const Material& m, double t) { return 2.0 * m.modulus * t; }

/// Forces of one contact, in its normal/tangent frame.
struct ContactForce {
  double fn = 0;  // normal force, positive pushes the pair apart
  double ft = 0;  // shear force on the second body along the tangent
  bool sliding = false;
};

/// One step of the linear law. overlap > 0; vn, vt: velocity of the second body relative to the
/// first along the normal (first → second) and tangent; meff: effective mass; shear: the shear
/// spring force carried between steps (updated; untouched when friction is 0).
inline ContactForce linear_contact(const Material& m, double kn, double meff, double overlap,
                                   double vn, double vt, double dt, double& shear) {
  ContactForce f;
  // normal: spring plus dashpot (no tension clamp, so restitution has its closed form)
  const double cn = 2.0 * m.beta_n * std::sqrt(meff * kn);
  f.fn = kn * overlap - cn * vn;
  if (m.friction <= 0.0) return f;
  // shear: incremental spring, dashpot, Coulomb limit on the total
  const double ks = kn / m.kappa;
  const double cs = 2.0 * m.beta_s * std::sqrt(meff * ks);
  shear -= ks * vt * dt;
  const double damp = -cs * vt;
  double ft = shear + damp;
  const double limit = m.friction * std::fmax(f.fn, 0.0);
  if (std::fabs(ft) > limit) {
    ft = std::copysign(limit, ft);
    shear = ft - damp;
    if (std::fabs(shear) > limit) shear = std::copysign(limit, shear);
    f.sliding = true;
  }
  f.ft = ft;
  return f;
}

/// Largest stable step of an explicit spring–dashpot oscillator: 2(sqrt(1+b²) − b)/omega.
inline double critical_step(double omega, double beta) {
  return 2.0 * (std::sqrt(1.0 + beta * beta) - beta) / omega;
}

}  // namespace clumpcore::dem
