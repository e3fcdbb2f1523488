// The contact forces of a step (pebble pairs, pebble-wall pairs) and the overlap error that
// names the pair when a contact is pressed past the engine's limit. The rest of the step is in
// world.cpp.
#include <algorithm>
#include <climits>
#include <cmath>
#include <sstream>

#include "clumpcore/dem/world.hpp"
#include "kernels.hpp"

namespace clumpcore::dem {

using kernel::crs;
using kernel::kAhead;
using kernel::prefetch;

void World::contact_forces(double h) {
  const double t = params_.thickness, lim = params_.max_overlap;
  const Material mp = mat_pp_, mw = mat_pw_;
  int bad_pp = INT_MAX, bad_pw = INT_MAX;
  const int npp = static_cast<int>(pp_a_.size());
  const double* W = world_.data();
  const double* V = vel_.data();
  const double* X = pos_.data();

  // pebble–pebble
#pragma omp parallel for schedule(static) num_threads(nthreads()) reduction(min : bad_pp) \
    if (par_)
  for (int k = 0; k < npp; ++k) {
    if (k + kAhead < npp) {
      // the second pebble of a pair is a gather (the first runs in order): ask for it early
      const int qa = pp_b_[k + kAhead];
      prefetch(W + 2 * qa), prefetch(&rad_[qa]), prefetch(&owner_[qa]);
    }
    const int p = pp_a_[k], q = pp_b_[k];
    double* out = &pp_out_[4 * k];
    const double dx = W[2 * q] - W[2 * p], dy = W[2 * q + 1] - W[2 * p + 1];
    const double rp = rad_[p], rq = rad_[q], rs = rp + rq;
    const double d2 = dx * dx + dy * dy;
    if (d2 >= rs * rs) {
      out[0] = out[1] = out[2] = out[3] = 0, pp_touch_[k] = 0, pp_shear_[k] = 0;
      continue;
    }
    const double d = std::sqrt(d2);
    const double overlap = rs - d;
    const int i = owner_[p], j = owner_[q];
    if (overlap > lim * std::min(size_[i], size_[j]) || !(d > 0)) bad_pp = std::min(bad_pp, k);
    const double nx = d > 0 ? dx / d : 1.0, ny = d > 0 ? dy / d : 0.0;
    // contact point and lever arms
    const double cx = W[2 * p] + nx * (rp - 0.5 * overlap), cy = W[2 * p + 1] + ny * (rp - 0.5 * overlap);
    const double ax = cx - X[3 * i], ay = cy - X[3 * i + 1];
    const double bx = cx - X[3 * j], by = cy - X[3 * j + 1];
    // velocity of j relative to i at the contact
    const double vx = (V[3 * j] - V[3 * j + 2] * by) - (V[3 * i] - V[3 * i + 2] * ay);
    const double vy = (V[3 * j + 1] + V[3 * j + 2] * bx) - (V[3 * i + 1] + V[3 * i + 2] * ax);
    const double vn = vx * nx + vy * ny, vt = -vx * ny + vy * nx;
    // the dashpots damp the mass the body moves with: the guard's scaled one where it scales
    const double mi = mass_[i] * stab_[i], mj = mass_[j] * stab_[j];
    const double kn = kn_pebbles(mp, t, rp, rq);
    const ContactForce f = linear_contact(mp, kn, mi * mj / (mi + mj), overlap, vn, vt, h, pp_shear_[k]);
    const double fx = f.fn * nx - f.ft * ny, fy = f.fn * ny + f.ft * nx;  // on j
    out[0] = fx, out[1] = fy;
    out[2] = -crs(ax, ay, fx, fy), out[3] = crs(bx, by, fx, fy);
    pp_touch_[k] = 1;
  }

  // pebble–wall
  const int npw = static_cast<int>(pw_w_.size());
#pragma omp parallel for schedule(static) num_threads(nthreads()) reduction(min : bad_pw) \
    if (par_)
  for (int k = 0; k < npw; ++k) {
    const Wall& wl = walls_[pw_w_[k]];
    const int p = pw_p_[k], i = owner_[p];
    double* out = &pw_out_[4 * k];
    const Vec2 x(W[2 * p], W[2 * p + 1]);
    const Vec2 c0 = closest_on_segment(wl.a, wl.b, x);
    const double dx = x.x() - c0.x(), dy = x.y() - c0.y(), r = rad_[p];
    const double d2 = dx * dx + dy * dy;
    if (d2 >= r * r) {
      out[0] = out[1] = out[2] = out[3] = 0, pw_touch_[k] = 0, pw_shear_[k] = 0;
      continue;
    }
    const double d = std::sqrt(d2), overlap = r - d;
    if (overlap > lim * size_[i] || !(d > 0)) bad_pw = std::min(bad_pw, k);
    const double nx = d > 0 ? dx / d : 0.0, ny = d > 0 ? dy / d : 1.0;  // wall → pebble
    const double cx = x.x() - nx * (r - 0.5 * overlap), cy = x.y() - ny * (r - 0.5 * overlap);
    const double bx = cx - X[3 * i], by = cy - X[3 * i + 1];
    const double vx = (V[3 * i] - V[3 * i + 2] * by) - wl.velocity.x();
    const double vy = (V[3 * i + 1] + V[3 * i + 2] * bx) - wl.velocity.y();
    const double vn = vx * nx + vy * ny, vt = -vx * ny + vy * nx;
    const double kn = kn_wall(mw, t);
    Material mk = mw;
    if (wl.friction >= 0) mk.friction = wl.friction;
    const double mi = mass_[i] * stab_[i];
    const ContactForce f = linear_contact(mk, kn, mi, overlap, vn, vt, h, pw_shear_[k]);
    const double fx = f.fn * nx - f.ft * ny, fy = f.fn * ny + f.ft * nx;  // on the pebble
    // the servo's view of this contact: force change per unit wall displacement in one step
    const double cn = 2.0 * mw.beta_n * std::sqrt(mi * kn);
    out[0] = fx, out[1] = fy, out[2] = crs(bx, by, fx, fy), out[3] = kn + (h > 0 ? cn / h : 0.0);
    pw_touch_[k] = 1;
  }
  if (bad_pp != INT_MAX) fail_overlap(bad_pp, false);
  if (bad_pw != INT_MAX) fail_overlap(bad_pw, true);
}

void World::fail_overlap(int k, bool wall) const {
  std::ostringstream s;
  if (wall) {
    const int p = pw_p_[k];
    const Vec2 x(world_[2 * p], world_[2 * p + 1]);
    const Wall& w = walls_[pw_w_[k]];
    const double ov = rad_[p] - (x - closest_on_segment(w.a, w.b, x)).norm();
    if (initial_eval_) {
      initial_eval_ = false;
      s << "before step " << step_ << ": body " << owner_[p] << " is placed across wall " << pw_w_[k]
        << " (it overlaps the wall by " << ov / size_[owner_[p]] * 100
        << "% of its equal-area radius, limit " << params_.max_overlap * 100 << "%): move it clear of the wall";
    } else {
      s << "blow-up at step " << step_ << ": body " << owner_[p] << " overlaps wall " << pw_w_[k]
        << " by " << ov / size_[owner_[p]] * 100 << "% of its equal-area radius (limit "
        << params_.max_overlap * 100 << "%); the time step is too large for the stiffness";
    }
    throw SimulationError(s.str(), owner_[p], step_);
  }
  const int p = pp_a_[k], q = pp_b_[k];
  const double d = std::hypot(world_[2 * q] - world_[2 * p], world_[2 * q + 1] - world_[2 * p + 1]);
  const double ov = rad_[p] + rad_[q] - d;
  if (initial_eval_) {
    s << "before step " << step_ << ": bodies " << owner_[p] << " and " << owner_[q]
      << " are placed overlapping by " << ov / std::min(size_[owner_[p]], size_[owner_[q]]) * 100
      << "% of the smaller body's equal-area radius (limit " << params_.max_overlap * 100
      << "%): place them apart";
  } else {
    s << "blow-up at step " << step_ << ": bodies " << owner_[p] << " and " << owner_[q]
      << " overlap by " << ov / std::min(size_[owner_[p]], size_[owner_[q]]) * 100
      << "% of the smaller body's equal-area radius (limit " << params_.max_overlap * 100
      << "%); the time step is too large for the stiffness";
  }
  initial_eval_ = false;
  throw SimulationError(s.str(), owner_[p], step_);
}

}  // namespace clumpcore::dem
