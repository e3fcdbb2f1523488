// clumpcore._core: the DEM world, its parameters, materials, walls and servos.
#include <chrono>
#include <pybind11/stl.h>

#include "clumpcore/dem/world.hpp"
#include "convert.hpp"

namespace clumpcore::py {

namespace {

using dem::World;

// A writable numpy view of a flat state vector (rows × cols). Its base is a capsule that keeps
// the Python world alive and counts itself as a live view of the World, so the world refuses to
// reallocate the vector (add bodies, load a state) while any such view exists: a view never
// points at freed memory.
struct ViewGuard {
  PyObject* owner;
  World* world;
};

template <class T>
pyb::array_t<T> view(std::vector<T>& v, pyb::ssize_t cols, pyb::handle owner) {
  World& w = owner.cast<World&>();
  auto* g = new ViewGuard{owner.ptr(), &w};
  Py_INCREF(owner.ptr());
  w.acquire_view();
  pyb::capsule base(g, [](void* p) {
    auto* g = static_cast<ViewGuard*>(p);
    g->world->release_view();
    Py_DECREF(g->owner);
    delete g;
  });
  const pyb::ssize_t rows = cols > 0 ? static_cast<pyb::ssize_t>(v.size()) / cols : 0;
  if (cols == 1) return pyb::array_t<T>({rows}, {pyb::ssize_t(sizeof(T))}, v.data(), base);
  return pyb::array_t<T>({rows, cols}, {pyb::ssize_t(sizeof(T)) * cols, pyb::ssize_t(sizeof(T))},
                         v.data(), base);
}

// A read-only copy (rows × cols): state the bindings must not let Python change behind the
// world's back (masses, radii, owners, pebble frames, forces).
template <class T>
pyb::array_t<T> frozen(const std::vector<T>& v, pyb::ssize_t cols) {
  const pyb::ssize_t rows = cols > 0 ? static_cast<pyb::ssize_t>(v.size()) / cols : 0;
  pyb::array_t<T> a = cols == 1 ? pyb::array_t<T>(rows) : pyb::array_t<T>({rows, cols});
  std::copy(v.begin(), v.begin() + rows * cols, a.mutable_data());
  a.attr("flags").attr("writeable") = false;
  return a;
}

template <class T>
pyb::array_t<T> copy(const std::vector<T>& v) {
  pyb::array_t<T> a(static_cast<pyb::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

Vec2 vec(const std::pair<double, double>& p) { return Vec2(p.first, p.second); }
std::pair<double, double> pair(const Vec2& v) { return {v.x(), v.y()}; }

bool wall_kind(const std::string& kind) {
  if (kind == "particle") return false;
  if (kind == "wall") return true;
  throw InputError("material kind must be 'particle' (particle-particle) or 'wall' (particle-wall), got '" + kind + "'");
}

using WorldClass = pyb::class_<World>;

// the engine's parameters (step, skin, damping, guard, threads)
void bind_params(pyb::module_& m) {
  pyb::class_<dem::Params>(m, "DemParams")
      .def(pyb::init<>())
      .def_readwrite("thickness", &dem::Params::thickness)
      .def_property(
          "gravity", [](const dem::Params& p) { return pair(p.gravity); },
          [](dem::Params& p, std::pair<double, double> g) { p.gravity = vec(g); })
      .def_readwrite("safety", &dem::Params::safety)
      .def_readwrite("wall_safety", &dem::Params::wall_safety)
      .def_readwrite("dt", &dem::Params::dt)
      .def_readwrite("skin", &dem::Params::skin)
      .def_readwrite("local_damping", &dem::Params::local_damping)
      .def_readwrite("drag", &dem::Params::drag)
      .def_readwrite("max_overlap", &dem::Params::max_overlap)
      .def_readwrite("guard", &dem::Params::guard)
      .def_readwrite("threads", &dem::Params::threads)
      .def_readwrite("parallel_min", &dem::Params::parallel_min)
      .def("check", &dem::Params::check);
}

// a contact material (particle-particle or particle-wall)
void bind_material(pyb::module_& m) {
  pyb::class_<dem::Material>(m, "Material")
      .def(pyb::init<>())
      .def_readwrite("modulus", &dem::Material::modulus)
      .def_readwrite("kappa", &dem::Material::kappa)
      .def_readwrite("friction", &dem::Material::friction)
      .def_readwrite("beta_n", &dem::Material::beta_n)
      .def_readwrite("beta_s", &dem::Material::beta_s)
      .def("__repr__", [](const dem::Material& x) {
        return "Material(modulus=" + std::to_string(x.modulus) + ", kappa=" + std::to_string(x.kappa) +
               ", friction=" + std::to_string(x.friction) + ", beta_n=" + std::to_string(x.beta_n) +
               ", beta_s=" + std::to_string(x.beta_s) + ")";
      });
}

// bodies, walls, servos, materials and the parameters of a World
void bind_world_scene(WorldClass& c) {
  c
    .def(pyb::init<const dem::Params&>(), pyb::arg_v("params", dem::Params{}, "DemParams()"))
    .def_property(
        "params", [](const World& w) { return w.params(); },
        [](World& w, const dem::Params& p) {
          p.check();
          // the thread settings change no result: a change of them alone keeps the cached
          // step, skin and guard (so that a resumed run on other threads stays bit-identical)
          const dem::Params& o = w.params();
          const bool threads_only = p.thickness == o.thickness && p.gravity == o.gravity &&
                                    p.safety == o.safety && p.wall_safety == o.wall_safety && p.dt == o.dt &&
                                    p.skin == o.skin && p.local_damping == o.local_damping && p.drag == o.drag &&
                                    p.max_overlap == o.max_overlap && p.guard == o.guard;
          w.params() = p;
          if (!threads_only) w.touch();
        })
    .def("add_disc",
         [](World& w, double x, double y, double r, double density) { return w.add_disc({x, y}, r, density); },
         pyb::arg("x"), pyb::arg("y"), pyb::arg("radius"), pyb::arg("density"))
    .def("add_clump",
         [](World& w, const Array& circles, double x, double y, double theta, double density) {
           return w.add_clump(to_circles(circles), {x, y}, theta, density);
         },
         pyb::arg("circles"), pyb::arg("x"), pyb::arg("y"), pyb::arg("theta"), pyb::arg("density"))
    .def("add_wall",
         [](World& w, std::pair<double, double> a, std::pair<double, double> b,
            std::pair<double, double> v) { return w.add_wall(vec(a), vec(b), vec(v)); },
         pyb::arg("a"), pyb::arg("b"), pyb::arg("velocity") = std::pair<double, double>{0, 0})
    .def("add_servo",
         [](World& w, std::vector<int> walls, std::pair<double, double> direction, double target,
            double length, double alpha, double vmax, double ki) {
           dem::Servo s;
           s.walls = std::move(walls), s.direction = vec(direction), s.target = target;
           s.length = length, s.alpha = alpha, s.vmax = vmax, s.ki = ki;
           return w.add_servo(s);
         },
         pyb::arg("walls"), pyb::arg("direction"), pyb::arg("target"), pyb::arg("length"),
         pyb::arg("alpha") = 0.5, pyb::arg("vmax") = 0.1, pyb::arg("ki") = 0.0)
    .def("set_servo",
         &World::set_servo,
         pyb::arg("index"), pyb::arg("target") = pyb::none(), pyb::arg("active") = pyb::none(),
         pyb::arg("vmax") = pyb::none())
    .def("servo_stress", [](const World& w) {
      std::vector<double> s;
      for (const auto& x : w.servos()) s.push_back(x.stress);
      return s;
    })
    .def("set_domain",
         [](World& w, std::pair<double, double> lo, std::pair<double, double> hi) { w.set_domain(vec(lo), vec(hi)); },
         pyb::arg("lo"), pyb::arg("hi"))
    .def("set_material", [](World& w, const std::string& kind, const dem::Material& m) { w.set_material(wall_kind(kind), m); },
         pyb::arg("kind"), pyb::arg("material"))
    .def("material", [](const World& w, const std::string& kind) { return w.material(wall_kind(kind)); },
         pyb::arg("kind"));
}

// stepping and what a step measures
void bind_world_running(WorldClass& c) {
  c
    .def("step",
         [](World& w, long long n) {
           if (n < 0) throw InputError("step: n must be >= 0");
           // in chunks of about 0.2 s, so that Ctrl-C (a pending Python signal) stops a long
           // call between two steps; the chunking does not change the result
           long long done = 0, chunk = 1;
           if (n == 0) {  // step(0) prepares: pebble positions and forces of the state as it is
             pyb::gil_scoped_release nogil;
             w.step(0);
           }
           while (done < n) {
             const long long k = std::min(chunk, n - done);
             const auto t0 = std::chrono::steady_clock::now();
             {
               pyb::gil_scoped_release nogil;
               w.step(k);
             }
             done += k;
             const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
             chunk = std::clamp<long long>(s > 0 ? static_cast<long long>(k * 0.2 / s) : 2 * k, 1, 1 << 20);
             if (done < n && PyErr_CheckSignals() != 0) throw pyb::error_already_set();
           }
         },
         pyb::arg("n"), "Run n steps in C++ (the GIL is released; Ctrl-C stops it between steps).")
    .def_property_readonly("dt", [](World& w) { return w.dt(); })
    .def("critical_step", &World::critical_step)
    .def("critical_step_particles", &World::critical_step_particles)
    .def("critical_step_walls", &World::critical_step_walls)
    .def_property_readonly("time", &World::time)
    .def_property_readonly("steps_done", &World::steps_done)
    .def("energy", [](const World& w) {
      const dem::Energy e = w.energy();
      pyb::dict d;
      d["kinetic"] = e.kinetic, d["potential"] = e.potential, d["elastic"] = e.elastic, d["total"] = e.total();
      return d;
    })
    .def("kinetic_energy", &World::kinetic_energy)
    .def("unbalanced_ratio", &World::unbalanced_ratio)
    .def("coordination", &World::coordination)
    .def("contacts", &World::contacts)
    .def_property_readonly("neighbour_pairs", &World::neighbour_pairs)
    .def_property_readonly("rebuilds", &World::rebuilds)
    .def_property_readonly("skin_used", &World::skin_used,
                           "neighbour-list skin in use (m; chosen at the first step, 0 before)")
    .def("state_hash", &World::state_hash);
}

// per-body, per-pebble and per-wall arrays (writable views of pose and velocity)
void bind_world_arrays(WorldClass& c) {
  c
    .def_property_readonly("n_bodies", &World::n_bodies)
    .def_property_readonly("n_pebbles", &World::n_pebbles)
    .def_property_readonly("n_walls", [](const World& w) { return static_cast<int>(w.walls().size()); })
    // writable numpy views of the pose and velocity (the world refuses to add bodies while
    // one is alive); read-only copies of everything else
    .def_property_readonly("positions", [](pyb::object self) { return view(self.cast<World&>().poses_for_view(), 3, self); })
    .def_property_readonly("velocities", [](pyb::object self) { return view(self.cast<World&>().velocities_for_view(), 3, self); })
    .def_property_readonly("forces", [](const World& w) { return frozen(w.frc_, 3); })
    .def_property_readonly("guard_scale", [](const World& w) { return frozen(w.guard_scale(), 1); })
    .def_property_readonly("masses", [](const World& w) { return frozen(w.mass_, 1); })
    .def_property_readonly("inertias", [](const World& w) { return frozen(w.inertia_, 1); })
    .def_property_readonly("pebble_positions", [](const World& w) { return frozen(w.world_, 2); })
    .def_property_readonly("pebble_local", [](const World& w) { return frozen(w.local_, 2); })
    .def_property_readonly("pebble_radii", [](const World& w) { return frozen(w.rad_, 1); })
    .def_property_readonly("pebble_body", [](const World& w) { return frozen(w.owner_, 1); })
    .def_property_readonly("live_views", &World::live_views,
                           "numpy views of positions/velocities now alive (adding bodies needs 0)")
    .def("wall_points", [](const World& w) {
      Array a({static_cast<pyb::ssize_t>(w.walls().size()), pyb::ssize_t(4)});
      auto r = a.mutable_unchecked<2>();
      for (size_t i = 0; i < w.walls().size(); ++i)
        r(i, 0) = w.walls()[i].a.x(), r(i, 1) = w.walls()[i].a.y(), r(i, 2) = w.walls()[i].b.x(), r(i, 3) = w.walls()[i].b.y();
      return a;
    })
    .def("wall_forces", [](const World& w) {
      Array a({static_cast<pyb::ssize_t>(w.walls().size()), pyb::ssize_t(2)});
      auto r = a.mutable_unchecked<2>();
      for (size_t i = 0; i < w.walls().size(); ++i) r(i, 0) = w.walls()[i].force.x(), r(i, 1) = w.walls()[i].force.y();
      return a;
    })
    .def("wall_velocities", [](const World& w) {
      Array a({static_cast<pyb::ssize_t>(w.walls().size()), pyb::ssize_t(2)});
      auto r = a.mutable_unchecked<2>();
      for (size_t i = 0; i < w.walls().size(); ++i) r(i, 0) = w.walls()[i].velocity.x(), r(i, 1) = w.walls()[i].velocity.y();
      return a;
    })
    .def("wall_contacts", [](const World& w) {
      std::vector<std::pair<int, double>> out;
      for (const auto& x : w.walls()) out.emplace_back(x.contacts, x.stiffness);
      return out;
    }, "(contacts, summed normal stiffness) per wall, last step")
    .def("wall_moved", [](const World& w) {
      Array a({static_cast<pyb::ssize_t>(w.walls().size()), pyb::ssize_t(2)});
      auto r = a.mutable_unchecked<2>();
      for (size_t i = 0; i < w.walls().size(); ++i) r(i, 0) = w.walls()[i].moved.x(), r(i, 1) = w.walls()[i].moved.y();
      return a;
    })
    .def("set_split", &World::set_split, pyb::arg("y"),
         "A horizontal split plane at height y (m; NaN: off): wall forces are also summed over the bodies "
         "above it (wall_forces_above, record()['wall_above_mean'] with 'above_mass').")
    .def_property_readonly("split", &World::split)
    .def("set_band", &World::set_band, pyb::arg("x0"), pyb::arg("x1"), pyb::arg("y0"), pyb::arg("y1"),
         "A measurement rectangle (m; x0 NaN: off) whose Love-Weber stress is recorded as interval means "
         "(record()['band_mean']: sxx, sxy, syx, syy in Pa, tension positive; the first index the force's).")
    .def_property_readonly("band", &World::band)
    .def("band_stress", &World::band_stress, pyb::arg("x0"), pyb::arg("x1"), pyb::arg("y0"), pyb::arg("y1"),
         "The Love-Weber stress (Pa, tension positive: sxx, sxy, syx, syy, the first index the force's) of "
         "a rectangle now: each contact force times the part of its lever arm (body centre to contact "
         "point) inside it, over its area x thickness.")
    .def("wall_forces_above", [](const World& w) {
      Array a({static_cast<pyb::ssize_t>(w.walls().size()), pyb::ssize_t(2)});
      auto r = a.mutable_unchecked<2>();
      for (size_t i = 0; i < w.walls().size(); ++i) r(i, 0) = w.walls()[i].force_above.x(), r(i, 1) = w.walls()[i].force_above.y();
      return a;
    })
    .def("set_wall_friction", &World::set_wall_friction, pyb::arg("index"), pyb::arg("friction"),
         "One wall's friction coefficient (< 0: the particle-wall material's).")
    .def("set_wall_velocity",
         [](World& w, int i, std::pair<double, double> v) { w.set_wall_velocity(i, vec(v)); },
         pyb::arg("index"), pyb::arg("velocity"));
}

// the recorder and the whole state (checkpoints)
void bind_world_state(WorldClass& c) {
  c
    .def_property(
        "record_every", [](World& w) { return w.record().every; },
        [](World& w, int k) {
          if (k < 0) throw InputError("record_every must be >= 0 (0: off)");
          w.record().every = k;
        })
    .def("record", [](World& w) {
      const dem::Record& r = w.record();
      pyb::dict d;
      d["step"] = copy(r.step), d["time"] = copy(r.time), d["kinetic"] = copy(r.kinetic);
      d["unbalanced"] = copy(r.unbalanced), d["coordination"] = copy(r.coordination);
      const pyb::ssize_t n = static_cast<pyb::ssize_t>(r.step.size());
      const pyb::ssize_t nw = n > 0 ? static_cast<pyb::ssize_t>(r.wall.size()) / (4 * n) : 0;
      d["wall"] = copy(r.wall).reshape({n, nw, pyb::ssize_t(4)});
      const pyb::ssize_t ns = n > 0 ? static_cast<pyb::ssize_t>(r.servo_stress.size()) / n : 0;
      d["servo_stress"] = copy(r.servo_stress).reshape({n, ns});
      d["wall_mean"] = copy(r.wall_mean).reshape({n, nw, pyb::ssize_t(2)});
      // the split plane's records: one per sample taken while it was set
      const pyb::ssize_t na = static_cast<pyb::ssize_t>(r.above_mass.size());
      d["wall_above_mean"] = copy(r.wall_above_mean).reshape({na, nw, pyb::ssize_t(2)});
      d["above_mass"] = copy(r.above_mass);
      const pyb::ssize_t nb = static_cast<pyb::ssize_t>(r.band_mean.size()) / 4;
      d["band_mean"] = copy(r.band_mean).reshape({nb, pyb::ssize_t(4)});
      return d;
    })
    .def("get_state", [](const World& w) {
      pyb::dict d;
      for (const auto& [name, f] : w.state()) {
        if (!f.integer.empty()) d[pyb::str(name)] = copy(f.integer);
        else d[pyb::str(name)] = copy(f.real);
      }
      return d;
    }, "The whole state as a dict of 1-D arrays (float64 or int64): a checkpoint.")
    .def("set_state", [](World& w, const pyb::dict& d) {
      dem::State s;
      for (auto item : d) {
        const std::string name = pyb::str(item.first);
        pyb::array a = pyb::array::ensure(item.second);
        if (!a) throw InputError("checkpoint: field '" + name + "' is not an array");
        auto& f = s[name];
        if (a.dtype().kind() == 'f') {
          auto v = a.cast<pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>>();
          f.real.assign(v.data(), v.data() + v.size());
        } else if (a.dtype().kind() == 'i' || a.dtype().kind() == 'u' || a.dtype().kind() == 'b') {
          auto v = a.cast<pyb::array_t<int64_t, pyb::array::c_style | pyb::array::forcecast>>();
          f.integer.assign(v.data(), v.data() + v.size());
        } else {
          throw InputError("checkpoint: field '" + name + "' has a non-numeric type");
        }
      }
      w.set_state(s);
    }, pyb::arg("state"), "Restore a state from get_state() (checked field by field).")
    .def("clear_record", [](World& w) { w.record().clear(); });
}

}  // namespace

void export_dem(pyb::module_& m) {
  // a SimulationError carries the body and the step
  static pyb::handle sim_error =
      pyb::exception<dem::SimulationError>(m, "SimulationError", PyExc_RuntimeError).release();
  pyb::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const dem::SimulationError& e) {
      pyb::object err = pyb::reinterpret_borrow<pyb::object>(sim_error)(e.what());
      err.attr("body") = e.body;
      err.attr("step") = e.step;
      PyErr_SetObject(sim_error.ptr(), err.ptr());
    }
  });

  bind_params(m);
  bind_material(m);

  WorldClass world(m, "World", pyb::dynamic_attr());
  bind_world_scene(world);
  bind_world_running(world);
  bind_world_arrays(world);
  bind_world_state(world);
}

}  // namespace clumpcore::py
