"""2D DEM of rigid clumps: the Python face of the C++ ``World``.

The world steps in C++ (``World.step(n)`` releases the GIL); this module adds keyword
materials, boxes of walls, a progress bar for long runs, named recorder output and the scenes
that the tests and ``bench/bench_dem.py`` share. Units are SI (m, kg, s, N, Pa); bodies have an
out-of-plane thickness (default 1 mm) so that mass = density · area · thickness and a stress is
force / (length · thickness).

Contact model (DESIGN.md): pebble-pebble normal stiffness kn = E*·t·2·r_min/(r1+r2),
pebble-wall kn = 2·E*_w·t, ks = kn/kappa, viscous dashpots 2·beta·sqrt(m_eff·k) from the
bodies' masses, Coulomb limit on the total shear force, incremental shear spring with history.
No tension clamp on the normal force, so the restitution of a binary impact is exactly
exp(-pi·beta/sqrt(1-beta²)).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from tqdm.auto import tqdm

from . import _core
from ._core import Material, SimulationError  # noqa: F401
from ._io import atomic_h5, check_attrs, isatty, json_default, open_h5, seal_attrs, seeded
from ._version import __version__
from .vtk import VTKRecorder

__all__ = ["World", "Material", "SimulationError", "PAPER", "clump_circles", "Scene", "rain_scene",
           "disc_scene", "circles_of", "save_checkpoint", "load_checkpoint", "CHECKPOINT_FORMAT",
           "CHECKPOINT_VERSION"]

#: Checkpoint files: HDF5 with these root attributes; the World state in group ``world``.
CHECKPOINT_FORMAT = "clumpcore-checkpoint"
CHECKPOINT_VERSION = 1

_MATERIAL_FIELDS = ("modulus", "kappa", "friction", "beta_n", "beta_s")

#: The paper's values (DESIGN.md); friction is set per stage.
PAPER = {
    "density": 2650.0,
    "particle": dict(modulus=5e8, kappa=1.5, friction=0.0, beta_n=0.5, beta_s=0.5),
    "wall": dict(modulus=5e9, kappa=1.5, friction=0.0, beta_n=0.5, beta_s=0.5),
}


class World(_core.World):
    """A 2D DEM world of rigid clumps and line walls.

    Parameters mirror ``DemParams``: ``thickness`` (m), ``gravity`` (m/s²), ``safety`` (the
    step is ``safety`` × the critical step of the stiffest single contact, damping included),
    ``wall_safety`` (the same for the pebble-wall modes; 0 = ``safety``: a wall contact, stiffer
    than the pebble contacts beside it, dominates its body's stiffness and needs less margin),
    ``dt`` (fixed step, 0 = automatic), ``skin`` (neighbour-list skin, m; 0 = 0.15 × the median
    pebble radius), ``local_damping`` (Cundall), ``max_overlap`` (blow-up threshold as a
    fraction of the pebble radius), ``threads`` (0 = all cores; results do not depend on it).

    State arrays (``positions``, ``velocities``, ``forces``: n × 3 of x, y, theta) are numpy
    views into the C++ state: writes go straight to the simulation. Fetch them again after
    adding bodies.
    """

    def __init__(self, *, thickness: float = 1e-3, gravity: Sequence[float] = (0.0, -9.81),
                 safety: float = 0.25, dt: float = 0.0, skin: float = 0.0,
                 local_damping: float = 0.0, max_overlap: float = 0.5, threads: int = 0,
                 density: float = PAPER["density"], wall_safety: float = 0.0, guard: float = 0.8):
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
            raise _core.InputError(f"threads must be a whole number (0: all cores), got {threads!r}")
        if threads > _core.thread_limit():      # before the binding, whose int cannot hold 2**40
            raise _core.InputError(f"DEM world: threads = {threads} is above the limit {_core.thread_limit()} "
                                   f"(8 per core, at least 64)")
        p = _core.DemParams()
        p.thickness, p.gravity, p.safety, p.dt, p.skin = thickness, tuple(gravity), safety, dt, skin
        p.wall_safety, p.guard = wall_safety, guard
        p.local_damping, p.max_overlap, p.threads = local_damping, max_overlap, threads
        super().__init__(p)
        if not density > 0:
            raise _core.InputError(f"density must be > 0, got {density}")
        self.density = float(density)
        self.set_material("particle", **PAPER["particle"])
        self.set_material("wall", **PAPER["wall"])

    # ---- materials --------------------------------------------------------------------------
    def set_material(self, kind: str, material: Material | None = None, **fields: float) -> Material:
        """Set the particle-particle (``"particle"``) or particle-wall (``"wall"``) contact
        parameters; keywords change only the named fields (modulus, kappa, friction, beta_n,
        beta_s). Takes effect from the next step, so stages can switch friction."""
        m = material if material is not None else super().material(kind)
        for k, v in fields.items():
            if k not in _MATERIAL_FIELDS:
                raise _core.InputError(f"unknown material field {k!r}; use one of {_MATERIAL_FIELDS}")
            setattr(m, k, float(v))
        super().set_material(kind, m)
        return m

    # ---- scene ------------------------------------------------------------------------------
    def add_disc(self, x: float, y: float, radius: float, density: float | None = None) -> int:
        return super().add_disc(x, y, radius, self.density if density is None else density)

    def add_clump(self, circles, x: float, y: float, theta: float = 0.0,
                  density: float | None = None) -> int:
        """A rigid clump from circles (n × 3: x, y, r in m, any frame); its centre of mass (of
        the exact union) goes to (x, y), rotated by theta."""
        return super().add_clump(np.asarray(circles, dtype=float), x, y, theta,
                                 self.density if density is None else density)

    def add_box(self, width: float, height: float, origin: Sequence[float] = (0.0, 0.0),
                lid: bool = True) -> dict[str, int]:
        """Four (or, without lid, three) walls around [x0, x0+width] × [y0, y0+height]."""
        x0, y0 = origin
        ids = {"bottom": self.add_wall((x0, y0), (x0 + width, y0)),
               "right": self.add_wall((x0 + width, y0), (x0 + width, y0 + height)),
               "left": self.add_wall((x0, y0 + height), (x0, y0))}
        if lid:
            ids["top"] = self.add_wall((x0 + width, y0 + height), (x0, y0 + height))
        return ids

    def add_specimen(self, spec, width: float, origin: Sequence[float] = (0.0, 0.0),
                     select=None, gap: float = 0.05, seed: int = 0, density=None,
                     order: str = "size") -> np.ndarray:
        """Place specimen particles (``clumpcore.Specimen``, mm) as clumps (m) on shelves
        above ``origin`` inside a ``width`` (m) wide strip: largest first, each at a random
        rotation in a cell of its own bounding diameter plus ``gap`` × that, no overlaps.
        ``select``: indices of the particles to place (default all); ``density``: one value or
        one per selected particle (default the world's); ``order``: "size" (largest first: the
        tightest shelves, but sorted by size from the bottom up) or "random" (mixed sizes, as a
        specimen to be rained needs). Returns the body ids."""
        if order not in ("size", "random"):
            raise _core.InputError(f"order must be 'size' or 'random', got {order!r}")
        if not (np.isfinite(width) and width > 0):
            raise _core.InputError(f"strip width must be finite and > 0 m, got {width}")
        if len(origin) != 2 or not np.isfinite(np.asarray(origin, float)).all():
            raise _core.InputError(f"origin must be two finite numbers, got {origin}")
        if not (np.isfinite(gap) and gap >= 0):
            raise _core.InputError(f"gap must be >= 0, got {gap}")
        rng = seeded(seed)
        idx = np.arange(spec.N) if select is None else np.asarray(select, dtype=int)
        dens = np.broadcast_to(np.asarray(self.density if density is None else density, float), idx.shape)
        circ = [spec.circles[spec.offset[k]:spec.offset[k + 1]] * 1e-3 for k in idx]
        reach = np.array([np.max(np.hypot(c[:, 0], c[:, 1]) + c[:, 2]) for c in circ])
        order = np.argsort(-reach, kind="stable") if order == "size" else rng.permutation(len(idx))
        x0, y0 = origin
        x, y, row_h = x0, y0, 0.0
        ids = np.empty(len(idx), dtype=int)
        for j in order:
            cell = 2 * reach[j] * (1 + gap)
            if cell > width:
                raise _core.InputError(f"particle {idx[j]} ({cell:.3g} m) does not fit a {width:.3g} m strip")
            if x + cell > x0 + width:
                x, y, row_h = x0, y + row_h, 0.0
            ids[j] = self.add_clump(circ[j], x + cell / 2, y + cell / 2, rng.uniform(0, 2 * np.pi),
                                    float(dens[j]))
            x += cell
            row_h = max(row_h, cell)
        return ids

    def set_group_velocity(self, walls: Sequence[int], velocity: Sequence[float]) -> None:
        """Give every wall of a group one translation velocity (m/s): the group moves as one."""
        for i in walls:
            self.set_wall_velocity(int(i), tuple(float(v) for v in velocity))

    # ---- running ----------------------------------------------------------------------------
    def run(self, n: int, progress: bool | None = None, chunk: int = 20000, desc: str = "dem") -> None:
        """``step(n)`` in chunks, with a progress bar when ``progress`` (default: on a tty)."""
        if isinstance(n, bool) or not float(n).is_integer():
            raise _core.InputError(f"run: n must be a whole number of steps, got {n!r}")
        n = int(n)
        if n < 0:
            raise _core.InputError(f"run: n must be >= 0, got {n}")
        if int(chunk) < 1:
            raise _core.InputError(f"run: chunk must be >= 1, got {chunk}")
        show = isatty() if progress is None else progress
        bar = None
        if show:
            bar = tqdm(total=n, desc=desc, unit="step", unit_scale=True)
        vtk = getattr(self, "vtk", None)

        def one(k):
            self.step(k)
            if vtk is not None:
                vtk.maybe(self)

        try:
            step_in_chunks(n, chunk, lambda: self.steps_done, one, vtk,
                           after=None if bar is None else lambda k: bar.update(k))
        finally:
            if bar is not None:
                bar.close()

    def record_vtk(self, folder, every: int, prefix: str = "dem"):
        """Write VTK snapshots (``.vtu`` + a ``.pvd`` collection with the physical time, for
        ParaView) into ``folder`` every ``every`` steps of :meth:`run`; the state as it is now
        first. Returns the :class:`clumpcore.export.VTKRecorder` (``world.vtk``; None: off)."""
        self.vtk = VTKRecorder(folder, every, prefix)
        self.vtk.write(self)
        self.vtk.last = int(self.steps_done) // self.vtk.every
        return self.vtk

    def settle(self, ratio: float = 1e-4, max_steps: int = 10_000_000, chunk: int = 5000) -> int:
        """Step until the unbalanced-force ratio is below ``ratio``; returns the steps taken.
        Raises SimulationError if it never gets there."""
        if int(chunk) < 1:
            raise _core.InputError(f"settle: chunk must be >= 1, got {chunk}")
        taken = 0
        while taken < max_steps:
            self.step(chunk)
            taken += chunk
            if self.unbalanced_ratio() < ratio:
                return taken
        err = SimulationError(f"did not settle to an unbalanced ratio of {ratio} in {max_steps} "
                              f"steps (now {self.unbalanced_ratio():.3g})")
        err.body, err.step = -1, self.steps_done  # no single body is to blame
        raise err

    def history(self) -> dict[str, np.ndarray]:
        """Recorder samples (set ``record_every`` first): step, time, kinetic,
        unbalanced, coordination, wall_force (k × walls × 2), wall_moved (k × walls × 2),
        servo_stress (k × servos); with a split plane (``set_split``) also
        wall_force_above_mean (k × walls × 2: the part from bodies above it) and above_mass (k);
        with a measurement band (``set_band``) band_mean (k × 4: sxx, sxy, syx, syy in Pa)."""
        r = self.record()
        w = r["wall"]
        out = {"step": r["step"], "time": r["time"], "kinetic": r["kinetic"],
               "unbalanced": r["unbalanced"], "coordination": r["coordination"],
               "wall_force": w[:, :, 0:2], "wall_moved": w[:, :, 2:4],
               "wall_force_mean": r["wall_mean"], "servo_stress": r["servo_stress"]}
        if len(r["above_mass"]) == len(r["step"]) and len(r["step"]):
            out["wall_force_above_mean"], out["above_mass"] = r["wall_above_mean"], r["above_mass"]
        if len(r["band_mean"]) == len(r["step"]) and len(r["step"]):
            out["band_mean"] = r["band_mean"]
        return out

    def save_checkpoint(self, path, attrs: dict | None = None, arrays: dict | None = None) -> None:
        """Write the whole state to HDF5 (atomically: a temporary file renamed into place).
        ``attrs`` (JSON-able) and ``arrays`` (numpy) are the caller's own extra data."""
        save_checkpoint(self, path, attrs, arrays)


def step_in_chunks(n: int, chunk: int, steps_done, step, recorder=None, after=None) -> int:
    """Run ``n`` steps as ``step(k)`` calls of at most ``chunk`` steps, each ending on the next
    snapshot step of ``recorder`` (a VTKRecorder) where there is one; ``after(k)`` follows each
    call and stops the loop by returning True. ``steps_done()``: the world's step counter.
    Returns the steps run. The one stepping loop of the package (``World.run``, the shear test)."""
    done = 0
    while done < n:
        k = min(chunk, n - done)
        if recorder is not None:
            k = recorder.clip(steps_done(), k)
        step(k)
        done += k
        if after is not None and after(k):
            break
    return done


def save_checkpoint(world: "World", path, attrs: dict | None = None, arrays: dict | None = None) -> None:
    """See ``World.save_checkpoint``; the file is read back by ``load_checkpoint``."""
    state = world.get_state()
    with atomic_h5(path) as f:
        f.attrs["format"] = CHECKPOINT_FORMAT
        f.attrs["format_version"] = CHECKPOINT_VERSION
        f.attrs["generator"] = f"clumpcore {__version__}"
        f.attrs["density"] = world.density
        f.attrs["user"] = json.dumps(attrs or {}, sort_keys=True, default=json_default)
        g = f.create_group("world")
        for k, v in state.items():
            g.create_dataset(k, data=v, fletcher32=True)
        u = f.create_group("user")
        for k, v in (arrays or {}).items():
            u.create_dataset(k, data=np.asarray(v), fletcher32=True)
        seal_attrs(f)


def load_checkpoint(path) -> tuple["World", dict, dict]:
    """(world, attrs, arrays) from a checkpoint; the world continues bit-identically. A file
    that is not a checkpoint, of another format version, truncated or corrupt is refused with
    a ValueError naming the problem."""
    path = os.fspath(path)
    f = open_h5(path, "checkpoint")
    try:
        with f:
            if f.attrs.get("format") != CHECKPOINT_FORMAT:
                raise ValueError(f"{path}: not a clumpcore checkpoint (format {f.attrs.get('format')!r})")
            try:
                v = int(f.attrs.get("format_version", -1))
            except (TypeError, ValueError):
                v = f.attrs.get("format_version")
            if v != CHECKPOINT_VERSION:
                raise ValueError(f"{path}: checkpoint format version {v}, this clumpcore reads "
                                 f"version {CHECKPOINT_VERSION}")
            check_attrs(f, path, "checkpoint")
            state = {k: f["world"][k][()] for k in f["world"]}
            arrays = {k: f["user"][k][()] for k in f["user"]} if "user" in f else {}
            try:
                attrs = json.loads(f.attrs["user"])
            except (TypeError, ValueError, RecursionError) as e:
                raise ValueError(f"{path}: checkpoint attribute 'user' is not valid JSON ({e})") from None
            if not isinstance(attrs, dict):
                raise ValueError(f"{path}: checkpoint attribute 'user' is not a JSON table")
            density = float(f.attrs["density"])
    except ValueError as e:
        if str(e).startswith(path):
            raise
        raise ValueError(f"{path}: checkpoint is damaged ({e})") from None     # h5py's own
    except (OSError, KeyError, RuntimeError, TypeError, AttributeError) as e:
        raise ValueError(f"{path}: checkpoint is damaged ({e})") from None
    _check_state(path, state, density)
    w = World(density=density)
    try:
        w.set_state(state)
    except _core.InputError as e:
        raise ValueError(f"{path}: {e}") from None
    # overlaps deeper than the engine allows: a probe world evaluates the state's contacts afresh
    # (the loaded world keeps its own forces, so a resumed run stays bit-identical)
    probe = World(density=density)
    probe.set_state({**state, "forces_valid": np.zeros(1, np.int64)})
    try:
        probe.step(0)
    except _core.SimulationError as e:
        raise ValueError(f"{path}: the checkpoint's state is impossible: {e}") from None
    del probe
    crit = w.critical_step()
    if float(w.dt) > crit * (1 + 1e-9):
        raise ValueError(f"{path}: checkpoint time step {float(w.dt):.3g} s is above the critical step "
                         f"{crit:.3g} s of its own bodies and contacts (a damaged or edited file)")
    return w, attrs, arrays


def _check_state(path, state: dict, density: float) -> None:
    """Values a world needs, named: finite numbers (the split height and the band may be NaN: off), counters
    and sizes >= 0, radii, masses and inertias > 0, a positive density."""
    if not (math.isfinite(density) and density > 0):
        raise ValueError(f"{path}: checkpoint density {density!r} must be finite and > 0")
    for k, v in state.items():
        a = np.asarray(v)
        # NaN is "off" for the split plane and for the measurement band (its first value)
        if k == "band" and a.size and np.isnan(a.ravel()[0]):
            continue
        if a.dtype.kind == "f" and k != "split_y" and not np.isfinite(a).all():
            i = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
            raise ValueError(f"{path}: checkpoint field {k!r} holds a non-finite value at {i} ({a.ravel()[i]!r})")
        if a.dtype.kind in "iu" and k in ("step", "record_every", "record_acc_n", "rebuilds") and (a < 0).any():
            raise ValueError(f"{path}: checkpoint field {k!r} must be >= 0, got {a.ravel().tolist()}")
    for k in ("radius", "mass", "inertia", "size"):
        a = np.asarray(state.get(k, []), float)
        if a.size and not (a > 0).all():
            raise ValueError(f"{path}: checkpoint field {k!r} must be > 0 everywhere")
    dt = np.asarray(state.get("dt", [0.0]), float)
    if dt.size and not (dt >= 0).all():
        raise ValueError(f"{path}: checkpoint time step {dt.tolist()} must be >= 0")
    want = int(np.asarray(World().get_state()["format_version"]).ravel()[0])
    have = np.asarray(state.get("format_version", [-1])).ravel()
    if have.size != 1 or int(have[0]) != want:
        raise ValueError(f"{path}: checkpoint world state version {have.tolist()}, this clumpcore reads {want}")
    n_peb = np.asarray(state.get("radius", [])).size
    wc = np.asarray(state.get("wall_contacts", []))
    if wc.size and ((wc < 0).any() or (wc > n_peb).any()):
        raise ValueError(f"{path}: checkpoint field 'wall_contacts' must count 0..{n_peb} pebbles per wall, "
                         f"got up to {int(wc.max())}")


# ---- shared scenes (tests and benchmarks) --------------------------------------------------

def clump_circles(n_pebbles: int, length: float, rng: np.random.Generator) -> np.ndarray:
    """An elongated clump of ``n_pebbles`` overlapping circles along a gently curved spine,
    ``length`` long (m), radii varying ±30 % (a stand-in for library clumps in scenes)."""
    if n_pebbles < 1:
        raise _core.InputError("a clump needs at least one pebble")
    if n_pebbles == 1:
        return np.array([[0.0, 0.0, 0.5 * length]])
    s = np.linspace(-0.5, 0.5, n_pebbles)
    bend = rng.uniform(-0.15, 0.15)
    r0 = length / (n_pebbles + 1) * 1.2
    r = r0 * rng.uniform(0.7, 1.3, n_pebbles)
    x = s * (length - 2 * r0)
    y = bend * length * (s ** 2 - 1 / 12)
    return np.column_stack([x, y, r])


@dataclass
class Scene:
    world: World
    n_clumps: int
    n_pebbles: int
    width: float
    height: float


def rain_scene(n_clumps: int = 2500, pebbles: int = 8, size: float = 1e-3, seed: int = 0,
               aspect: float = 1.0, threads: int = 0, safety: float = 0.25,
               friction: float = 0.3, skin: float = 0.0) -> Scene:
    """Clumps on a jittered lattice in a box (each clump, at any rotation, fits its lattice
    cell): the scene the benchmark packs and runs (same layout in LAMMPS) and the tests check.
    ``size`` is each clump's length (m); ``aspect`` is the lattice's columns / rows."""
    rng = seeded(seed)
    pitch = 1.15 * size
    cols = max(1, int(round(np.sqrt(n_clumps * aspect))))
    rows = -(-n_clumps // cols)
    width = (cols + 1) * pitch
    height = (rows + 2) * pitch
    w = World(safety=safety, skin=skin, threads=threads)
    w.set_material("particle", friction=friction)
    w.set_material("wall", friction=friction)
    w.add_box(width, height)
    for i in range(n_clumps):
        c = clump_circles(pebbles, size, rng)
        x = pitch * (1 + i % cols) + rng.uniform(-0.05, 0.05) * size
        y = pitch * (1 + i // cols)
        w.add_clump(c, x, y, rng.uniform(0, np.pi))
    return Scene(w, n_clumps, w.n_pebbles, width, height)


def pack(world: World, g_boost: float = 100.0, ratio: float = 1e-3, chunk: int = 5000,
         max_steps: int = 3_000_000) -> int:
    """Pack a scene densely and quickly: fall and settle under ``g_boost`` × gravity with
    local damping, then bring gravity back in steps of 10 (settling each time) and remove
    the local damping. Returns the steps taken. Impact speeds grow with sqrt(g_boost): a
    larger boost can press small corner pebbles past ``max_overlap`` (a SimulationError)."""
    p = world.params
    g0, ld0 = p.gravity, p.local_damping
    taken = 0
    factor = g_boost
    while True:
        p.gravity = (g0[0] * factor, g0[1] * factor)
        p.local_damping = 0.7
        world.params = p
        taken += world.settle(ratio, max_steps - taken, chunk)
        if factor <= 1:
            break
        factor = max(1.0, factor / 10)
    p.gravity, p.local_damping = g0, ld0
    world.params = p
    return taken


def disc_scene(n: int, radius: float = 0.5e-3, seed: int = 0, spread: float = 0.2,
               threads: int = 0, friction: float = 0.3) -> Scene:
    """Discs (radii ± ``spread``) on a jittered lattice in a box: the disc fast path."""
    rng = seeded(seed)
    pitch = 2.3 * radius * (1 + spread)
    cols = max(1, int(np.sqrt(n)))
    rows = -(-n // cols)
    width, height = (cols + 1) * pitch, (rows + 2) * pitch
    w = World(threads=threads)
    w.set_material("particle", friction=friction)
    w.set_material("wall", friction=friction)
    w.add_box(width, height)
    for i in range(n):
        w.add_disc(pitch * (1 + i % cols), pitch * (1 + i // cols),
                   radius * rng.uniform(1 - spread, 1 + spread))
    return Scene(w, n, n, width, height)


def circles_of(world: World, body: int) -> np.ndarray:
    """World-frame circles (n × 3) of one body, from the pebble arrays."""
    owner = world.pebble_body
    sel = np.flatnonzero(owner == body)
    return np.column_stack([world.pebble_positions[sel], world.pebble_radii[sel]])

