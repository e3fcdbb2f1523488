// The DEM world: rigid 2D clumps of pebbles, line walls, servos, linear contacts.
//
// A step is a short list of stages over flat arrays (velocity Verlet):
//   kick + drift → pebble positions → neighbour lists (when the skin is used up) →
//   contact forces → body forces → kick → servo → checks and recorders.
// Forces are summed per body in a fixed order, so results are bit-identical for any number of
// threads. Units are SI; bodies have an out-of-plane thickness t (mass = rho·A·t).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <optional>
#include <vector>

#include "clumpcore/dem/contact.hpp"
#include "clumpcore/dem/grid.hpp"
#include "clumpcore/dem/servo.hpp"
#include "clumpcore/dem/wall.hpp"
#include "clumpcore/geometry.hpp"

namespace clumpcore::dem {

/// A run that went wrong (non-finite state, deep overlap, body out of the domain).
class SimulationError : public ComputeError {
 public:
  SimulationError(const std::string& what, int body, long long step)
      : ComputeError(what), body(body), step(step) {}
  int body;
  long long step;
};

struct Params {
  double thickness = 1e-3;       // out-of-plane thickness t (m)
  Vec2 gravity{0.0, -9.81};      // m/s²
  double safety = 0.25;          // dt = safety · critical step (when dt is 0)
  double wall_safety = 0;        // ... of the wall modes (0: safety). A wall contact is stiffer
                                 // than the pebble contacts beside it, so it needs less margin
  double dt = 0;                 // fixed step (s); 0: automatic
  double skin = 0;               // neighbour-list skin (m); 0: 0.15 · median pebble radius
  double local_damping = 0;      // Cundall's local damping coefficient, 0 ≤ a < 1
  double drag = 0;               // viscous background drag (1/s): force -drag·m·v on every body, so
                                 // the terminal speed under gravity g is |g| / drag (0: off)
  double max_overlap = 0.5;      // blow-up when an overlap exceeds this fraction of the smaller
                                 // body's equal-area radius (a disc: its radius)
  double guard = 0.8;            // stability guard: a body whose contacts (with their directions
                                 // and lever arms) give a mode faster than guard · its stable
                                 // step gets its inertia scaled until stable (0: off)
  int threads = 0;               // OpenMP threads; 0: all
  int parallel_min = 8192;       // a step whose work (pebbles + listed pairs) is below this runs on
                                 // one thread (same results)
  void check() const;
};

struct Energy {
  double kinetic = 0;            // translational + rotational
  double potential = 0;          // gravity, -m g·x
  double elastic = 0;            // contact springs
  double total() const { return kinetic + potential + elastic; }
};

/// Samples taken every `every` steps by step(); walls: fx, fy, moved x, moved y per wall (the
/// force of the sampled step); wall_mean: fx, fy per wall averaged over the steps since the
/// previous sample (what a load cell with that sampling interval reads).
struct Record {
  int every = 0;
  std::vector<long long> step;
  std::vector<double> time, kinetic, unbalanced, coordination, wall, wall_mean, servo_stress;
  std::vector<double> acc;   // running sums of the wall forces since the last sample
  long long acc_n = 0;
  // with a split plane (World::set_split): per sample the interval mean of each wall's force
  // from bodies above it (walls × 2) and the mass of those bodies at the sample; its running sums
  std::vector<double> wall_above_mean, above_mass, acc_above;
  // with a measurement band (World::set_band): per sample the interval mean of its stress (4);
  // its running sum and the number of evaluations in it (5)
  std::vector<double> band_mean, acc_band;
  void clear();
};

/// One named field of a World's state: floating values in `real`, integers in `integer`.
struct StateField {
  std::vector<double> real;
  std::vector<int64_t> integer;
};
using State = std::map<std::string, StateField>;

class World {
 public:
  explicit World(const Params& p = {});

