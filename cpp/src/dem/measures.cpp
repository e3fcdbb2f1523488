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
  if (!std::isnan(band_[0])) {
    if (rec_.acc_band.size() == 5 && rec_.acc_band[4] > 0) {
      for (int i = 0; i < 4; ++i) rec_.band_mean.push_back(rec_.acc_band[i] / rec_.acc_band[4]);
    } else {
      const auto b = band_stress(band_[0], band_[1], band_[2], band_[3]);
      rec_.band_mean.insert(rec_.band_mean.end(), b.begin(), b.end());
    }
    rec_.acc_band.assign(5, 0.0);
  }
  std::fill(rec_.acc.begin(), rec_.acc.end(), 0.0);
  rec_.acc_n = 0;
  for (const auto& s : servos_) rec_.servo_stress.push_back(s.stress);
}

namespace {
// the fraction of the segment a → b inside [x0, x1] × [y0, y1] (Liang–Barsky; a convex box cuts a
// segment in one piece)
double inside_fraction(double ax, double ay, double bx, double by, double x0, double x1, double y0,
                       double y1) {
  double t0 = 0, t1 = 1;
  const double dx = bx - ax, dy = by - ay;
  auto clip = [&](double p, double q) {  // p t <= q
    if (p == 0) return q >= 0;
    const double r = q / p;
    if (p < 0) {
      if (r > t1) return false;
      if (r > t0) t0 = r;
    } else {
      if (r < t0) return false;
      if (r < t1) t1 = r;
    }
    return true;
  };
  if (clip(-dx, ax - x0) && clip(dx, x1 - ax) && clip(-dy, ay - y0) && clip(dy, y1 - ay))
    return std::max(0.0, t1 - t0);
  return 0.0;
}
}  // namespace

std::array<double, 4> World::band_stress(double x0, double x1, double y0, double y1) const {
  if (!(std::isfinite(x0) && std::isfinite(x1) && std::isfinite(y0) && std::isfinite(y1) && x1 > x0 && y1 > y0))
    throw InputError("band_stress: need finite x0 < x1 and y0 < y1");
  std::array<double, 4> s{0, 0, 0, 0};
  // the force f on a body at contact point c: f ⊗ (the part of c - centre inside the rectangle)
  auto add = [&](int b, double cx, double cy, double fx, double fy) {
    const double X = pos_[3 * b], Y = pos_[3 * b + 1];
    const double w = inside_fraction(X, Y, cx, cy, x0, x1, y0, y1);
    if (w == 0) return;
    const double lx = w * (cx - X), ly = w * (cy - Y);
    s[0] += fx * lx, s[1] += fx * ly, s[2] += fy * lx, s[3] += fy * ly;
  };
  for (size_t k = 0; k < pp_a_.size(); ++k) {
    if (!pp_touch_[k]) continue;
    const int p = pp_a_[k], q = pp_b_[k];
    const double dx = world_[2 * q] - world_[2 * p], dy = world_[2 * q + 1] - world_[2 * p + 1];
    const double d = std::hypot(dx, dy), overlap = rad_[p] + rad_[q] - d;
    const double nx = d > 0 ? dx / d : 1.0, ny = d > 0 ? dy / d : 0.0;
    const double cx = world_[2 * p] + nx * (rad_[p] - 0.5 * overlap);
    const double cy = world_[2 * p + 1] + ny * (rad_[p] - 0.5 * overlap);
    const double fx = pp_out_[4 * k], fy = pp_out_[4 * k + 1];   // on q's body
    add(owner_[q], cx, cy, fx, fy);
    add(owner_[p], cx, cy, -fx, -fy);
  }
  for (size_t k = 0; k < pw_w_.size(); ++k) {
    if (!pw_touch_[k]) continue;
    const int p = pw_p_[k];
    const Wall& wl = walls_[pw_w_[k]];
    const Vec2 x(world_[2 * p], world_[2 * p + 1]);
    const Vec2 c0 = closest_on_segment(wl.a, wl.b, x);
    const double dx = x.x() - c0.x(), dy = x.y() - c0.y(), d = std::hypot(dx, dy);
    const double r = rad_[p], overlap = r - d;
    const double nx = d > 0 ? dx / d : 0.0, ny = d > 0 ? dy / d : 1.0;
    add(owner_[p], x.x() - nx * (r - 0.5 * overlap), x.y() - ny * (r - 0.5 * overlap), pw_out_[4 * k],
        pw_out_[4 * k + 1]);
  }
  const double a = (x1 - x0) * (y1 - y0) * params_.thickness;
  for (double& v : s) v /= a;
  return s;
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
