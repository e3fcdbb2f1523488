// World checkpoints: every field of the state as named flat arrays, and back.
//
// One visitor lists the fields once; saving copies them out, loading checks each size and copies
// them in. Incidence lists are derived data and are rebuilt from the neighbour lists on load.
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "clumpcore/dem/world.hpp"

namespace clumpcore::dem {

namespace {

// saving: fields are copied out into the State
struct Saver {
  State& out;
  void real(const char* n, std::vector<double>& v) { out[n].real = v; }
  template <class T>
  void ints(const char* n, std::vector<T>& v) { out[n].integer.assign(v.begin(), v.end()); }
  void scalar(const char* n, double& x) { out[n].real = {x}; }
  void scalar(const char* n, long long& x) { out[n].integer = {x}; }
  void scalar(const char* n, int& x) { out[n].integer = {x}; }
  void flag(const char* n, bool& x) { out[n].integer = {x ? 1 : 0}; }
  void vec(const char* n, Vec2& x) { out[n].real = {x.x(), x.y()}; }
  // sized: a vector whose length another field decides; here just copied
  void sized_real(const char* n, std::vector<double>& v, size_t) { real(n, v); }
  template <class T>
  void sized_ints(const char* n, std::vector<T>& v, size_t) { ints(n, v); }
  // optional: a field added after a format version; a checkpoint without it loads the default
  void optional_real(const char* n, std::vector<double>& v, size_t, double) { real(n, v); }
  void optional_any(const char* n, std::vector<double>& v) { real(n, v); }
};

// loading: each field must be there with the expected size
struct Loader {
  const State& in;
  const StateField& get(const char* n) const {
    auto it = in.find(n);
    if (it == in.end()) throw InputError(std::string("checkpoint: field '") + n + "' is missing");
    return it->second;
  }
  [[noreturn]] void bad(const char* n, size_t got, size_t want) const {
    throw InputError(std::string("checkpoint: field '") + n + "' has " + std::to_string(got) +
                     " values, expected " + std::to_string(want));
  }
  void real(const char* n, std::vector<double>& v) { v = get(n).real; }
  template <class T>
  void ints(const char* n, std::vector<T>& v) {
    const auto& f = get(n).integer;
    v.assign(f.begin(), f.end());
  }
  void sized_real(const char* n, std::vector<double>& v, size_t want) {
    const auto& f = get(n).real;
    if (f.size() != want) bad(n, f.size(), want);
    v = f;
  }
  template <class T>
  void sized_ints(const char* n, std::vector<T>& v, size_t want) {
    const auto& f = get(n).integer;
    if (f.size() != want) bad(n, f.size(), want);
    v.assign(f.begin(), f.end());
  }
  void optional_real(const char* n, std::vector<double>& v, size_t want, double fill) {
    if (in.find(n) == in.end()) return v.assign(want, fill);
    sized_real(n, v, want);
  }
  // a field added after a format version whose size the field itself gives (absent: empty)
  void optional_any(const char* n, std::vector<double>& v) {
    if (in.find(n) == in.end()) return v.clear();
    real(n, v);
  }
  double one_real(const char* n) const {
    const auto& f = get(n).real;
    if (f.size() != 1) bad(n, f.size(), 1);
    return f[0];
  }
  int64_t one_int(const char* n) const {
    const auto& f = get(n).integer;
    if (f.size() != 1) bad(n, f.size(), 1);
    return f[0];
  }
  void scalar(const char* n, double& x) { x = one_real(n); }
  void scalar(const char* n, long long& x) { x = one_int(n); }
  void scalar(const char* n, int& x) { x = static_cast<int>(one_int(n)); }
  void flag(const char* n, bool& x) { x = one_int(n) != 0; }
  void vec(const char* n, Vec2& x) {
    const auto& f = get(n).real;
    if (f.size() != 2) bad(n, f.size(), 2);
    x = Vec2(f[0], f[1]);
  }
};

void material_fields(std::vector<double>& v, Material& m, bool out) {
  double* f[] = {&m.modulus, &m.kappa, &m.friction, &m.beta_n, &m.beta_s};
  if (out) {
    v.clear();
    for (double* x : f) v.push_back(*x);
  } else {
    if (v.size() != 5) throw InputError("checkpoint: a material needs 5 values");
    for (int i = 0; i < 5; ++i) *f[i] = v[i];
  }
}

}  // namespace

template <class F>
void World::visit_state(F& f) {
  constexpr bool saving = std::is_same_v<F, Saver>;
  // parameters, materials, counters
  std::vector<double> pr{params_.thickness, params_.gravity.x(), params_.gravity.y(), params_.safety,
                         params_.dt, params_.skin, params_.local_damping, params_.max_overlap,
                         params_.wall_safety};
  std::vector<int64_t> pi{params_.threads, params_.parallel_min};
  f.sized_real("params_real", pr, 9);
  f.sized_ints("params_int", pi, 2);
  if (!saving) {
    params_.thickness = pr[0], params_.gravity = Vec2(pr[1], pr[2]), params_.safety = pr[3];
    params_.dt = pr[4], params_.skin = pr[5], params_.local_damping = pr[6], params_.max_overlap = pr[7];
    params_.wall_safety = pr[8];
    params_.threads = static_cast<int>(pi[0]), params_.parallel_min = static_cast<int>(pi[1]);
  }
  std::vector<double> pg{params_.guard, guard_valid_ ? 1.0 : 0.0};
  f.optional_real("params_guard", pg, 2, 0.0);  // before 0.6.0: no guard
  std::vector<double> pd{params_.drag};
  f.optional_real("params_drag", pd, 1, 0.0);   // before 0.11.0: no drag
  if (!saving) {
    params_.guard = pg[0], guard_valid_ = pg[1] != 0;
    params_.drag = pd[0];
    params_.check();
  }
  std::vector<double> mpp, mpw;
  material_fields(mpp, mat_pp_, true), material_fields(mpw, mat_pw_, true);
  f.sized_real("material_particle", mpp, 5);
  f.sized_real("material_wall", mpw, 5);
  if (!saving) material_fields(mpp, mat_pp_, false), material_fields(mpw, mat_pw_, false);
  f.scalar("dt", dt_), f.scalar("time", time_), f.scalar("skin_used", skin_);
  f.scalar("step", step_), f.scalar("rebuilds", rebuilds_);
  f.flag("dt_valid", dt_valid_), f.flag("forces_valid", forces_valid_);
  f.flag("lists_valid", lists_valid_), f.flag("all_discs", all_discs_), f.flag("skin_valid", skin_valid_);
  f.flag("domain_set", domain_set_), f.flag("domain_user", domain_user_);
  f.vec("domain_lo", lo_), f.vec("domain_hi", hi_);

  // bodies and pebbles
  f.real("mass", mass_);
  const size_t nb = mass_.size();
  f.sized_real("pos", pos_, 3 * nb), f.sized_real("vel", vel_, 3 * nb), f.sized_real("frc", frc_, 3 * nb);
  f.sized_real("inertia", inertia_, nb), f.sized_real("reach", reach_, nb), f.sized_real("arm", arm_, nb);
  f.sized_real("size", size_, nb);
  f.optional_real("guard_scale", stab_, nb, 1.0);
  f.sized_ints("first", first_, nb + 1);
  f.real("radius", rad_);
  const size_t np = rad_.size();
  f.sized_real("local", local_, 2 * np), f.sized_real("world", world_, 2 * np);
  f.sized_ints("owner", owner_, np);
  if (!saving) {
    if (first_.front() != 0 || first_.back() != static_cast<int32_t>(np))
      throw InputError("checkpoint: body pebble offsets do not match the pebbles");
    for (size_t b = 0; b < nb; ++b)
      if (first_[b + 1] < first_[b] || !(mass_[b] > 0) || !(inertia_[b] > 0))
        throw InputError("checkpoint: body " + std::to_string(b) + " has bad offsets, mass or inertia");
    for (size_t p = 0; p < np; ++p)
      if (owner_[p] < 0 || owner_[p] >= static_cast<int32_t>(nb) || !(rad_[p] > 0))
        throw InputError("checkpoint: pebble " + std::to_string(p) + " has a bad owner or radius");
  }

  // walls: a, b, velocity, moved, force (10 values), stiffness, friction, contacts
  std::vector<double> wr;
  std::vector<int64_t> wc;
  for (auto& w : walls_) {
    wr.insert(wr.end(), {w.a.x(), w.a.y(), w.b.x(), w.b.y(), w.velocity.x(), w.velocity.y(),
                         w.moved.x(), w.moved.y(), w.force.x(), w.force.y(), w.stiffness, w.friction});
    wc.push_back(w.contacts);
  }
  f.ints("wall_contacts", wc);
  f.sized_real("walls", wr, 12 * wc.size());
  if (!saving) {
    walls_.assign(wc.size(), Wall{});
    for (size_t i = 0; i < wc.size(); ++i) {
      const double* x = &wr[12 * i];
      Wall& w = walls_[i];
      w.a = Vec2(x[0], x[1]), w.b = Vec2(x[2], x[3]), w.velocity = Vec2(x[4], x[5]);
      w.moved = Vec2(x[6], x[7]), w.force = Vec2(x[8], x[9]), w.stiffness = x[10], w.friction = x[11];
      w.contacts = static_cast<int>(wc[i]);
      check_wall(w);
    }
  }

  // servos: direction, target, length, alpha, vmax, stress, ki, integral (9 values), active,
  // wall lists
  std::vector<double> sr;
  std::vector<int64_t> sa, sw, sf{0};
  for (auto& s : servos_) {
    sr.insert(sr.end(), {s.direction.x(), s.direction.y(), s.target, s.length, s.alpha, s.vmax, s.stress,
                         s.ki, s.integral});
    sa.push_back(s.active ? 1 : 0);
    sw.insert(sw.end(), s.walls.begin(), s.walls.end());
    sf.push_back(static_cast<int64_t>(sw.size()));
  }
  f.ints("servo_active", sa);
  f.sized_real("servos", sr, 9 * sa.size());
  f.sized_ints("servo_first", sf, sa.size() + 1);
  f.sized_ints("servo_walls", sw, static_cast<size_t>(sf.back() >= 0 ? sf.back() : 0));
  if (!saving) {
    servos_.assign(sa.size(), Servo{});
    for (size_t i = 0; i < sa.size(); ++i) {
      const double* x = &sr[9 * i];
      Servo& s = servos_[i];
      s.direction = Vec2(x[0], x[1]), s.target = x[2], s.length = x[3], s.alpha = x[4];
      s.vmax = x[5], s.stress = x[6], s.ki = x[7], s.integral = x[8], s.active = sa[i] != 0;
      if (sf[i] < 0 || sf[i + 1] < sf[i] || sf[i + 1] > static_cast<int64_t>(sw.size()))
        throw InputError("checkpoint: servo wall offsets are inconsistent");
      s.walls.assign(sw.begin() + sf[i], sw.begin() + sf[i + 1]);
      s.check(static_cast<int>(walls_.size()));
    }
  }

  // neighbour lists, their per-pair results and the contact history
  f.ints("pp_a", pp_a_);
  const size_t npp = pp_a_.size();
  f.sized_ints("pp_b", pp_b_, npp), f.sized_real("pp_shear", pp_shear_, npp);
  f.sized_real("pp_out", pp_out_, 4 * npp), f.sized_ints("pp_touch", pp_touch_, npp);
  f.ints("pw_w", pw_w_);
  const size_t npw = pw_w_.size();
  f.sized_ints("pw_p", pw_p_, npw), f.sized_real("pw_shear", pw_shear_, npw);
  f.sized_real("pw_out", pw_out_, 4 * npw), f.sized_ints("pw_touch", pw_touch_, npw);
  f.real("ref_pos", ref_pos_);
  std::vector<double> wref;
  for (auto& v : wall_ref_) wref.insert(wref.end(), {v.x(), v.y()});
  f.real("wall_ref", wref);
  if (!saving) {
    for (size_t k = 0; k < npp; ++k)
      if (pp_a_[k] < 0 || pp_b_[k] < 0 || pp_a_[k] >= static_cast<int32_t>(np) ||
          pp_b_[k] >= static_cast<int32_t>(np))
        throw InputError("checkpoint: pebble pair list refers to missing pebbles");
    for (size_t k = 0; k < npw; ++k)
      if (pw_w_[k] < 0 || pw_w_[k] >= static_cast<int32_t>(walls_.size()) || pw_p_[k] < 0 ||
          pw_p_[k] >= static_cast<int32_t>(np))
        throw InputError("checkpoint: pebble-wall list refers to missing pebbles or walls");
    if (lists_valid_ && (ref_pos_.size() != 3 * nb || wref.size() != 2 * walls_.size()))
      throw InputError("checkpoint: neighbour-list reference poses do not match the scene");
    wall_ref_.clear();
    for (size_t i = 0; i + 1 < wref.size(); i += 2) wall_ref_.emplace_back(wref[i], wref[i + 1]);
  }

  // recorder
  f.scalar("record_every", rec_.every);
  f.ints("record_step", rec_.step);
  const size_t nr = rec_.step.size();
  f.sized_real("record_time", rec_.time, nr), f.sized_real("record_kinetic", rec_.kinetic, nr);
  f.sized_real("record_unbalanced", rec_.unbalanced, nr);
  f.sized_real("record_coordination", rec_.coordination, nr);
  f.real("record_wall", rec_.wall), f.real("record_wall_mean", rec_.wall_mean);
  f.real("record_servo_stress", rec_.servo_stress);
  f.real("record_acc", rec_.acc), f.scalar("record_acc_n", rec_.acc_n);
  // the split plane and what it records (0.10.0; absent before: off)
  std::vector<double> split{split_y_};
  f.optional_real("split_y", split, 1, std::numeric_limits<double>::quiet_NaN());
  f.optional_any("record_wall_above_mean", rec_.wall_above_mean);
  f.optional_any("record_above_mass", rec_.above_mass);
  f.optional_any("record_acc_above", rec_.acc_above);
  // the measurement band (0.12.0; absent before: off)
  std::vector<double> band(band_.begin(), band_.end());
  f.optional_real("band", band, 4, std::numeric_limits<double>::quiet_NaN());
  f.optional_any("record_band_mean", rec_.band_mean);
  f.optional_any("record_acc_band", rec_.acc_band);
  if (!saving) {
    if (band.size() != 4) throw InputError("checkpoint: band must be four values");
    if (std::isnan(band[0])) band_ = {band[0], 0, 0, 0};
    else if (!(std::isfinite(band[1]) && std::isfinite(band[2]) && std::isfinite(band[3]) && band[1] > band[0] && band[3] > band[2]))
      throw InputError("checkpoint: the measurement band is not a rectangle");
    else band_ = {band[0], band[1], band[2], band[3]};
    if (rec_.band_mean.size() % 4 != 0 || rec_.band_mean.size() / 4 > nr ||
        (!rec_.acc_band.empty() && rec_.acc_band.size() != 5))
      throw InputError("checkpoint: the measurement band's records do not match");
  }
  if (!saving) {
    if (split.size() != 1 || std::isinf(split[0])) throw InputError("checkpoint: split_y must be one value");
    split_y_ = split[0];
    const size_t nw = walls_.size();
    if (rec_.above_mass.size() > nr || rec_.wall_above_mean.size() != 2 * nw * rec_.above_mass.size() ||
        (!rec_.acc_above.empty() && rec_.acc_above.size() != 2 * nw))
      throw InputError("checkpoint: the split plane's records do not match the scene");
  }
}

State World::state() const {
  State s;
  Saver sv{s};
  const_cast<World*>(this)->visit_state(sv);
  s["format_version"].integer = {kStateVersion};
  return s;
}

void World::set_state(const State& s) {
  check_no_views("load a state");
  auto it = s.find("format_version");
  if (it == s.end() || it->second.integer.size() != 1)
    throw InputError("checkpoint: no format_version field");
  if (it->second.integer[0] != kStateVersion)
    throw InputError("checkpoint: state format version " + std::to_string(it->second.integer[0]) +
                     " is not the supported version " + std::to_string(kStateVersion));
  World w(params_);  // load into a fresh world, so that a bad checkpoint leaves this one intact
  Loader ld{s};
  w.visit_state(ld);
  w.rebuild_incidence();
  const int views = live_views_;
  *this = std::move(w);
  live_views_ = views;
}

}  // namespace clumpcore::dem
