"""The stages of a direct shear test: place and rain, consolidate under the servo cap, shear;
and the analysis of the recorded samples into curves and a result."""
from __future__ import annotations

import logging
import math
import os
import time

import numpy as np
from tqdm.auto import tqdm

from .. import dem
from ..plots import plot_shear_box
from .analysis import peak, strength
from .apparatus import add_cap, build_box, escaped, measurement_band, porosity
from .config import GRAVITY, ShearResult, shear_velocity

__all__ = ["Stages"]
log = logging.getLogger("clumpcore.shear")


def _fastest(world) -> float:
    """The largest body speed (m/s; 0 for an empty world)."""
    v = world.velocities
    return float(np.max(np.hypot(v[:, 0], v[:, 1]))) if len(v) else 0.0


class Stages:
    """The stages and the analysis of ``DirectShear`` (a mixin: the state lives in DirectShear)."""

    def prepare(self) -> None:
        """Place the clumps above one another in the box (random orientation, seeded), rain
        them under ``rain_gravity`` × g until they rest (checkpoints every
        ``prep_checkpoint_steps`` while raining)."""
        t0, c0 = time.perf_counter(), time.process_time()
        self.build_world()
        self.info.update(wall_s_prepare=time.perf_counter() - t0, cpu_s_prepare=time.process_time() - c0)
        self.start_rain()
        self._rain()

    def start_rain(self) -> None:
        """Switch the placed world to raining: rain_gravity x g, rain_damping, rain_skin."""
        p = self.world.params
        p.gravity, p.local_damping = (0.0, -GRAVITY * self.cfg.rain_gravity), self.cfg.rain_damping
        if self.cfg.deposit_speed is not None:
            # a viscous background: terminal speed deposit_speed under the raining gravity
            p.drag = GRAVITY * self.cfg.rain_gravity / self.cfg.deposit_speed
        # falling bodies use a short skin up in a few steps: a longer one rebuilds the lists
        # less often for a few more listed pairs (bench/bench_rain.py); _rain adapts it
        self.info.update(taken_rain=0, rain_peak_ke=0.0, rain_low_checks=0, skin_auto=float(self.world.skin_used))
        p.skin = self.cfg.rain_skin * self.info["skin_auto"]
        self.world.params = p
        self.stage = "raining"

    def _adapt_rain_skin(self) -> None:
        """The skin for the fastest body to need about 10 steps to use up half of it, between the
        engine's own and rain_skin times it: long while bodies fall fast, the engine's once the
        pile settles (a long skin then only lists more pairs). Changed only by more than 25 %."""
        w, auto = self.world, self.info.get("skin_auto")
        if not auto:     # a checkpoint of a test that started raining before the skin adapted
            if not w.params.skin > 0:
                return
            auto = self.info["skin_auto"] = w.params.skin / self.cfg.rain_skin
        vmax = _fastest(w)
        want = min(max(2 * 10 * vmax * float(w.dt), auto), self.cfg.rain_skin * auto)
        p = w.params
        have = p.skin if p.skin > 0 else auto
        if abs(want - have) > 0.25 * have:
            p.skin = want
            w.params = p

    def build_world(self) -> dem.World:
        """The world of the placed specimen in the box, before raining (``self.world``)."""
        c = self.cfg
        L, H = c.box
        spec = self.spec
        w = dem.World(thickness=c.thickness_mm * 1e-3, safety=c.safety, wall_safety=c.wall_safety,
                      threads=c.threads, density=c.density, guard=c.guard)
        mu = c.mu_consolidate if c.rain_friction is None else c.rain_friction
        w.set_material("particle", modulus=c.modulus, kappa=c.kappa, friction=mu, beta_n=c.beta, beta_s=c.beta)
        w.set_material("wall", modulus=c.wall_modulus, kappa=c.kappa, friction=mu, beta_n=c.beta, beta_s=c.beta)
        # mass floor: bodies lighter than a disc of mass_floor_mm (or of mass_floor x d50) get that disc's mass
        d50 = self._d50_mm()
        area = spec.area                                  # mm², exact union per particle
        dens = np.full(spec.N, c.density)
        scaled = np.zeros(spec.N, bool)
        floor_mm = c.mass_floor * d50 if c.mass_floor is not None else c.mass_floor_mm
        if floor_mm > 0:
            a_floor = math.pi / 4 * floor_mm ** 2
            scaled = area < a_floor
            dens[scaled] = c.density * a_floor / area[scaled]
        ids = w.add_specimen(spec, L, origin=(0.0, 0.0), gap=0.05, seed=c.seed, density=dens,
                             order="random")
        d_max = float(2 * math.sqrt(float(area.max()) / math.pi))     # the largest grain (mm)
        order = np.argsort(ids)
        self.areas = (area * 1e-6)[order]                 # m² per body, in body order
        w.step(0)      # pebble positions of the placed bodies
        top_pebble = float(np.max(w.pebble_positions[:, 1] + w.pebble_radii))
        top = max(top_pebble * 1.05, H) + 2 * d50 * 1e-3
        plate = 1.5 * c.shear_fraction * L + 2 * d50 * 1e-3
        self.box = build_box(w, L, H, top, plate)
        w.set_domain((-plate - L, -L), (2 * L + plate, top + L))
        self.world = w
        self.info.update(N=int(spec.N), pebbles=int(w.n_pebbles), d50_mm=d50,
                         mass_floor_bodies=int(scaled.sum()), mass_floor_mm=float(floor_mm),
                         largest_grain_mm=d_max, box_height_grains=float(H * 1e3 / d_max),
                         mass_floor_area_fraction=float(area[scaled].sum() / area.sum()),
                         mass_floor_max_factor=float((dens / c.density).max()),
                         column_top_mm=top_pebble * 1e3, dt_rain=float(w.dt),
                         dropped_fines_fraction=float(spec.info.get("dropped_fines_fraction", 0.0) or 0.0),
                         # the solid volume the size counting could not place (less than one
                         # particle of the coarsest fraction): with a wide grading, a visible part
                         leftover_fraction=float(spec.info.get("leftover_fraction", 0.0) or 0.0),
                         specimen_info=spec.info)
        return w

    def _rain(self) -> None:
        """Rain (or go on raining, after a resume) until the fall's kinetic energy has come and
        gone and nothing still flies, or the energy has stayed low for rain_settle_checks checks
        (``info["rain_end"]`` says which)."""
        c, w = self.cfg, self.world
        H = c.box[1]
        # the pile's potential energy scale under the raining gravity
        scale = float(w.masses.sum()) * GRAVITY * c.rain_gravity * 0.5 * H
        v_impact = math.sqrt(2 * GRAVITY * c.rain_gravity * H)

        gentle = c.deposit_speed is not None
        t_start = self.info.setdefault("rain_t0", float(w.time))
        t_fall = math.sqrt(2 * max(self.info.get("column_top_mm", 0.0) * 1e-3, H) / (GRAVITY * c.rain_gravity))

        def landed():
            self._adapt_rain_skin()
            if gentle:
                # through the viscous background every falling body moves at about the terminal
                # speed once 1/drag has passed several times: the pile is down when none is
                # faster than 2 % of it
                vmax = _fastest(w)
                self.info["rain_peak_speed"] = max(self.info.get("rain_peak_speed", 0.0), vmax)
                if float(w.time) - t_start > 5.0 / w.params.drag and vmax < 0.02 * c.deposit_speed:
                    self.info["rain_end"] = (f"at rest: no body faster than 2 % of the terminal speed "
                                             f"{c.deposit_speed:g} m/s")
                    return True
                return False
            ke = w.kinetic_energy()
            self.info["rain_peak_ke"] = max(self.info["rain_peak_ke"], ke)
            if float(w.time) - t_start > 2 * t_fall:
                # every body has had twice the time to fall the whole column: a pile at rest is
                # at rest, however little energy its fall had (a sparse pile of a few bodies
                # never reaches the energy rule's peak)
                if _fastest(w) < 0.02 * v_impact:
                    self.info["rain_end"] = ("at rest: no body faster than 2 % of the impact speed, twice the "
                                             "column's fall time after the start")
                    return True
            if not (self.info["rain_peak_ke"] > 10 * c.rain_energy * scale and ke < c.rain_energy * scale):
                self.info["rain_low_checks"] = 0
                return False
            v = w.velocities
            speed = np.hypot(v[:, 0], v[:, 1])
            if float(np.max(speed)) < 0.02 * v_impact:
                self.info["rain_end"] = "at rest: no body faster than 2 % of the impact speed"
                return True
            # a few bodies can skate on a frictionless pile for as long as one waits: the pile
            # is down once its energy has stayed low for rain_settle_checks checks in a row (the
            # cap then comes down on the skaters)
            self.info["rain_low_checks"] = self.info.get("rain_low_checks", 0) + 1
            if self.info["rain_low_checks"] >= c.rain_settle_checks:
                fast = int(np.count_nonzero(speed >= 0.02 * v_impact))
                self.info["rain_end"] = (f"kinetic energy below {c.rain_energy:g} x M g H/2 for "
                                         f"{c.rain_settle_checks} checks; {fast} bodies still faster than "
                                         f"2 % of the impact speed (up to {float(np.max(speed)):.3g} m/s)")
                self.info["rain_fast_bodies"] = fast
                return True
            return False

        def state():
            if gentle:
                return f"fastest body {_fastest(w) / (0.02 * c.deposit_speed):.3g} x its limit"
            return (f"KE {w.kinetic_energy() / (c.rain_energy * scale):.3g} x the end level, fastest body "
                    f"{_fastest(w) / (0.02 * v_impact):.3g} x its limit")

        steps = self._until(landed, "rain", "prepare", state)
        p = w.params
        p.gravity, p.skin, p.drag = (0.0, -GRAVITY), 0.0, 0.0     # the engine's own skin from here on
        w.params = p
        self._check_escapes(0.0, self.box.top)
        self.info["steps_prepare"] = steps
        self.stage = "prepared"
        self._checkpoint("prepared")

    def consolidate(self) -> None:
        """Add the cap just above the specimen and servo it to σn with the state's friction
        until equilibrium: unbalanced ratio < eq_ratio and the cap stress (mean over each check
        interval) within eq_stress_tol of σn, for eq_window consecutive checks (checkpoints
        every ``prep_checkpoint_steps``; after a resume it goes on where it was)."""
        c, w, box = self.cfg, self.world, self.box
        sigma = c.sigma_kpa * 1e3
        if self.stage == "prepared":
            t0, c0 = time.perf_counter(), time.process_time()
            y = float(np.max(w.pebble_positions[:, 1] + w.pebble_radii)) + 0.02 * self.info["d50_mm"] * 1e-3
            add_cap(w, box, y, sigma, alpha=c.cap_alpha, vmax=max(c.cap_approach, c.cap_vmax), ki=c.cap_ki)
            p = w.params
            p.local_damping, p.guard = c.prep_damping, c.guard
            w.params = p
            if c.rain_friction is not None:
                w.set_material("particle", friction=c.mu_consolidate)
                w.set_material("wall", friction=c.mu_consolidate)
            w.record_every = c.check_steps
            self.info.update(wall_s_consolidate=time.perf_counter() - t0, cpu_s_consolidate=time.process_time() - c0,
                             taken_consolidate=0, consolidate_hold=0, cap_landed=False)
            self.stage = "consolidating"

        def stress():
            return w.record()["wall_mean"][-1, box.cap, 1] / (box.length * w.params.thickness)

        def done():
            # the cap comes down at cap_approach until it first carries half of sigma over a check
            # (it starts above the highest body, which may be one skating well above the pile;
            # a skater caught under the cap gives brief loads of a few per cent)
            if not self.info.get("cap_landed"):
                landed = stress() >= 0.5 * sigma
                w.set_servo(box.servo, vmax=c.cap_vmax if landed else max(c.cap_approach, c.cap_vmax))
                self.info["cap_landed"] = bool(landed)
                if landed:
                    self.info["cap_landed_step"] = int(w.steps_done)
            ok = w.unbalanced_ratio() < c.eq_ratio and abs(stress() - sigma) <= c.eq_stress_tol * sigma
            self.info["consolidate_hold"] = self.info["consolidate_hold"] + 1 if ok else 0
            return self.info["consolidate_hold"] >= c.eq_window

        def state():
            return f"unbalanced ratio {w.unbalanced_ratio():.3g}, cap stress {stress() / sigma:.4f} sigma"

        steps = self._until(done, "consolidate", "consolidate", state)
        w.clear_record()
        y_cap = float(w.wall_points()[box.cap, 1])
        self._check_escapes(0.0, y_cap)
        n = porosity(self.areas, w.positions, 0.0, box.length, 0.0, y_cap)
        self.info.update(n_consolidated=n, height_mm=y_cap * 1e3, steps_consolidate=steps,
                         cap_stress_consolidated=float(w.servo_stress()[0]),
                         unbalanced_consolidated=float(w.unbalanced_ratio()),
                         coordination_consolidated=float(w.coordination()),
                         **self._guard_stats("consolidated"))
        self.stage = "consolidated"
        self._checkpoint("consolidated")
        if self.out is not None:
            plot_shear_box(w, box, os.path.join(self.out, "consolidated.png"),
                           title=f"{c.preset} {c.state}, consolidated at {c.sigma_kpa:g} kPa: n = {n:.3f}, "
                                 f"h = {y_cap * 1e3:.2f} mm, N = {self.info['N']}")

    def shear(self) -> ShearResult:
        """Switch to the shearing frictions, move the lower half at the velocity of the target
        inertial number, record, checkpoint, and stop at shear_fraction × the box length."""
        c, w, box = self.cfg, self.world, self.box
        sigma = c.sigma_kpa * 1e3
        if self.stage == "consolidated":
            p = w.params
            p.local_damping, p.guard = 0.0, c.guard
            w.params = p
            w.set_material("particle", friction=c.friction_shear)
            w.set_material("wall", friction=c.friction_wall)
            if c.friction_side is not None:
                for k in box.side_walls:
                    w.set_wall_friction(k, c.friction_side)
            v = shear_velocity(c.inertial, sigma, c.density, c.band_d50)
            w.set_group_velocity(box.lower, (v, 0.0))
            dt = float(w.dt)
            total = int(math.ceil(c.shear_fraction * box.length / (v * dt)))
            every = max(1, total // c.samples)
            total = every * math.ceil(total / every)
            w.clear_record()
            w.set_split(box.split)       # wall forces attributed to the half their body is in
            rect = measurement_band(box, c, self.info["d50_mm"] * 1e-3, float(w.wall_points()[box.cap, 1]))
            w.set_band(*rect)            # the Love-Weber stress about the split, clear of the walls
            w.record_every = every
            moved = w.wall_moved()
            self.info.update(velocity=v, dt=dt, shear_steps_total=total, record_every=every,
                             shear_start_step=int(w.steps_done),
                             ux0=float(moved[box.bottom, 0]), uy0=float(moved[box.cap, 1]),
                             cap_y0=float(w.wall_points()[box.cap, 1]), wall_s_shear=0.0,
                             band_mark=None, band_rect_mm=[v * 1e3 for v in rect])
            self.stage = "shearing"
        total, every = self.info["shear_steps_total"], self.info["record_every"]
        start = self.info["shear_start_step"]
        per_ckpt = every * max(1, math.ceil(total / every / c.checkpoints))
        bar = None
        if self.progress:
            bar = tqdm(total=total, initial=w.steps_done - start, desc="shear", unit="step", unit_scale=True)
        try:
            last = per_ckpt * ((total - 1) // per_ckpt)     # the start of the last interval
            while w.steps_done - start < total:
                t0, c0 = time.perf_counter(), time.process_time()
                done = w.steps_done - start
                n = min(per_ckpt - done % per_ckpt, total - done)
                if done >= last and self.info.get("band_mark") is None:
                    # positions at the start of the last interval: the band profile
                    self._band_pos = w.positions[:, :2].copy()
                    self.info["band_mark"] = int(w.steps_done)
                self._run_chunks(n, bar)
                self.info["wall_s_shear"] += time.perf_counter() - t0
                self.info["cpu_s_shear"] = self.info.get("cpu_s_shear", 0.0) + time.process_time() - c0
                g = self._guard_stats("shear")
                self.info["guard_bodies_shear_max"] = max(self.info.get("guard_bodies_shear_max", 0),
                                                          g["guard_bodies_shear"])
                self.info["guard_max_shear"] = max(self.info.get("guard_max_shear", 1.0), g["guard_max_shear"])
                ux = float(w.wall_moved()[box.bottom, 0] - self.info["ux0"])
                self._check_escapes(ux, float(w.wall_points()[box.cap, 1]))
                if w.steps_done - start < total:
                    self._checkpoint("shear")
                    log.info("shear: %d of %d steps, %.0f s", w.steps_done - start, total, self.info["wall_s_shear"])
                    self._stopped_here("shear")
        finally:
            if bar is not None:
                bar.close()
        self._finish()
        self.stage = "sheared"
        self._checkpoint("sheared")
        self.write_outputs()
        return self.result

    def run(self) -> ShearResult:
        """Every stage not yet done."""
        if self.stage == "new":
            self.prepare()
        if self.stage == "raining":
            self._rain()
        if self.stage in ("prepared", "consolidating"):
            self.consolidate()
        if self.stage in ("consolidated", "shearing"):
            self.shear()
        elif self.stage == "sheared":
            if self.result is None:
                self._finish()
            # stopped after the last checkpoint, before (or while) writing the results
            if self.out is not None and not os.path.exists(os.path.join(self.out, "results.json")):
                self.write_outputs()
        return self.result

    def _guard_stats(self, stage: str) -> dict:
        """How many bodies the stability guard scales now (their inertia), and the largest factor."""
        g = np.asarray(self.world.guard_scale)
        return {f"guard_bodies_{stage}": int(np.count_nonzero(g > 1.0)),
                f"guard_max_{stage}": float(g.max()) if g.size else 1.0}

    def _check_escapes(self, ux: float, y_cap: float) -> None:
        out = escaped(self.world.positions, self.box, ux, y_cap)
        if len(out):
            b = int(out[0])
            x, y = self.world.positions[b, :2]
            err = dem.SimulationError(f"{len(out)} bodies escaped the shear box (first: body {b} at "
                                      f"({x * 1e3:.3f}, {y * 1e3:.3f}) mm, ux = {ux * 1e3:.3f} mm)")
            err.body, err.step = b, self.world.steps_done
            raise err

    def _finish(self, final: bool = True) -> None:
        """curves and result from the recorded samples (``final``: False for a provisional look
        at an unfinished shear: no band thickness, which needs the last interval's start)."""
        c, w, box = self.cfg, self.world, self.box
        h = w.history()
        ux = h["wall_moved"][:, box.bottom, 0] - self.info["ux0"]
        uy = h["wall_moved"][:, box.cap, 1] - self.info["uy0"]
        fm = h["wall_force_mean"]
        # the horizontal force on the upper box's walls from every body touching them (lower-half
        # bodies pressing on the tips of the upper walls and dragging the upper gap plate included)
        T_box = fm[:, box.upper + [box.cap], 0].sum(axis=1)
        T_low = -fm[:, box.lower, 0].sum(axis=1)
        P = fm[:, box.cap, 1]
        t = w.params.thickness
        height = self.info["cap_y0"] + uy
        solid = float(self.areas.sum())
        n_curve = 1 - solid / (box.length * height)
        if "wall_force_above_mean" in h:
            # across the split plane: what the lower half's bodies exert on the upper half's, from
            # the upper bodies' balance (every wall contact attributed to its body's half; the
            # upper half's weight taken off; inertia neglected at the quasi-static rates run)
            fa = h["wall_force_above_mean"]
            T_split = fa[:, :, 0].sum(axis=1)
            N_split = fa[:, :, 1].sum(axis=1) + h["above_mass"] * GRAVITY
            # the paper's T: the horizontal load of the upper half, every wall contact attributed
            # to the half its body is in (so the lower half's bodies at the upper walls' tips and
            # under the upper gap plate are not in it); P stays the cap's force
            T_up = T_split
            attribution = "bodies"
        else:
            # a test recorded before 0.10.0: the cap's force, plus what the upper side walls'
            # friction adds as the upper half's particles rise along them, plus their weight
            side = box.upper[:2]
            T_up = T_split = T_box
            N_split = P + fm[:, side, 1].sum(axis=1) + float(w.masses.sum()) * GRAVITY * 0.5
            attribution = "walls"
        self.curves = {"step": h["step"], "time": h["time"], "ux_mm": ux * 1e3, "uy_mm": uy * 1e3,
                       "T_N": T_up, "T_box_N": T_box, "T_lower_N": T_low, "P_N": P, "N_split_N": N_split, "T_split_N": T_split,
                       "sigma_kPa": P / (box.length * t) / 1e3, "tau_kPa": T_up / (box.length * t) / 1e3,
                       "porosity": n_curve,
                       "coordination": h["coordination"], "kinetic_J": h["kinetic"],
                       "unbalanced": h["unbalanced"]}
        sigma = P / (box.length * t)
        d50 = self.info["d50_mm"] * 1e-3
        v = self.info["velocity"]
        # I = (v / (band_d50 d50)) d50 sqrt(rho / sigma): d50 cancels
        self.curves["inertial"] = v / c.band_d50 * np.sqrt(c.density / np.maximum(sigma, 1e-12))
        win = c.window_fraction * box.length
        reach = c.peak_range_fraction * box.length
        pk = peak(ux, uy, T_up, P, win, start=0.0, end=reach)
        st = None
        try:
            pk_split = peak(ux, uy, T_split, N_split, win, start=0.0, end=reach)
            if attribution == "bodies":
                st = strength(ux, uy, T_split, N_split, n_curve, win, reach,
                              tuple(f * box.length for f in c.mob_window), c.cs_fraction)
        except ValueError:
            pk_split = None
        # the measurement band: -sxy / -syy of the Love-Weber stress about the split (0.12.0)
        sb = None
        bm = h.get("band_mean")
        if bm is not None and len(bm) == len(ux):
            T_band, N_band = -bm[:, 1] * box.length * t, -bm[:, 3] * box.length * t
            self.curves.update(T_band_N=T_band, N_band_N=N_band)
            try:
                sb = strength(ux, uy, T_band, N_band, n_curve, win, reach,
                              tuple(f * box.length for f in c.mob_window), c.cs_fraction)
            except ValueError:
                sb = None
        # shear band from the horizontal displacement profile over the last interval
        band = float("nan")
        if final and getattr(self, "_band_pos", None) is not None:
            band = self._band_thickness(self._band_pos, w.positions[:, :2], d50)
        sigma_mean = float(np.mean(sigma[len(sigma) // 2:]))
        I_reached = v / c.band_d50 * math.sqrt(c.density / sigma_mean)
        fb = float(np.median(np.abs(T_box - T_low)) / max(np.median(np.abs(T_box)), 1e-30))
        self.result = ShearResult(
            phi_p=pk.phi_p, psi_p=pk.psi_p, ux_peak_mm=pk.ux * 1e3,
            n_consolidated=self.info["n_consolidated"], height_mm=self.info["height_mm"],
            N=self.info["N"], pebbles=self.info["pebbles"], inertial_target=c.inertial,
            inertial_reached=I_reached, band_mm=band * 1e3, velocity=v, dt=self.info["dt"],
            steps={"prepare": self.info["steps_prepare"], "consolidate": self.info["steps_consolidate"],
                   "shear": self.info["shear_steps_total"]},
            wall_s={"prepare": self.info["wall_s_prepare"], "consolidate": self.info["wall_s_consolidate"],
                    "shear": self.info["wall_s_shear"]},
            escapes=0, force_balance=fb, smoothing_window_mm=pk.window * 1e3,
            phi_split_peak=st.phi_split_peak if st else None, phi_mob=st.phi_mob if st else None,
            psi_max=st.psi_max if st else None, phi_cs=st.phi_cs if st else None,
            n_cs=st.n_cs if st else None, dilation_cs=st.dilation_cs if st else None,
            phi_band_peak=sb.phi_split_peak if sb else None, phi_band_mob=sb.phi_mob if sb else None,
            phi_band_cs=sb.phi_cs if sb else None,
            peak_rule=(f"maximum of the ratio smoothed over {pk.window * 1e3:.3g} mm (a centred moving average) "
                       f"for ux <= {reach * 1e3:.3g} mm ({c.peak_range_fraction:g} x the box length)"),
            extra={"phi_p_split_plane": pk_split.phi_p if pk_split else None,
                   "phi_p_box_walls": peak(ux, uy, T_box, P, win, start=0.0, end=reach).phi_p,
                   "split_attribution": attribution,
                   "band_rect_mm": self.info.get("band_rect_mm"),
                   "mob_window_mm": [f * box.length * 1e3 for f in c.mob_window],
                   "cs_window_mm": [v_ * 1e3 for v_ in st.cs_window] if st else None,
                   "inertial_band": (v / band * d50 * math.sqrt(c.density / sigma_mean)) if band > 0 else None,
                   "sigma_mean_kPa": sigma_mean / 1e3, "tau_over_sigma_peak": pk.ratio,
                   "mass_floor_bodies": self.info["mass_floor_bodies"],
                   "mass_floor_area_fraction": self.info["mass_floor_area_fraction"],
                   "dropped_fines_fraction": self.info["dropped_fines_fraction"],
                   "leftover_fraction": self.info.get("leftover_fraction"),
                   "largest_grain_mm": self.info.get("largest_grain_mm"),
                   "box_height_grains": self.info.get("box_height_grains"),
                   "coordination_consolidated": self.info["coordination_consolidated"],
                   "guard": c.guard,
                   "cpu_s": {k: self.info.get(f"cpu_s_{k}") for k in ("prepare", "consolidate", "shear")},
                   "rain_end": self.info.get("rain_end"),
                   **{k: self.info.get(k) for k in ("guard_bodies_consolidated", "guard_max_consolidated",
                                                     "guard_bodies_shear_max", "guard_max_shear")}})

    @staticmethod
    def _band_thickness(p0: np.ndarray, p1: np.ndarray, d50: float) -> float:
        """Thickness over which the horizontal displacement of the last interval falls from 90 %
        to 10 % of the lower half's (bins of one d50 in height)."""
        dx = p1[:, 0] - p0[:, 0]
        y = p1[:, 1]
        edges = np.arange(y.min(), y.max() + d50, d50)
        if len(edges) < 4:
            return float("nan")
        k = np.clip(np.digitize(y, edges) - 1, 0, len(edges) - 2)
        cnt = np.bincount(k, minlength=len(edges) - 1)
        prof = np.bincount(k, weights=dx, minlength=len(edges) - 1) / np.maximum(cnt, 1)
        mid = 0.5 * (edges[1:] + edges[:-1])
        ok = cnt > 0
        mid, prof = mid[ok], prof[ok]
        lo, hi = np.median(prof[: max(1, len(prof) // 5)]), np.median(prof[-max(1, len(prof) // 5):])
        span = lo - hi
        if not span > 0:
            return float("nan")
        f = (prof - hi) / span               # 1 at the bottom, 0 at the top
        y90 = mid[np.argmax(f < 0.9)] if np.any(f < 0.9) else mid[-1]
        y10 = mid[np.argmax(f < 0.1)] if np.any(f < 0.1) else mid[-1]
        return float(max(y10 - y90, d50))
