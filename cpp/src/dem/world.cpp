#include "clumpcore/dem/world.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "clumpcore/clump.hpp"
#include "clumpcore/threads.hpp"
#include "kernels.hpp"

#ifdef CLUMPCORE_OPENMP
#include <omp.h>
#endif

namespace clumpcore::dem {

using kernel::kAhead;
using kernel::prefetch;

namespace {

// merge contact history from an old sorted key list into a new one
void carry_history(const std::vector<int32_t>& oa, const std::vector<int32_t>& ob,
                   const std::vector<double>& old, const std::vector<int32_t>& na,
                   const std::vector<int32_t>& nb, std::vector<double>& out) {
  out.assign(na.size(), 0.0);
  size_t i = 0;
  for (size_t k = 0; k < na.size() && i < oa.size(); ++k) {
    while (i < oa.size() && (oa[i] < na[k] || (oa[i] == na[k] && ob[i] < nb[k]))) ++i;
    if (i < oa.size() && oa[i] == na[k] && ob[i] == nb[k]) out[k] = old[i];
  }
}

// body → (pair · 2 + side) lists in pair order
void incidence(int nb, const std::vector<int32_t>& owner, const std::vector<int32_t>& a,
               const std::vector<int32_t>* b, std::vector<int32_t>& first,
               std::vector<int32_t>& idx) {
  first.assign(nb + 1, 0);
  for (size_t k = 0; k < a.size(); ++k) {
    ++first[owner[a[k]] + 1];
    if (b) ++first[owner[(*b)[k]] + 1];
  }
  for (int i = 0; i < nb; ++i) first[i + 1] += first[i];
  idx.resize(first[nb]);
  std::vector<int32_t> fill(first.begin(), first.end() - 1);
  for (size_t k = 0; k < a.size(); ++k) {
    idx[fill[owner[a[k]]]++] = static_cast<int32_t>(2 * k);
    if (b) idx[fill[owner[(*b)[k]]]++] = static_cast<int32_t>(2 * k + 1);
  }
}

}  // namespace

void Params::check() const {
  if (!(thickness > 0) || !std::isfinite(thickness)) throw InputError("thickness must be > 0");
  if (!gravity.allFinite()) throw InputError("gravity must be finite");
  // 1 is the stability limit of the stiffest contact: past it a run is unstable by definition
  if (!(safety > 0 && safety <= 1))
    throw InputError("safety factor must be in (0, 1] (1: the stability limit of the stiffest contact), got " +
                     std::to_string(safety));
  if (!(wall_safety >= 0 && wall_safety <= 1))
    throw InputError("wall safety factor must be in [0, 1] (0: the safety factor), got " +
                     std::to_string(wall_safety));
  if (!(dt >= 0) || !std::isfinite(dt)) throw InputError("dt must be >= 0 (0: automatic)");
  if (!(skin >= 0) || !std::isfinite(skin)) throw InputError("skin must be >= 0 (0: automatic)");
  if (!(local_damping >= 0 && local_damping < 1))
    throw InputError("local_damping must be in [0, 1)");
  if (!(drag >= 0 && std::isfinite(drag))) throw InputError("drag must be finite and >= 0 (1/s)");
  if (!(max_overlap > 0 && max_overlap <= 1)) throw InputError("max_overlap must be in (0, 1]");
  if (!(guard >= 0 && guard <= 1))
    throw InputError("stability guard must be in [0, 1] (0: off; a body is scaled when its fastest mode "
                     "needs less than guard x its stable step), got " + std::to_string(guard));
  resolve_threads(threads, "DEM world");
  if (parallel_min < 1) throw InputError("parallel_min must be >= 1");
}

void Record::clear() {
  step.clear(), time.clear(), kinetic.clear(), unbalanced.clear(), coordination.clear();
  wall.clear(), wall_mean.clear(), servo_stress.clear(), acc.clear();
  wall_above_mean.clear(), above_mass.clear(), acc_above.clear();
  band_mean.clear(), acc_band.clear();
  acc_n = 0;
}

World::World(const Params& p) : params_(p) {
  params_.check();
  mat_pw_.modulus = 5e9;
  first_.push_back(0);
}

int World::nthreads() const {
#ifdef CLUMPCORE_OPENMP
  return params_.threads > 0 ? params_.threads : omp_get_max_threads();
#else
  return 1;
#endif
}

// ---- scene ---------------------------------------------------------------------------------

void World::check_no_views(const char* what) const {
  if (live_views_ > 0)
    throw InputError(std::string(what) + ": " + std::to_string(live_views_) +
                     " numpy view(s) of positions or velocities are alive, and they would point at "
                     "freed memory afterwards; drop them first (del, or take a .copy())");
}

int World::add_clump(const std::vector<Circle>& circles, Vec2 pos, double theta,
                     double density) {
  check_no_views("add a body");
  if (circles.empty()) throw InputError("clump: needs at least one circle");
  for (const auto& c : circles)
    if (!c.c.allFinite() || !(c.r > 0) || !std::isfinite(c.r))
      throw InputError("clump: circles need finite centres and radii > 0");
  if (!pos.allFinite() || !std::isfinite(theta)) throw InputError("clump: pose must be finite");
  if (!(density > 0) || !std::isfinite(density)) throw InputError("clump: density must be > 0");
  const double t = params_.thickness;
  Vec2 com{0, 0};
  double area, polar;
  if (circles.size() == 1) {
    com = circles[0].c;
    area = M_PI * circles[0].r * circles[0].r;
    polar = 0.5 * area * circles[0].r * circles[0].r;
  } else {
    const UnionProps u = union_properties(circles);
    area = u.area, com = u.centroid, polar = u.polar;
  }
  const int b = n_bodies();
  pos_.insert(pos_.end(), {pos.x(), pos.y(), theta});
  vel_.insert(vel_.end(), {0.0, 0.0, 0.0});
  frc_.insert(frc_.end(), {0.0, 0.0, 0.0});
  mass_.push_back(density * area * t);
  inertia_.push_back(density * polar * t);
  stab_.push_back(1.0);
  size_.push_back(std::sqrt(area / M_PI));
  double reach = 0, arm = 0;
  for (const auto& c : circles) {
    const Vec2 l = c.c - com;
    local_.insert(local_.end(), {l.x(), l.y()});
    world_.insert(world_.end(), {0.0, 0.0});
    rad_.push_back(c.r);
    owner_.push_back(b);
    reach = std::max(reach, l.norm() + c.r);
    arm = std::max(arm, l.norm());
    if (l.norm() > 0) all_discs_ = false;
  }
  reach_.push_back(reach);
  arm_.push_back(arm);
  first_.push_back(static_cast<int32_t>(rad_.size()));
  dt_valid_ = forces_valid_ = lists_valid_ = skin_valid_ = false;
  return b;
}

int World::add_disc(Vec2 pos, double radius, double density) {
  return add_clump({Circle{Vec2(0, 0), radius}}, pos, 0.0, density);
}

int World::add_wall(Vec2 a, Vec2 b, Vec2 velocity) {
  Wall w;
  w.a = a, w.b = b, w.velocity = velocity;
  check_wall(w);
  walls_.push_back(w);
  dt_valid_ = forces_valid_ = lists_valid_ = false;
  return static_cast<int>(walls_.size()) - 1;
}

int World::add_servo(const Servo& s) {
  s.check(static_cast<int>(walls_.size()));
  servos_.push_back(s);
  return static_cast<int>(servos_.size()) - 1;
}

void World::set_domain(Vec2 lo, Vec2 hi) {
  if (!lo.allFinite() || !hi.allFinite() || !(hi.x() > lo.x()) || !(hi.y() > lo.y()))
    throw InputError("domain: need finite lo < hi");
  lo_ = lo, hi_ = hi, domain_set_ = true, domain_user_ = true;
}

void World::set_material(bool wall_pair, const Material& m) {
  m.check(wall_pair ? "particle-wall" : "particle-particle");
  (wall_pair ? mat_pw_ : mat_pp_) = m;
  dt_valid_ = guard_valid_ = false;  // the next step uses it; forces of this state stand
}

void World::set_wall_friction(int wall, double friction) {
  if (wall < 0 || wall >= static_cast<int>(walls_.size()))
    throw InputError("no wall " + std::to_string(wall));
  if (!std::isfinite(friction)) throw InputError("wall friction must be finite (< 0: the material's)");
  walls_[wall].friction = friction;
  dt_valid_ = guard_valid_ = false;
}

void World::set_split(double y) {
  if (std::isinf(y)) throw InputError("split plane: y must be finite (NaN: off)");
  split_y_ = y;
  rec_.acc_above.clear();   // the running sums start at the next step
}

void World::set_band(double x0, double x1, double y0, double y1) {
  if (std::isnan(x0)) {
    band_ = {x0, 0, 0, 0};
  } else {
    if (!(std::isfinite(x0) && std::isfinite(x1) && std::isfinite(y0) && std::isfinite(y1) && x1 > x0 && y1 > y0))
      throw InputError("measurement band: need finite x0 < x1 and y0 < y1 (x0 NaN: off)");
    band_ = {x0, x1, y0, y1};
  }
  rec_.acc_band.clear();   // the running sums start at the next step
}

void World::set_wall_velocity(int wall, Vec2 velocity) {
  if (wall < 0 || wall >= static_cast<int>(walls_.size())) throw InputError("no wall " + std::to_string(wall));
  if (!velocity.allFinite()) throw InputError("wall velocity must be finite");
  walls_[wall].velocity = velocity;
}

void World::set_servo(int servo, std::optional<double> target, std::optional<bool> active,
                      std::optional<double> vmax) {
  if (servo < 0 || servo >= static_cast<int>(servos_.size())) throw InputError("no servo " + std::to_string(servo));
  if (target && (!(*target >= 0) || !std::isfinite(*target))) throw InputError("servo: target stress must be >= 0");
  if (vmax && (!(*vmax > 0) || !std::isfinite(*vmax))) throw InputError("servo: vmax must be > 0");
  Servo& s = servos_[servo];
  if (target) s.target = *target;
  if (vmax) s.vmax = *vmax;
  if (active) s.active = *active;
}

bool World::wall_friction_used() const {
  if (mat_pw_.friction > 0) return true;
  for (const auto& w : walls_)
    if (w.friction > 0) return true;
  return false;
}

// ---- stages ------------------------------------------------------------------------------------

void World::kick(double h) {
  const int n = n_bodies();
#pragma omp parallel for schedule(static) num_threads(nthreads()) if (par_)
  for (int b = 0; b < n; ++b) {
    const double im = h / (mass_[b] * stab_[b]), ii = h / (inertia_[b] * stab_[b]);
    vel_[3 * b] += frc_[3 * b] * im;
    vel_[3 * b + 1] += frc_[3 * b + 1] * im;
    vel_[3 * b + 2] += frc_[3 * b + 2] * ii;
  }
}

void World::drift(double h) {
  const int n = 3 * n_bodies();
#pragma omp parallel for schedule(static) num_threads(nthreads()) if (par_)
  for (int i = 0; i < n; ++i) pos_[i] += h * vel_[i];
  for (auto& w : walls_) {
    const Vec2 d = h * w.velocity;
    w.a += d, w.b += d, w.moved += d;
  }
}

void World::update_pebbles() {
  const int n = n_bodies();
  if (all_discs_) {
#pragma omp parallel for schedule(static) num_threads(nthreads()) if (par_)
    for (int b = 0; b < n; ++b) world_[2 * b] = pos_[3 * b], world_[2 * b + 1] = pos_[3 * b + 1];
    return;
  }
  // the work is per pebble: a few hundred many-pebble clumps are worth both cores
#pragma omp parallel for schedule(static) num_threads(nthreads()) if (par_)
  for (int b = 0; b < n; ++b) {
    const double c = std::cos(pos_[3 * b + 2]), s = std::sin(pos_[3 * b + 2]);
    const double x = pos_[3 * b], y = pos_[3 * b + 1];
    for (int p = first_[b]; p < first_[b + 1]; ++p) {
      const double lx = local_[2 * p], ly = local_[2 * p + 1];
      world_[2 * p] = x + c * lx - s * ly;
      world_[2 * p + 1] = y + s * lx + c * ly;
    }
  }
}

bool World::lists_stale() const {
  if (!lists_valid_) return true;
  double db = 0;
  const int n = n_bodies();
  for (int b = 0; b < n; ++b) {
    const double dx = pos_[3 * b] - ref_pos_[3 * b], dy = pos_[3 * b + 1] - ref_pos_[3 * b + 1];
    const double d = std::sqrt(dx * dx + dy * dy) +
                     std::fabs(pos_[3 * b + 2] - ref_pos_[3 * b + 2]) * arm_[b];
    db = std::max(db, d);
  }
  double dw = 0;
  for (size_t w = 0; w < walls_.size(); ++w) dw = std::max(dw, (walls_[w].a - wall_ref_[w]).norm());
  return 2 * db >= skin_ || db + dw >= skin_;
}

void World::rebuild_lists() {
  const int n = n_bodies();
  const double skin = skin_;
  ++rebuilds_;
  // bodies whose bounding discs come within the skin
  std::vector<double> bx(n), by(n);
  for (int b = 0; b < n; ++b) bx[b] = pos_[3 * b], by[b] = pos_[3 * b + 1];
  const auto bodies = grid_.pairs(bx, by, reach_, skin, par_ ? nthreads() : 1);

  // pebble pairs of those bodies within the skin
  std::vector<int32_t> na, nb;
  {
    const long long nbp = static_cast<long long>(bodies.size());
    const int nt = nthreads();
    // pairs as (p << 32 | q) keys: sorted by (p, q) with one integer compare
    std::vector<std::vector<uint64_t>> part(nt);
#pragma omp parallel num_threads(nt) if (par_)
    {
      int tid = 0;
#ifdef CLUMPCORE_OPENMP
      tid = omp_get_thread_num();
#endif
      auto& mine = part[tid];
      std::vector<int32_t> sa, sb;
#pragma omp for schedule(static) nowait
      for (long long k = 0; k < nbp; ++k) {
        const int i = bodies[k].first, j = bodies[k].second;
        // pebbles of each body that reach the other's bounding disc
        auto near = [&](int self, int other, std::vector<int32_t>& sel) {
          sel.clear();
          const double ox = pos_[3 * other], oy = pos_[3 * other + 1];
          for (int p = first_[self]; p < first_[self + 1]; ++p) {
            const double dx = world_[2 * p] - ox, dy = world_[2 * p + 1] - oy;
            const double s = reach_[other] + rad_[p] + skin;
            if (dx * dx + dy * dy < s * s) sel.push_back(p);
          }
        };
        near(i, j, sa), near(j, i, sb);
        for (int p : sa)
          for (int q : sb) {
            const double dx = world_[2 * q] - world_[2 * p], dy = world_[2 * q + 1] - world_[2 * p + 1];
            const double s = rad_[p] + rad_[q] + skin;
            if (dx * dx + dy * dy < s * s)
              mine.push_back(static_cast<uint64_t>(std::min(p, q)) << 32 | static_cast<uint64_t>(std::max(p, q)));
          }
      }
      std::sort(mine.begin(), mine.end());   // each thread its own run; merged below
    }
    // a pebble pair belongs to one body pair, so the keys are distinct and the merged order is
    // the (p, q) order whatever the number of threads
    std::vector<uint64_t> all = std::move(part[0]);
    for (int t = 1; t < nt; ++t) {
      if (part[t].empty()) continue;
      std::vector<uint64_t> merged(all.size() + part[t].size());
      std::merge(all.begin(), all.end(), part[t].begin(), part[t].end(), merged.begin());
      all.swap(merged);
    }
    na.resize(all.size()), nb.resize(all.size());
    for (size_t k = 0; k < all.size(); ++k)
      na[k] = static_cast<int32_t>(all[k] >> 32), nb[k] = static_cast<int32_t>(all[k] & 0xffffffffu);
  }
  // shear history only where there is friction
  std::vector<double> hist;
  if (mat_pp_.friction > 0) carry_history(pp_a_, pp_b_, pp_shear_, na, nb, hist);
  else hist.assign(na.size(), 0.0);
  pp_a_.swap(na), pp_b_.swap(nb), pp_shear_.swap(hist);
  pp_out_.assign(4 * pp_a_.size(), 0.0);
  pp_touch_.assign(pp_a_.size(), 0);

  // pebble–wall pairs within the skin
  // (wall, pebble) in wall order, then pebble order: threads take contiguous runs of bodies and
  // their finds are joined in thread order, the list a serial pass would make
  std::vector<int32_t> wa, wp;
  {
    const int nt = par_ ? nthreads() : 1;
    std::vector<std::vector<int32_t>> part(nt);
    for (int w = 0; w < static_cast<int>(walls_.size()); ++w) {
      const Vec2 a = walls_[w].a, e = walls_[w].b;
#pragma omp parallel num_threads(nt) if (nt > 1)
      {
        int tid = 0;
#ifdef CLUMPCORE_OPENMP
        tid = omp_get_thread_num();
#endif
        auto& mine = part[tid];
        mine.clear();
#pragma omp for schedule(static)
        for (int b = 0; b < n; ++b) {
          const Vec2 c(pos_[3 * b], pos_[3 * b + 1]);
          if ((c - closest_on_segment(a, e, c)).norm() >= reach_[b] + skin) continue;
          for (int p = first_[b]; p < first_[b + 1]; ++p) {
            const Vec2 x(world_[2 * p], world_[2 * p + 1]);
            if ((x - closest_on_segment(a, e, x)).norm() < rad_[p] + skin) mine.push_back(p);
          }
        }
      }
      for (const auto& v : part) {
        wp.insert(wp.end(), v.begin(), v.end());
        wa.insert(wa.end(), v.size(), w);
      }
    }
  }
  if (wall_friction_used()) carry_history(pw_w_, pw_p_, pw_shear_, wa, wp, hist);
  else hist.assign(wa.size(), 0.0);
  pw_w_.swap(wa), pw_p_.swap(wp), pw_shear_.swap(hist);
  pw_out_.assign(4 * pw_w_.size(), 0.0);
  pw_touch_.assign(pw_w_.size(), 0);
  rebuild_incidence();
  update_parallel();
  update_guard();

  ref_pos_ = pos_;
  wall_ref_.resize(walls_.size());
  for (size_t w = 0; w < walls_.size(); ++w) wall_ref_[w] = walls_[w].a;
  lists_valid_ = true;
}

void World::update_parallel() {
  // one decision per step for every loop: a step whose work (pebbles and listed pairs) is below
  // parallel_min runs on one thread (a mix of parallel and serial loops costs more than either)
  const long long work = static_cast<long long>(n_pebbles()) + static_cast<long long>(pp_a_.size()) +
                         static_cast<long long>(pw_w_.size());
  par_ = nthreads() > 1 && work >= params_.parallel_min;
}

void World::rebuild_incidence() {
  incidence(n_bodies(), owner_, pp_a_, &pp_b_, inc_first_, inc_);
  incidence(n_bodies(), owner_, pw_p_, nullptr, winc_first_, winc_);
}

void World::body_forces() {
  const int n = n_bodies();
  const Vec2 g = params_.gravity;
  const double ld = params_.local_damping, drag = params_.drag;
#pragma omp parallel for schedule(static) num_threads(nthreads()) if (par_)
  for (int b = 0; b < n; ++b) {
    double fx = mass_[b] * g.x(), fy = mass_[b] * g.y(), tz = 0;
    if (drag > 0) {
      // a viscous background (a settling fluid): terminal speed |g| / drag for every body alike
      fx -= drag * mass_[b] * vel_[3 * b], fy -= drag * mass_[b] * vel_[3 * b + 1];
      tz -= drag * inertia_[b] * vel_[3 * b + 2];
    }
    for (int e = inc_first_[b]; e < inc_first_[b + 1]; ++e) {
      if (e + kAhead < inc_first_[n]) prefetch(&pp_out_[4 * (inc_[e + kAhead] >> 1)]);
      const int code = inc_[e], k = code >> 1;
      const double* o = &pp_out_[4 * k];
      if (code & 1) fx += o[0], fy += o[1], tz += o[3];
      else fx -= o[0], fy -= o[1], tz += o[2];
    }
    for (int e = winc_first_[b]; e < winc_first_[b + 1]; ++e) {
      const double* o = &pw_out_[4 * (winc_[e] >> 1)];
      fx += o[0], fy += o[1], tz += o[2];
    }
    if (ld > 0) {
      // Cundall: each component reduced by a·|F| against the velocity
      auto damp = [&](double f, double v) { return v != 0 ? f - ld * std::fabs(f) * (v > 0 ? 1 : -1) : f; };
      fx = damp(fx, vel_[3 * b]), fy = damp(fy, vel_[3 * b + 1]), tz = damp(tz, vel_[3 * b + 2]);
    }
    frc_[3 * b] = fx, frc_[3 * b + 1] = fy, frc_[3 * b + 2] = tz;
  }
  // walls: pebble forces summed in list order
  for (auto& w : walls_) w.force = Vec2(0, 0), w.force_above = Vec2(0, 0), w.contacts = 0, w.stiffness = 0;
  const bool split = !std::isnan(split_y_);
  for (size_t k = 0; k < pw_w_.size(); ++k) {
    if (!pw_touch_[k]) continue;
    Wall& w = walls_[pw_w_[k]];
    const Vec2 f(pw_out_[4 * k], pw_out_[4 * k + 1]);
    w.force -= f;
    if (split && pos_[3 * owner_[pw_p_[k]] + 1] > split_y_) w.force_above -= f;
    w.contacts += 1, w.stiffness += pw_out_[4 * k + 3];
  }
}

void World::servo_control() {
  for (auto& s : servos_) {
    double k = 0;
    for (int w : s.walls) k += walls_[w].stiffness;
    s.stress = servo_stress(s, walls_, params_.thickness);
    if (!s.active) continue;
    const Vec2 v = servo_update(s, s.stress, k, params_.thickness, dt_) * s.direction;
    for (int w : s.walls) walls_[w].velocity = v;
  }
}

void World::check_state() {
  const int n = n_bodies();
  int bad = INT_MAX, out = INT_MAX;
  const Vec2 lo = lo_, hi = hi_;
#pragma omp parallel for schedule(static) num_threads(nthreads()) reduction(min : bad, out) \
    if (par_)
  for (int b = 0; b < n; ++b) {
    const double* x = &pos_[3 * b];
    const double* v = &vel_[3 * b];
    if (!(std::isfinite(x[0]) && std::isfinite(x[1]) && std::isfinite(x[2]) &&
          std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2])))
      bad = std::min(bad, b);
    else if (x[0] < lo.x() || x[0] > hi.x() || x[1] < lo.y() || x[1] > hi.y())
      out = std::min(out, b);
  }
  std::ostringstream s;
  if (bad != INT_MAX) {
    s << "blow-up at step " << step_ << ": body " << bad
      << " has a non-finite position or velocity";
    throw SimulationError(s.str(), bad, step_);
  }
  if (out != INT_MAX) {
    s << "body " << out << " left the domain [" << lo.x() << ", " << hi.x() << "] x ["
      << lo.y() << ", " << hi.y() << "] at step " << step_ << " (at " << pos_[3 * out] << ", "
      << pos_[3 * out + 1] << ")";
    throw SimulationError(s.str(), out, step_);
  }
}