  // ---- scene -------------------------------------------------------------------------------
  /// A rigid clump of circles given in its own frame (m). Mass, centre of mass and polar
  /// inertia come from the exact union of the circles times density·t; the body is placed with
  /// its centre of mass at `pos`, rotated by `theta`. Returns the body index.
  int add_clump(const std::vector<Circle>& circles, Vec2 pos, double theta, double density);
  int add_disc(Vec2 pos, double radius, double density);
  int add_wall(Vec2 a, Vec2 b, Vec2 velocity = {0, 0});
  int add_servo(const Servo& s);
  /// Bodies past this box stop the run; unset, it is the scene's box grown by its size each side
  /// (recomputed, only ever growing, when bodies or walls are added).
  void set_domain(Vec2 lo, Vec2 hi);

  void set_material(bool wall_pair, const Material& m);
  /// One wall's friction coefficient (< 0: the particle-wall material's), e.g. smooth side
  /// walls beside a rough floor.
  void set_wall_friction(int wall, double friction);
  /// A horizontal split plane at height y: each wall's force is also summed over the bodies
  /// whose centre of mass lies above it (Wall::force_above; recorded as wall_above_mean with the
  /// mass above, above_mass), so that what crosses the plane can be told from what the walls carry.
  /// NaN: off (the default; nothing is summed).
  void set_split(double y);
  double split() const { return split_y_; }
  /// A measurement rectangle [x0, x1] × [y0, y1] (m) whose Love–Weber stress is recorded: the
  /// mean of band_stress() over the record interval, sampled every max(1, record_every / 16)
  /// steps (Record::band_mean, 4 per sample). x0 NaN: off (the default).
  void set_band(double x0, double x1, double y0, double y1);
  std::array<double, 4> band() const { return band_; }
  /// The Love–Weber stress (Pa, tension positive; sxx, sxy, syx, syy with the first index the
  /// force's) of the rectangle: each contact force times the part of its lever arm (body centre
  /// to contact point) inside the rectangle, summed over both bodies of a pair and the body of a
  /// wall contact, over the rectangle's area × thickness. For a rectangle holding whole bodies at
  /// rest it is the stress the walls apply; for a band it is the mean traction of its planes.
  std::array<double, 4> band_stress(double x0, double x1, double y0, double y1) const;
  /// One wall's velocity from now on (finite).
  void set_wall_velocity(int wall, Vec2 velocity);
  /// A servo's target stress (>= 0), whether it acts, and its speed limit (> 0); unset fields
  /// stay as they are.
  void set_servo(int servo, std::optional<double> target, std::optional<bool> active,
                 std::optional<double> vmax);
  /// Whether any particle-wall contact can carry shear (the material's or a wall's friction).
  bool wall_friction_used() const;
  const Material& material(bool wall_pair) const { return wall_pair ? mat_pw_ : mat_pp_; }
  Params& params() { return params_; }
  const Params& params() const { return params_; }
  void touch() { dt_valid_ = skin_valid_ = guard_valid_ = false; }  // call after editing params() or masses

  // ---- running -----------------------------------------------------------------------------
  void step(long long n);
  /// The step in use (automatic: safety · critical_step()).
  double dt();
  /// Largest stable step for a single contact of the stiffest, lightest body (with damping).
  double critical_step();
  /// The same for the pebble-pebble modes alone and the pebble-wall modes alone (inf if none).
  double critical_step_particles();
  double critical_step_walls();
  long long steps_done() const { return step_; }
  double time() const { return time_; }
  Energy energy() const;
  double kinetic_energy() const;
  double unbalanced_ratio() const;
  /// per body: the inertia factor the stability guard applies (1: none)
  const std::vector<double>& guard_scale() const { return stab_; }
  double coordination() const;
  int contacts() const;
  int neighbour_pairs() const { return static_cast<int>(pp_a_.size()); }
  long long rebuilds() const { return rebuilds_; }
  double skin_used() const { return skin_valid_ ? skin_ : 0.0; }  // the neighbour-list skin in use (0: not yet chosen)
  /// Hash of positions, velocities and contact history (bit-level).
  uint64_t state_hash() const;
  Record& record() { return rec_; }

  /// The whole state (scene, parameters, materials, walls, servos, neighbour lists, contact
  /// history, step counter, recorder) as named flat arrays: a checkpoint. set_state() of it on
  /// any World gives one that continues bit-identically. Throws InputError on a field that is
  /// missing or has the wrong size.
  State state() const;
  void set_state(const State& s);
  static constexpr int kStateVersion = 2;

