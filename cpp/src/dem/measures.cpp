// What a World reports about itself: energies, contacts, the unbalanced-force ratio, coordination,
// the recorder's samples (with the split plane's) and the state hash. Read-only but for the
// recorder; the stepping itself is in world.cpp.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "clumpcore/dem/world.hpp"

namespace clumpcore::dem {

// ---- diagnostics -------------------------------------------------------------------------------

double World::kinetic_energy() const {
  double k = 0;
  for (int b = 0; b < n_bodies(); ++b) {
    const double* v = &vel_[3 * b];
    k += 0.5 * mass_[b] * (v[0] * v[0] + v[1] * v[1]) + 0.5 * inertia_[b] * v[2] * v[2];
  }
  return k;
}

Energy World::energy() const {
  Energy e;
  e.kinetic = kinetic_energy();
  const Vec2 g = params_.gravity;
  for (int b = 0; b < n_bodies(); ++b)
    e.potential -= mass_[b] * (g.x() * pos_[3 * b] + g.y() * pos_[3 * b + 1]);
  const double t = params_.thickness;
  auto spring = [&](const Material& m, double kn, double overlap, double shear) {
    double en = 0.5 * kn * overlap * overlap;
    if (m.friction > 0) en += 0.5 * shear * shear / (kn / m.kappa);
    return en;
  };
  for (size_t k = 0; k < pp_a_.size(); ++k) {
    const int p = pp_a_[k], q = pp_b_[k];
    const double d = std::hypot(world_[2 * q] - world_[2 * p], world_[2 * q + 1] - world_[2 * p + 1]);
    const double ov = rad_[p] + rad_[q] - d;
    if (ov > 0) e.elastic += spring(mat_pp_, kn_pebbles(mat_pp_, t, rad_[p], rad_[q]), ov, pp_shear_[k]);
  }
  for (size_t k = 0; k < pw_w_.size(); ++k) {
    const int p = pw_p_[k];
    const Wall& w = walls_[pw_w_[k]];
    const Vec2 x(world_[2 * p], world_[2 * p + 1]);
    const double ov = rad_[p] - (x - closest_on_segment(w.a, w.b, x)).norm();
    if (ov > 0) e.elastic += spring(mat_pw_, kn_wall(mat_pw_, t), ov, pw_shear_[k]);
  }
  return e;
}

int World::contacts() const {
  int c = 0;
  for (uint8_t t : pp_touch_) c += t;
  for (uint8_t t : pw_touch_) c += t;
  return c;
}

double World::unbalanced_ratio() const {
  // mean |net force| over bodies / mean |contact force| over contacts
  double net = 0, con = 0;
  int nc = 0;
  for (int b = 0; b < n_bodies(); ++b) net += std::hypot(frc_[3 * b], frc_[3 * b + 1]);
  for (size_t k = 0; k < pp_a_.size(); ++k)
    if (pp_touch_[k]) con += std::hypot(pp_out_[4 * k], pp_out_[4 * k + 1]), ++nc;
  for (size_t k = 0; k < pw_w_.size(); ++k)
    if (pw_touch_[k]) con += std::hypot(pw_out_[4 * k], pw_out_[4 * k + 1]), ++nc;
  if (nc == 0 || con == 0) return n_bodies() > 0 ? INFINITY : 0.0;
  return (net / n_bodies()) / (con / nc);
}

double World::coordination() const {
  // distinct touching body pairs (several pebble contacts between two bodies count once)
  std::vector<std::pair<int32_t, int32_t>> bp;
  for (size_t k = 0; k < pp_a_.size(); ++k)
    if (pp_touch_[k])
      bp.emplace_back(owner_[pp_a_[k]], owner_[pp_b_[k]]);
  std::sort(bp.begin(), bp.end());
  const auto n = std::unique(bp.begin(), bp.end()) - bp.begin();
  return n_bodies() > 0 ? 2.0 * static_cast<double>(n) / n_bodies() : 0.0;
}

void World::take_sample() {
  rec_.step.push_back(step_);
  rec_.time.push_back(time_);
  rec_.kinetic.push_back(kinetic_energy());
  rec_.unbalanced.push_back(unbalanced_ratio());
  rec_.coordination.push_back(coordination());
  for (const auto& w : walls_)
    rec_.wall.insert(rec_.wall.end(), {w.force.x(), w.force.y(), w.moved.x(), w.moved.y()});
  const double n = rec_.acc_n > 0 ? static_cast<double>(rec_.acc_n) : 1.0;
  for (size_t w = 0; w < walls_.size(); ++w) {
    const bool have = rec_.acc.size() == 2 * walls_.size() && rec_.acc_n > 0;
    rec_.wall_mean.push_back(have ? rec_.acc[2 * w] / n : walls_[w].force.x());
    rec_.wall_mean.push_back(have ? rec_.acc[2 * w + 1] / n : walls_[w].force.y());
  }
  if (!std::isnan(split_y_) && rec_.acc_above.size() == 2 * walls_.size()) {
    for (size_t w = 0; w < walls_.size(); ++w) {
      const bool have = rec_.acc_n > 0;
      rec_.wall_above_mean.push_back(have ? rec_.acc_above[2 * w] / n : walls_[w].force_above.x());
      rec_.wall_above_mean.push_back(have ? rec_.acc_above[2 * w + 1] / n : walls_[w].force_above.y());
    }
    double m = 0;
    for (size_t b = 0; b < mass_.size(); ++b)
      if (pos_[3 * b + 1] > split_y_) m += mass_[b];
    rec_.above_mass.push_back(m);
    std::fill(rec_.acc_above.begin(), rec_.acc_above.end(), 0.0);
  }
  std::fill(rec_.acc.begin(), rec_.acc.end(), 0.0);
  rec_.acc_n = 0;
  for (const auto& s : servos_) rec_.servo_stress.push_back(s.stress);
}

uint64_t World::state_hash() const {
  // FNV-1a over the bytes of the state
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const std::vector<double>& v) {
    for (double d : v) {
      uint64_t u;
      std::memcpy(&u, &d, 8);
      for (int i = 0; i < 8; ++i) h = (h ^ ((u >> (8 * i)) & 0xff)) * 1099511628211ull;
    }
  };
  mix(pos_), mix(vel_), mix(frc_), mix(pp_shear_), mix(pw_shear_);
  for (const auto& w : walls_) mix({w.a.x(), w.a.y(), w.velocity.x(), w.velocity.y()});
  return h;
}

}  // namespace clumpcore::dem