void World::prepare() {
  params_.check();
  update_parallel();
  if (n_bodies() == 0) throw InputError("world: no bodies to simulate");
  dt();
  if (!(dt_ > 0)) throw InputError("world: no finite time step (check masses and stiffness)");
  if (!skin_valid_) {
    if (params_.skin > 0) {
      skin_ = params_.skin;
    } else {
      std::vector<double> r = rad_;
      std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
      skin_ = 0.15 * r[r.size() / 2];  // bench_dem.py measures the trade
    }
    skin_valid_ = true;
  }
  if (!domain_user_ && !forces_valid_) {
    // the scene's box grown by its size on every side; it only grows as bodies are added
    Vec2 lo(pos_[0], pos_[1]), hi = lo;
    for (int b = 0; b < n_bodies(); ++b) {
      const Vec2 x(pos_[3 * b], pos_[3 * b + 1]);
      lo = lo.cwiseMin(x - Vec2::Constant(reach_[b])), hi = hi.cwiseMax(x + Vec2::Constant(reach_[b]));
    }
    for (const auto& w : walls_) lo = lo.cwiseMin(w.a.cwiseMin(w.b)), hi = hi.cwiseMax(w.a.cwiseMax(w.b));
    const double size = std::max(hi.x() - lo.x(), hi.y() - lo.y());
    lo -= Vec2::Constant(size), hi += Vec2::Constant(size);
    if (domain_set_) lo = lo.cwiseMin(lo_), hi = hi.cwiseMax(hi_);
    lo_ = lo, hi_ = hi, domain_set_ = true;
  }
  if (!forces_valid_) {
    update_pebbles();
    if (lists_stale()) rebuild_lists();
    initial_eval_ = true;  // an overlap found now was placed, not produced by a step
    contact_forces(0.0);  // forces of the current state; shear springs not advanced
    initial_eval_ = false;
    body_forces();
    forces_valid_ = true;
  }
  if (!guard_valid_) update_guard();
}

