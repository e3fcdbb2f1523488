#include "clumpcore/dem/wall.hpp"

#include <cmath>

namespace clumpcore::dem {

void check_wall(const Wall& w) {
  if (!w.a.allFinite() || !w.b.allFinite() || !w.velocity.allFinite())
    throw InputError("wall: end points and velocity must be finite");
  if ((w.b - w.a).norm() <= 0) throw InputError("wall: end points coincide (zero length)");
}

}  // namespace clumpcore::dem