  // ---- read access for bindings and recorders ------------------------------------------------
  const std::vector<Wall>& walls() const { return walls_; }
  const std::vector<Servo>& servos() const { return servos_; }
  /// Pose and velocity (3 per body: x, y, theta) for in-place editing through a view: while a
  /// view is alive (acquire_view .. release_view) the world refuses to add bodies or load a
  /// state, which would move these vectors.
  std::vector<double>& poses_for_view() { return pos_; }
  std::vector<double>& velocities_for_view() { return vel_; }
  void acquire_view() { ++live_views_; }
  void release_view() { --live_views_; }
  int live_views() const { return live_views_; }

  // ---- state (flat arrays; numpy views in Python) ------------------------------------------
  int n_bodies() const { return static_cast<int>(mass_.size()); }
  int n_pebbles() const { return static_cast<int>(rad_.size()); }
  std::vector<double> pos_, vel_, frc_;          // 3 per body: x, y, theta
  std::vector<double> mass_, inertia_, reach_;   // per body; reach: bounding radius
  std::vector<double> stab_;                     // per body: inertia factor of the stability guard
  std::vector<double> size_;                     // per body: equal-area radius (blow-up scale)
  std::vector<double> arm_;                      // per body: farthest pebble centre from the COM
  std::vector<int32_t> first_;                   // pebbles of body b: first_[b] .. first_[b+1]
  std::vector<double> local_, world_, rad_;      // per pebble (local/world: 2 each)
  std::vector<int32_t> owner_;
  std::vector<Wall> walls_;
  std::vector<Servo> servos_;
  /// Writable views of pos_/vel_ held by the bindings; bodies cannot be added (the vectors
  /// would move) while it is > 0. Not part of the state; a moved-into world keeps its own.
  int live_views_ = 0;

 private:
  void check_no_views(const char* what) const;
  void prepare();
  void kick(double h);
  void drift(double h);
  void update_pebbles();
  bool lists_stale() const;
  void rebuild_lists();
  void contact_forces(double h);
  void body_forces();
  void servo_control();
  void check_state();
  void take_sample();
  int nthreads() const;
  [[noreturn]] void fail_overlap(int pair, bool wall) const;
  void rebuild_incidence();
  double critical_modes(bool particles, bool walls);
  void update_guard();
  template <class F>
  void visit_state(F& f);

  Params params_;
  Material mat_pp_, mat_pw_;
  double dt_ = 0;
  bool dt_valid_ = false, forces_valid_ = false, lists_valid_ = false, all_discs_ = true;
  mutable bool initial_eval_ = false;  // inside the force evaluation of a state as placed
  bool skin_valid_ = false;
  bool par_ = false;             // this step's loops run on nthreads() (update_parallel)
  void update_parallel();
  bool guard_valid_ = false;
  long long step_ = 0, rebuilds_ = 0;
  double time_ = 0;
  bool domain_set_ = false, domain_user_ = false;
  Vec2 lo_{0, 0}, hi_{0, 0};
  double skin_ = 0;
  double split_y_ = std::numeric_limits<double>::quiet_NaN();  // split plane (NaN: off)
  std::array<double, 4> band_{std::numeric_limits<double>::quiet_NaN(), 0, 0, 0};  // x0 NaN: off
  CellGrid grid_;

  // pebble–pebble neighbour list (a < b, sorted) and its per-pair results
  std::vector<int32_t> pp_a_, pp_b_;
  std::vector<double> pp_shear_, pp_out_;   // out: fx, fy (on b), torque on a, torque on b
  std::vector<uint8_t> pp_touch_;           // 1 while the pebbles overlap
  // pebble–wall list (sorted by wall, pebble)
  std::vector<int32_t> pw_w_, pw_p_;
  std::vector<double> pw_shear_, pw_out_;   // out: fx, fy (on pebble), torque on body, kn
  std::vector<uint8_t> pw_touch_;
  // per-body incidence (pair index · 2 + side), in pair order
  std::vector<int32_t> inc_first_, inc_;
  std::vector<int32_t> winc_first_, winc_;
  std::vector<double> ref_pos_;             // body poses at the last rebuild
  std::vector<Vec2> wall_ref_;
  Record rec_;
};

}  // namespace clumpcore::dem
