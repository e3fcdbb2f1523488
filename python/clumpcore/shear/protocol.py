"""The direct shear test: prepare (rain) → consolidate → shear, with checkpoints per stage.

SI inside; the config speaks mm and kPa. Each stage ends with a checkpoint
(``DIR/checkpoints/<stage>.h5``), and the shear stage writes ``shear.h5`` every so many steps,
so a killed run resumes where it was and ends bit-identical to an uninterrupted one.
"""
from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import signal
import threading
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from .. import dem
from .._io import atomic_output, isatty, json_default as _json_default
from .analysis import peak
from .apparatus import ShearBox, add_cap, build_box, escaped, porosity

__all__ = ["ShearConfig", "ShearResult", "DirectShear", "STAGES", "shear_velocity", "TestStopped",
           "stop_on_signals"]

STAGES = ("prepared", "consolidated", "sheared")
# checkpoint files, newest stage first: a stage's end, then the one written inside it
_CHECKPOINTS = ("sheared", "shear", "consolidated", "consolidate", "prepared", "rain")
_G = 9.81
log = logging.getLogger("clumpcore.shear")
_STOP = {"signal": None}


class TestStopped(Exception):
    """A test stopped on request (SIGTERM, or the first Ctrl-C) at a chunk's end, after writing
    its checkpoint: ``--resume`` continues it bit-identically."""

    __test__ = False     # not a pytest class


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGTERM, signal.SIGINT)):
    """While inside, SIGTERM or a first Ctrl-C asks a running test to stop at the end of its
    current chunk (a checkpoint is written, then ``TestStopped`` is raised); a second Ctrl-C
    interrupts at once. Outside the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if _STOP["signal"] is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        _STOP["signal"] = signal.Signals(signum).name
        log.warning("%s: stopping at the end of this chunk (a checkpoint is written; --resume continues)",
                    _STOP["signal"])

    old = {s: signal.signal(s, handler) for s in signals}
    _STOP["signal"] = None
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _STOP["signal"] = None


@dataclass
class ShearConfig:
    """Every parameter of a direct shear test (mm, kPa at this interface; defaults: the paper's
    test on a box reduced by ``scale``, with the cost knobs measured in bench/RESULTS.md)."""

    preset: str = "IB"
    state: str = "dense"                 # dense: friction 0 while consolidating; loose: 0.3
    scale: float = 0.3                   # box scale (1: the paper's 100 x 48 mm box)
    sigma_kpa: float = 100.0             # normal stress
    inertial: float = 1e-3               # target inertial number of the shear
    seed: int = 0
    box_mm: tuple = (100.0, 48.0)        # full-scale box (length, height)
    thickness_mm: float = 1.0
    porosity: float = 0.2                # specimen volume: the box at this porosity (paper: 0.2)
    ar: float | None = None              # clump AR of the library (informational; the library decides)
    mass_floor: float = 0.5              # bodies lighter than a disc of mass_floor · d50 weigh as much (0: off)
    d_cut_mm: float | None = None        # drop fines below this size (None: the preset's)
    small_ar: float | None = None        # clumps smaller than small_d50 · d50 cut to this AR (None: off)
    small_d50: float = 0.5               # ... the size below which small_ar applies, in d50
    disc_rs: float | None = None         # grains with R and S both >= this become discs (None: off)
    shear_fraction: float = 0.10         # shear displacement / box length
    band_d50: float = 10.0               # shear band thickness assumed for the rate, in d50
    friction_consolidate: float | None = None   # None: 0 (dense) or 0.3 (loose)
    friction_shear: float = 0.5          # clump-clump while shearing
    friction_wall: float = 0.95          # clump-wall while shearing
    friction_side: float | None = None   # the four side walls while shearing (None: friction_wall)
    density: float = 2650.0
    modulus: float = 5e8                 # E*c (Pa)
    wall_modulus: float = 5e9            # E*w (Pa)
    kappa: float = 1.5
    beta: float = 0.5                    # beta_n = beta_s
    safety: float = 0.25                 # time step / critical step of the pebble contacts
    wall_safety: float = 0.7             # ... of the wall contacts (20x stiffer: they dominate)
    guard: float = 0.8                   # stability guard (dem.World): 0 off
    rain_gravity: float = 100.0          # gravity boost while raining
    rain_damping: float = 0.0            # local damping while raining (it slows the fall)
    rain_energy: float = 0.01            # raining ends when KE < this x M g_rain H/2
    rain_settle_checks: int = 25          # ... or when KE has stayed that low for this many checks (skaters on a frictionless pile)
    rain_skin: float = 3.0               # largest neighbour-list skin while raining, x the engine's (fast bodies: fewer rebuilds)
    prep_damping: float = 0.0            # local damping while consolidating (0.7 is 4x slower, looser)
    eq_ratio: float = 1e-3               # consolidation: unbalanced ratio below this ...
    eq_stress_tol: float = 0.01          # ... and cap stress within this of sigma ...
    eq_window: int = 5                   # ... over this many consecutive checks
    check_steps: int = 2000              # steps between equilibrium checks
    max_prep_steps: int = 20_000_000     # per preparation stage
    prep_checkpoint_steps: int = 100_000  # checkpoints inside raining and consolidation, every so many steps (0: none)
    samples: int = 500                   # recorder samples over the shear
    window_fraction: float = 0.01        # smoothing window for the peak: this x the box length
    checkpoints: int = 10                # checkpoints during the shear
    vtk_every: int = 0                   # VTK snapshots (DIR/vtk, ParaView) every so many steps (0: none)
    cap_vmax: float = 0.25               # servo speed limit (m/s)
    cap_approach: float = 2.5            # the cap's speed limit until it first carries load (m/s)
    cap_alpha: float = 0.5               # servo relaxation factor (0, 1]
    cap_ki: float = 0.01                 # servo integral action (follows dilation without lag)
    threads: int = 0

    def __post_init__(self):
        self.box_mm = tuple(float(v) for v in self.box_mm)
        if self.state not in ("dense", "loose"):
            raise ValueError(f"state must be 'dense' or 'loose', got {self.state!r}")
        pos = ("scale", "sigma_kpa", "inertial", "thickness_mm", "shear_fraction", "band_d50", "density",
               "modulus", "wall_modulus", "kappa", "rain_gravity", "safety", "eq_ratio", "eq_stress_tol",
               "window_fraction", "cap_vmax", "cap_approach", "rain_energy", "rain_skin")
        for name in pos:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                what = {"sigma_kpa": "normal stress", "inertial": "inertial number (shear velocity)"}.get(name, name)
                raise ValueError(f"{what} must be > 0, got {name} = {v}")
        if len(self.box_mm) != 2 or not all(v > 0 for v in self.box_mm):
            raise ValueError(f"box_mm must be two sizes > 0, got {self.box_mm}")
        for name in ("safety", "wall_safety"):
            if not 0 < getattr(self, name) < 1:
                raise ValueError(f"{name} must be in (0, 1) (1 is the stability limit of one contact), "
                                 f"got {getattr(self, name)}")
        for name in ("prep_damping", "rain_damping"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"{name} must be in [0, 1), got {getattr(self, name)}")
        if not 0 <= self.guard <= 1:
            raise ValueError(f"guard must be in [0, 1] (0: off), got {self.guard}")
        if not 0 < self.porosity < 1:
            raise ValueError(f"porosity must be in (0, 1), got {self.porosity}")
        if not (self.mass_floor >= 0 and math.isfinite(self.mass_floor)):
            raise ValueError(f"mass_floor must be >= 0 (0: off), got {self.mass_floor}")
        if not self.shear_fraction <= 0.5:
            raise ValueError(f"shear_fraction must be <= 0.5 of the box, got {self.shear_fraction}")
        for name in ("friction_shear", "friction_wall"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.friction_side is not None and not self.friction_side >= 0:
            raise ValueError(f"friction_side must be >= 0, got {self.friction_side}")
        if self.friction_consolidate is not None and not self.friction_consolidate >= 0:
            raise ValueError(f"friction_consolidate must be >= 0, got {self.friction_consolidate}")
        if not (isinstance(self.vtk_every, int) and self.vtk_every >= 0):
            raise ValueError(f"vtk_every must be an integer >= 0 steps (0: no snapshots), got {self.vtk_every!r}")
        for name in ("eq_window", "check_steps", "samples", "checkpoints", "max_prep_steps", "rain_settle_checks"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (isinstance(self.prep_checkpoint_steps, int) and self.prep_checkpoint_steps >= 0):
            raise ValueError(f"prep_checkpoint_steps must be an integer >= 0 (0: none), "
                             f"got {self.prep_checkpoint_steps!r}")
        if self.threads < 0:
            raise ValueError(f"threads must be >= 0 (0: all cores), got {self.threads}")
        if self.small_ar is not None and not 0 < self.small_ar <= 1:
            raise ValueError(f"small_ar must be in (0, 1] (None: off), got {self.small_ar}")
        if not (self.small_d50 >= 0 and math.isfinite(self.small_d50)):
            raise ValueError(f"small_d50 must be >= 0, got {self.small_d50}")
        if self.disc_rs is not None and not 0 < self.disc_rs <= 1:
            raise ValueError(f"disc_rs must be in (0, 1] (None: off), got {self.disc_rs}")

    @property
    def mu_consolidate(self) -> float:
        if self.friction_consolidate is not None:
            return float(self.friction_consolidate)
        return 0.0 if self.state == "dense" else 0.3

    @property
    def box(self) -> tuple:
        """(length, height) of the scaled box in m."""
        return self.box_mm[0] * self.scale * 1e-3, self.box_mm[1] * self.scale * 1e-3

    @classmethod
    def from_dict(cls, d: dict) -> "ShearConfig":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


def shear_velocity(inertial: float, sigma: float, density: float, band_d50: float) -> float:
    """Lower-half velocity (m/s) for the inertial number I = γ̇·d50·sqrt(ρ/σn) with the strain
    rate γ̇ = v/(band_d50 · d50): v = I · band_d50 · sqrt(σn/ρ) (d50 cancels)."""
    return inertial * band_d50 * math.sqrt(sigma / density)


@dataclass
class ShearResult:
    """Scalars of a finished test (SI unless the name says otherwise)."""

    phi_p: float
    psi_p: float
    ux_peak_mm: float
    n_consolidated: float
    height_mm: float
    N: int
    pebbles: int
    inertial_target: float
    inertial_reached: float
    band_mm: float
    velocity: float
    dt: float
    steps: dict
    wall_s: dict
    escapes: int
    force_balance: float
    smoothing_window_mm: float
    extra: dict = field(default_factory=dict)


class DirectShear:
    """A direct shear test on a specimen (``clumpcore.Specimen``), staged:

    >>> ds = DirectShear(spec, ShearConfig(scale=0.3), out="out/shear")   # doctest: +SKIP
    >>> ds.prepare(); ds.consolidate(); ds.shear(); r = ds.result          # doctest: +SKIP

    ``run()`` does the stages not yet done; ``DirectShear.resume(out)`` continues from the
    newest checkpoint in ``out``. Curves are in ``curves`` (dict of numpy arrays)."""

    def __init__(self, spec, config: ShearConfig | None = None, out: str | None = None,
                 progress: bool | None = None, psd=None):
        self.cfg = config or ShearConfig()
        self.out = out
        self.progress = isatty() if progress is None else progress
        self.spec = spec
        self.world: dem.World | None = None
        self.box: ShearBox | None = None
        self.stage = "new"
        self.info: dict = {}
        self.areas = np.zeros(0)
        self.curves: dict = {}
        self.result: ShearResult | None = None
        self._psd = psd
        if spec is not None:
            self._check_specimen(spec)

    # ---- checks -------------------------------------------------------------------------------
    def _d50_mm(self) -> float:
        if self._psd is not None and hasattr(self._psd, "D50"):
            return float(self._psd.D50)
        # volume-weighted median of the specimen's sizes
        order = np.argsort(self.spec.d)
        v = np.cumsum(self.spec.area[order])
        return float(self.spec.d[order][np.searchsorted(v, 0.5 * v[-1])])

    def _check_specimen(self, spec) -> None:
        if spec.N == 0:
            raise ValueError("specimen has no particles (vessel too small for its sizes?)")
        L, H = self.cfg.box
        c = spec.circles
        big = 2e-3 * float(np.max(np.hypot(c[:, 0], c[:, 1]) + c[:, 2]))   # longest bounding diameter
        d_max = float(spec.d.max()) * 1e-3
        if big >= min(L, H) or d_max >= 0.5 * H:
            raise ValueError(f"shear box too small for its largest particle: {big * 1e3:.3g} mm long, "
                             f"d = {d_max * 1e3:.3g} mm, box {L * 1e3:.3g} x {H * 1e3:.3g} mm (the box "
                             f"must exceed its length, each half its size; raise scale)")

    # ---- stages ---------------------------------------------------------------------------------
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
        p.gravity, p.local_damping = (0.0, -_G * self.cfg.rain_gravity), self.cfg.rain_damping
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
        v = w.velocities
        vmax = float(np.max(np.hypot(v[:, 0], v[:, 1]))) if len(v) else 0.0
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
        mu = c.mu_consolidate
        w.set_material("particle", modulus=c.modulus, kappa=c.kappa, friction=mu, beta_n=c.beta, beta_s=c.beta)
        w.set_material("wall", modulus=c.wall_modulus, kappa=c.kappa, friction=mu, beta_n=c.beta, beta_s=c.beta)
        # mass floor: bodies lighter than a disc of mass_floor · d50 get that disc's mass
        d50 = self._d50_mm()
        area = spec.area                                  # mm², exact union per particle
        dens = np.full(spec.N, c.density)
        scaled = np.zeros(spec.N, bool)
        if c.mass_floor > 0:
            a_floor = math.pi / 4 * (c.mass_floor * d50) ** 2
            scaled = area < a_floor
            dens[scaled] = c.density * a_floor / area[scaled]
        ids = w.add_specimen(spec, L, origin=(0.0, 0.0), gap=0.05, seed=c.seed, density=dens,
                             order="random")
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
                         mass_floor_bodies=int(scaled.sum()),
                         mass_floor_area_fraction=float(area[scaled].sum() / area.sum()),
                         mass_floor_max_factor=float((dens / c.density).max()),
                         column_top_mm=top_pebble * 1e3, dt_rain=float(w.dt),
                         dropped_fines_fraction=float(spec.info.get("dropped_fines_fraction", 0.0) or 0.0),
                         specimen_info=spec.info)
        return w

    def _rain(self) -> None:
        """Rain (or go on raining, after a resume) until the fall's kinetic energy has come and
        gone and nothing still flies, or the energy has stayed low for rain_settle_checks checks
        (``info["rain_end"]`` says which)."""
        c, w = self.cfg, self.world
        H = c.box[1]
        # the pile's potential energy scale under the raining gravity
        scale = float(w.masses.sum()) * _G * c.rain_gravity * 0.5 * H
        v_impact = math.sqrt(2 * _G * c.rain_gravity * H)

        def landed():
            self._adapt_rain_skin()
            ke = w.kinetic_energy()
            self.info["rain_peak_ke"] = max(self.info["rain_peak_ke"], ke)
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
            v = w.velocities
            return (f"KE {w.kinetic_energy() / (c.rain_energy * scale):.3g} x the end level, fastest body "
                    f"{float(np.max(np.hypot(v[:, 0], v[:, 1]))) / (0.02 * v_impact):.3g} x its limit")

        steps = self._until(landed, "rain", "prepare", state)
        p = w.params
        p.gravity, p.skin = (0.0, -_G), 0.0     # the engine's own skin from here on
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
            from ..plots import plot_shear_box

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
            w.record_every = every
            moved = w.wall_moved()
            self.info.update(velocity=v, dt=dt, shear_steps_total=total, record_every=every,
                             shear_start_step=int(w.steps_done),
                             ux0=float(moved[box.bottom, 0]), uy0=float(moved[box.cap, 1]),
                             cap_y0=float(w.wall_points()[box.cap, 1]), wall_s_shear=0.0,
                             band_mark=None)
            self.stage = "shearing"
        total, every = self.info["shear_steps_total"], self.info["record_every"]
        start = self.info["shear_start_step"]
        per_ckpt = every * max(1, math.ceil(total / every / c.checkpoints))
        bar = None
        if self.progress:
            from tqdm.auto import tqdm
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
        elif self.stage == "sheared" and self.result is None:
            self._finish()
        return self.result

    # ---- helpers --------------------------------------------------------------------------------
    def _vtk(self):
        """The VTK recorder of this test (DIR/vtk), or None."""
        if not self.cfg.vtk_every or self.out is None:
            return None
        if getattr(self, "_vtk_rec", None) is None:
            from ..export import VTKRecorder

            self._vtk_rec = VTKRecorder(os.path.join(self.out, "vtk"), self.cfg.vtk_every, prefix="shear")
        return self._vtk_rec

    def _step(self, k: int) -> None:
        """k steps, and a VTK snapshot where one is due (at the first chunk end past it)."""
        self.world.step(k)
        rec = self._vtk()
        if rec is not None:
            rec.maybe(self.world)

    def _run_chunks(self, n: int, bar, chunk: int = 20000) -> None:
        done = 0
        rec = self._vtk()
        while done < n:
            k = min(chunk, n - done)
            if rec is not None:    # end a chunk on each snapshot step
                k = rec.clip(self.world.steps_done, k)
            self._step(k)
            done += k
            if bar is not None:
                bar.update(k)
            if _STOP["signal"] is not None:   # the caller checkpoints and stops
                return

    def _until(self, cond, desc: str, stage: str, state=None) -> int:
        """Step in chunks of check_steps until cond() holds; the step count, wall and CPU time
        accumulate in ``info`` (taken_<desc>, wall_s_<stage>, cpu_s_<stage>), a checkpoint
        <desc>.h5 is written every prep_checkpoint_steps and on a stop request; a named error
        after max_prep_steps. ``state()`` describes the progress for the log."""
        c, w = self.cfg, self.world
        chunk = c.check_steps
        key = f"taken_{desc}"
        every = c.prep_checkpoint_steps
        bar = None
        if self.progress:
            from tqdm.auto import tqdm
            bar = tqdm(total=None, desc=desc, unit="step", unit_scale=True, initial=self.info[key])
        try:
            while True:
                t0, c0 = time.perf_counter(), time.process_time()
                self._step(chunk)
                self.info[key] += chunk
                taken = self.info[key]
                if bar is not None:
                    bar.update(chunk)
                    bar.set_postfix(ratio=f"{w.unbalanced_ratio():.2g}")
                finished = cond()
                self.info[f"wall_s_{stage}"] += time.perf_counter() - t0
                self.info[f"cpu_s_{stage}"] += time.process_time() - c0
                if finished:
                    return taken
                if taken >= c.max_prep_steps:
                    err = dem.SimulationError(
                        f"{desc}: no equilibrium after {taken} steps (unbalanced ratio "
                        f"{w.unbalanced_ratio():.3g}, servo stress {list(np.round(w.servo_stress(), 1))} Pa)")
                    err.body, err.step = -1, w.steps_done
                    raise err
                due = every and taken // every > (taken - chunk) // every
                if due or _STOP["signal"] is not None:
                    self._checkpoint(desc)
                    log.info("%s: %d steps, %.0f s%s", desc, taken, self.info[f"wall_s_{stage}"],
                             f"; {state()}" if state is not None else "")
                self._stopped_here(desc)
        finally:
            if bar is not None:
                bar.close()

    def _stopped_here(self, name: str) -> None:
        """Raise TestStopped when a stop was asked for (the checkpoint is already written)."""
        if _STOP["signal"] is None:
            return
        where = os.path.join(self.out, "checkpoints", f"{name}.h5") if self.out else "memory only (no out folder)"
        raise TestStopped(f"stopped by {_STOP['signal']} at step {self.world.steps_done} ({self.stage}); "
                          f"state saved in {where}: resume with --resume")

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
        T_up = fm[:, box.upper + [box.cap], 0].sum(axis=1)
        T_low = -fm[:, box.lower, 0].sum(axis=1)
        P = fm[:, box.cap, 1]
        # normal force across the split plane: the cap's, plus what the upper side walls'
        # friction adds as the upper half's particles rise along them, plus their weight
        side = box.upper[:2]
        W_up = float(w.masses.sum()) * _G * 0.5
        N_split = P + fm[:, side, 1].sum(axis=1) + W_up
        t = w.params.thickness
        height = self.info["cap_y0"] + uy
        solid = float(self.areas.sum())
        self.curves = {"step": h["step"], "time": h["time"], "ux_mm": ux * 1e3, "uy_mm": uy * 1e3,
                       "T_N": T_up, "T_lower_N": T_low, "P_N": P, "N_split_N": N_split,
                       "sigma_kPa": P / (box.length * t) / 1e3, "tau_kPa": T_up / (box.length * t) / 1e3,
                       "porosity": 1 - solid / (box.length * height),
                       "coordination": h["coordination"], "kinetic_J": h["kinetic"],
                       "unbalanced": h["unbalanced"]}
        sigma = P / (box.length * t)
        d50 = self.info["d50_mm"] * 1e-3
        v = self.info["velocity"]
        # I = (v / (band_d50 d50)) d50 sqrt(rho / sigma): d50 cancels
        self.curves["inertial"] = v / c.band_d50 * np.sqrt(c.density / np.maximum(sigma, 1e-12))
        win = c.window_fraction * box.length
        pk = peak(ux, uy, T_up, P, win, start=0.0)
        try:
            pk_split = peak(ux, uy, T_up, N_split, win, start=0.0)
        except ValueError:
            pk_split = None
        # shear band from the horizontal displacement profile over the last interval
        band = float("nan")
        if final and getattr(self, "_band_pos", None) is not None:
            band = self._band_thickness(self._band_pos, w.positions[:, :2], d50)
        sigma_mean = float(np.mean(sigma[len(sigma) // 2:]))
        I_reached = v / c.band_d50 * math.sqrt(c.density / sigma_mean)
        fb = float(np.median(np.abs(T_up - T_low)) / max(np.median(np.abs(T_up)), 1e-30))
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
            extra={"phi_p_split_plane": pk_split.phi_p if pk_split else None,
                   "inertial_band": (v / band * d50 * math.sqrt(c.density / sigma_mean)) if band > 0 else None,
                   "sigma_mean_kPa": sigma_mean / 1e3, "tau_over_sigma_peak": pk.ratio,
                   "mass_floor_bodies": self.info["mass_floor_bodies"],
                   "mass_floor_area_fraction": self.info["mass_floor_area_fraction"],
                   "dropped_fines_fraction": self.info["dropped_fines_fraction"],
                   "coordination_consolidated": self.info["coordination_consolidated"],
                   "guard": c.guard,
                   "cpu_s": {k: self.info.get(f"cpu_s_{k}") for k in ("prepare", "consolidate", "shear")},
                   "rain_end": self.info.get("rain_end"),
                   **{k: self.info.get(k) for k in ("guard_bodies_consolidated", "guard_max_consolidated",
                                                     "guard_bodies_shear_max", "guard_max_shear")}})

    def status(self) -> dict:
        """Where the test stands, read from its checkpoint without running it: the stage, the
        steps and time of each stage so far, n and height once consolidated, and while shearing
        how far it has come, an estimate of the time left at the rate it has run, and the
        provisional φp, ψp and peak from the samples recorded so far (``still_rising``: the
        smoothed ratio's maximum lies within half a smoothing window of the newest sample, so the
        peak may be still ahead). Sets ``curves`` and ``result`` when there is a curve."""
        info, w = self.info, self.world
        st = {"stage": self.stage, "N": info.get("N"), "pebbles": info.get("pebbles"),
              "steps_done": int(w.steps_done)}
        st["steps"] = {k: int(info[f"taken_{k}"]) for k in ("rain", "consolidate") if f"taken_{k}" in info}
        st["wall_s"] = {k: round(float(info[f"wall_s_{k}"]), 1) for k in ("prepare", "consolidate", "shear")
                        if info.get(f"wall_s_{k}") is not None}
        st["cpu_s"] = {k: round(float(info[f"cpu_s_{k}"]), 1) for k in ("prepare", "consolidate", "shear")
                       if info.get(f"cpu_s_{k}") is not None}
        if self.stage == "raining":
            v = w.velocities
            st["fastest_body_m_s"] = float(np.max(np.hypot(v[:, 0], v[:, 1]))) if len(v) else 0.0
        if self.stage == "consolidating":
            st["unbalanced_ratio"] = float(w.unbalanced_ratio())
            st["cap_stress_kpa"] = [round(float(s) / 1e3, 3) for s in w.servo_stress()]
        if info.get("n_consolidated") is not None:
            st["n_consolidated"] = float(info["n_consolidated"])
            st["height_mm"] = float(info["height_mm"])
        if self.stage not in ("shearing", "sheared"):
            return st
        total, done = int(info["shear_steps_total"]), int(w.steps_done - info["shear_start_step"])
        ux = float(w.wall_moved()[self.box.bottom, 0] - info["ux0"])
        st["shear"] = {"steps_done": done, "steps_total": total, "ux_mm": ux * 1e3,
                       "ux_target_mm": self.cfg.shear_fraction * self.box.length * 1e3}
        rate = done / info["wall_s_shear"] if info.get("wall_s_shear") else None
        if rate and done < total:
            st["shear"]["steps_per_s"] = round(rate, 1)
            st["shear"]["wall_s_left"] = round((total - done) / rate, 1)
        if self.stage == "shearing":
            try:
                self._finish(final=False)
            except ValueError as e:   # too few samples yet, or the cap not yet loaded
                st["provisional"] = None
                st["provisional_why"] = str(e)
                return st
        r = self.result
        pk_i = int(np.argmin(np.abs(self.curves["ux_mm"] - r.ux_peak_mm)))
        half = max(1, int(round(r.smoothing_window_mm / max(np.median(np.diff(self.curves["ux_mm"])), 1e-12))) // 2)
        key = "provisional" if self.stage == "shearing" else "result"
        st[key] = {"phi_p": r.phi_p, "psi_p": r.psi_p, "ux_peak_mm": r.ux_peak_mm,
                   "phi_p_split_plane": r.extra.get("phi_p_split_plane"),
                   "tau_over_sigma_peak": r.extra.get("tau_over_sigma_peak"),
                   "tau_over_sigma_now": float(self.curves["T_N"][-1] / self.curves["P_N"][-1]),
                   "samples": int(len(self.curves["ux_mm"])),
                   "still_rising": bool(pk_i >= len(self.curves["ux_mm"]) - 1 - half)}
        return st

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

    # ---- files ----------------------------------------------------------------------------------
    def _checkpoint(self, name: str) -> None:
        if self.out is None:
            return
        d = os.path.join(self.out, "checkpoints")
        os.makedirs(d, exist_ok=True)
        arrays = {"areas": self.areas}
        if getattr(self, "_band_pos", None) is not None:
            arrays["band_pos"] = self._band_pos
        attrs = {"stage": self.stage, "config": asdict(self.cfg), "info": self.info,
                 "box": {k: getattr(self.box, k) for k in ("length", "height", "top", "plate", "lower",
                                                          "upper", "bottom", "cap", "servo")}}
        self.world.save_checkpoint(os.path.join(d, f"{name}.h5"), attrs, arrays)
        inside = {"sheared": "shear", "consolidated": "consolidate", "prepared": "rain"}.get(name)
        stale = os.path.join(d, f"{inside}.h5")
        if inside and os.path.exists(stale):   # a finished stage supersedes its in-stage checkpoint
            os.unlink(stale)

    @classmethod
    def resume(cls, out: str, progress: bool | None = None, threads: int | None = None) -> "DirectShear":
        """The test in ``out`` at its newest checkpoint (sheared > shear > consolidated >
        consolidate > prepared > rain); a ValueError when there is none. ``threads``: run on
        that many (0: all cores) instead of the test's own setting (the results do not depend on
        it)."""
        d = os.path.join(out, "checkpoints")
        for name in _CHECKPOINTS:
            path = os.path.join(d, f"{name}.h5")
            if os.path.exists(path):
                ds = cls.from_checkpoint(path, out, progress)
                if threads is not None:
                    ds.set_threads(threads)
                return ds
        raise ValueError(f"{out}: no checkpoint to resume from (looked in {d})")

    def set_threads(self, threads: int) -> None:
        """Run on ``threads`` threads from now on (0: all cores; results do not depend on it)."""
        if not (isinstance(threads, int) and threads >= 0):
            raise ValueError(f"threads must be an integer >= 0 (0: all cores), got {threads!r}")
        self.cfg.threads = threads
        p = self.world.params
        p.threads = threads
        self.world.params = p

    @classmethod
    def from_checkpoint(cls, path: str, out: str | None = None, progress: bool | None = None) -> "DirectShear":
        w, attrs, arrays = dem.load_checkpoint(path)
        if "config" not in attrs or "stage" not in attrs:
            raise ValueError(f"{path}: not a direct shear checkpoint (no stage or config)")
        ds = cls(None, ShearConfig.from_dict(attrs["config"]), out, progress)
        ds.world, ds.stage, ds.info = w, attrs["stage"], attrs["info"]
        ds.box = ShearBox(**attrs["box"])
        ds.areas = arrays["areas"]
        if "band_pos" in arrays:
            ds._band_pos = arrays["band_pos"]
        if ds.stage == "sheared":
            ds._finish()
        return ds

    def write_outputs(self) -> None:
        """results.json, curves.csv and the pictures in ``out``."""
        if self.out is None or self.result is None:
            return
        from .. import __version__

        os.makedirs(self.out, exist_ok=True)
        res = asdict(self.result)
        res.update(version=__version__, created=time.strftime("%Y-%m-%dT%H:%M:%S"), config=asdict(self.cfg),
                   info={k: v for k, v in self.info.items() if k != "specimen_info"},
                   specimen=self.info.get("specimen_info"))
        with atomic_output(os.path.join(self.out, "results.json"), ".json") as tmp:
            with open(tmp, "w") as f:
                json.dump(res, f, indent=1, sort_keys=True, default=_json_default)
        names = list(self.curves)
        with atomic_output(os.path.join(self.out, "curves.csv"), ".csv") as tmp:
            np.savetxt(tmp, np.column_stack([self.curves[k] for k in names]), delimiter=",",
                       header=",".join(names), comments="", fmt="%.9g")
        from ..plots import plot_shear_curves

        plot_shear_curves(self, os.path.join(self.out, "shear_curves.png"))
