// Line walls: segments moving with a prescribed or servo-controlled velocity.
#pragma once

#include "clumpcore/geometry.hpp"

namespace clumpcore::dem {

struct Wall {
  Vec2 a{0, 0}, b{0, 0};   // end points (m)
  Vec2 velocity{0, 0};     // translation velocity (m/s)
  Vec2 moved{0, 0};        // displacement since it was added (m)
  Vec2 force{0, 0};        // total force the pebbles exert on it (N), last step
  Vec2 force_above{0, 0};  // the part of it from bodies whose centre lies above the split (World::set_split)
  int contacts = 0;        // pebbles touching it, last step
  double stiffness = 0;    // sum over those contacts of kn + cn/dt (N/m): what a servo sees
  double friction = -1;    // this wall's Coulomb coefficient; < 0: the particle-wall material's
};

/// Closest point to p on segment [a, b].
inline Vec2 closest_on_segment(const Vec2& a, const Vec2& b, const Vec2& p) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  double s = l2 > 0 ? (p - a).dot(ab) / l2 : 0.0;
  s = s < 0 ? 0 : (s > 1 ? 1 : s);
  return a + s * ab;
}

/// Throws InputError when the end points are not finite or coincide.
void check_wall(const Wall& w);

}  // namespace clumpcore::dem
