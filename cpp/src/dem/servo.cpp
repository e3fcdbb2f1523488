#include "clumpcore/dem/servo.hpp"

#include <cmath>
#include <string>

namespace clumpcore::dem {

void Servo::check(int n_walls) const {
  if (walls.empty()) throw InputError("servo: needs at least one wall");
  for (size_t i = 0; i < walls.size(); ++i) {
    const int w = walls[i];
    if (w < 0 || w >= n_walls)
      throw InputError("servo: wall index " + std::to_string(w) + " does not exist");
    for (size_t j = 0; j < i; ++j)
      if (walls[j] == w)  // its force would be counted twice in the measured stress
        throw InputError("servo: wall " + std::to_string(w) + " is listed twice");
  }
  if (!direction.allFinite() || std::fabs(direction.norm() - 1) > 1e-9)
    throw InputError("servo: direction must be a unit vector");
  if (!(target >= 0) || !std::isfinite(target)) throw InputError("servo: target stress must be >= 0");
  if (!(length > 0) || !std::isfinite(length)) throw InputError("servo: length must be > 0");
  if (!(alpha > 0 && alpha <= 1)) throw InputError("servo: alpha must be in (0, 1]");
  if (!(vmax > 0) || !std::isfinite(vmax)) throw InputError("servo: vmax must be > 0");
  if (!(ki >= 0 && ki <= 1)) throw InputError("servo: ki must be in [0, 1]");
}

double servo_stress(const Servo& s, const std::vector<Wall>& walls, double thickness) {
  double f = 0;
  for (int w : s.walls) f -= walls[w].force.dot(s.direction);
  return f / (s.length * thickness);
}

double servo_speed(const Servo& s, double stress, double stiffness, double thickness, double dt) {
  // with no contact the walls approach at full speed
  const double err = s.target - stress;
  if (stiffness <= 0) return err > 0 ? s.vmax : (err < 0 ? -s.vmax : 0.0);
  const double gain = s.alpha * s.length * thickness / (stiffness * dt);
  const double v = gain * err;
  return std::fmax(-s.vmax, std::fmin(s.vmax, v));
}

double servo_update(Servo& s, double stress, double stiffness, double thickness, double dt) {
  const double p = servo_speed(s, stress, stiffness, thickness, dt);
  if (stiffness <= 0) s.integral = 0;  // out of contact: nothing to follow, no wind-up
  else if (s.ki > 0) s.integral = std::fmax(-s.vmax, std::fmin(s.vmax, s.integral + s.ki * p));
  return std::fmax(-s.vmax, std::fmin(s.vmax, p + s.integral));
}

}  // namespace clumpcore::dem