void World::step(long long n) {
  if (n < 0) throw InputError("step: n must be >= 0");
  prepare();
  for (long long s = 0; s < n; ++s) {
    kick(0.5 * dt_);
    drift(dt_);
    update_pebbles();
    if (lists_stale()) rebuild_lists();
    contact_forces(dt_);
    body_forces();
    kick(0.5 * dt_);
    servo_control();
    ++step_;
    time_ += dt_;
    check_state();
    if (rec_.every > 0) {
      // wall forces summed between samples (interval means)
      if (rec_.acc.size() != 2 * walls_.size()) rec_.acc.assign(2 * walls_.size(), 0.0), rec_.acc_n = 0;
      for (size_t w = 0; w < walls_.size(); ++w)
        rec_.acc[2 * w] += walls_[w].force.x(), rec_.acc[2 * w + 1] += walls_[w].force.y();
      if (!std::isnan(split_y_)) {
        if (rec_.acc_above.size() != 2 * walls_.size()) rec_.acc_above.assign(2 * walls_.size(), 0.0);
        for (size_t w = 0; w < walls_.size(); ++w)
          rec_.acc_above[2 * w] += walls_[w].force_above.x(), rec_.acc_above[2 * w + 1] += walls_[w].force_above.y();
      }
      if (!std::isnan(band_[0]) && step_ % std::max(1, rec_.every / 16) == 0) {
        if (rec_.acc_band.size() != 5) rec_.acc_band.assign(5, 0.0);
        const auto b = band_stress(band_[0], band_[1], band_[2], band_[3]);
        for (int i = 0; i < 4; ++i) rec_.acc_band[i] += b[i];
        rec_.acc_band[4] += 1;
      }
      ++rec_.acc_n;
      if (step_ % rec_.every == 0) take_sample();
    }
  }
}

}  // namespace clumpcore::dem
