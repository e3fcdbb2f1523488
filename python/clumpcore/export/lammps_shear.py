"""The direct shear test as a LAMMPS run: the same box, specimen, stages and parameters, for
boxes too big for one machine (LAMMPS runs under MPI) and to check our engine against another.

``to_lammps_shear(ds, folder)`` writes, from a DirectShear that has been placed (stage
"raining" before its first step), rained ("prepared") or consolidated ("consolidated"):

- ``shear.data``: every pebble a sphere (molecule = its clump; one-pebble bodies are discs, type
  3, integrated as discs) and the walls as rows of
  overlapping frozen spheres (type 2), laid on the outer side of each of our wall lines so that
  their surface is where our wall is;
- ``bodies.infile`` / ``masses.atoms``: each clump's exact-union mass, centre of mass and inertia
  (``fix rigid/small ... infile``), per-sphere masses summing to it;
- ``in.shear``: the stages still to do. Rain: ``rain_gravity`` × g on the clumps until the
  kinetic energy is below our end level (``fix halt``). Consolidation: the cap, a row of spheres
  that all get the same vertical force and no horizontal one (``fix setforce`` + ``fix
  aveforce``: a rigid plate that only translates vertically), is lowered onto the pile and
  carries a dead load σn·L·t (a dashpot on it holds it at our approach speed until it carries
  half the load, then settles it): LAMMPS has no servo
  wall, so the cap is a dead load, not our servo; it ends when the cap's mean speed is below
  1 % of the shear velocity. Shear: the friction of the shearing stage, the lower half's walls
  moved at our shear velocity (``fix move linear``), ``shear.out`` every ``record_every``
  steps: step, ux, uy (cap), T (on the upper half's walls and the cap, as ours), the lower
  half's force, P (on the cap).

Mapping (stated: LAMMPS's model is not ours): ``pair_style granular`` with the Hooke normal
model, one kn per pair of types (kn = E*·t for pebble pairs, ours for equal radii; 2·E*_w·t for
pebble-wall pairs), linear history tangential model kt = kn/κ, damping ∝ the pair's effective
mass (``damping mass_velocity``) with γn = 2β·sqrt(kn/m_eff) for two median clumps; wall
contacts a dashpot 2β·sqrt(kn_w·m) for a median clump (``damping velocity``: the wall and cap
spheres' own masses do not enter); the tangential damping scaled by sqrt(kt/kn). The cap
weighs a tenth of the specimen (ours is a massless servo wall). Wall spheres are bumpy (each row of spheres
spaced by its radius: dips of 13 % of it); a pebble in a dip touches two. ``read_shear_out``
reads the curves back; ``clumpcore.shear.analysis.peak`` gives φp and ψp from them.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .._io import write_text
from ..shear.protocol import GRAVITY, shear_velocity
from .common import mass_shares, number
from .lammps import contact_coefficients, write_rigid_infile

__all__ = ["to_lammps_shear", "read_shear_out"]


def _row(p0, p1, normal, r, spacing):
    """Sphere centres along the segment p0-p1, shifted by r along ``normal`` (unit, pointing
    away from the specimen), spaced by at most ``spacing``."""
    p0, p1, nrm = (np.asarray(v, float) for v in (p0, p1, normal))
    n = max(2, int(math.ceil(np.hypot(*(p1 - p0)) / spacing)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return p0 + t * (p1 - p0) + r * nrm


def to_lammps_shear(ds, folder, steps_max: int = 20_000_000, consolidate: bool = True,
                    shear_steps: int | None = None, cap_mass_fraction: float = 0.1) -> dict:
    """The rest of ``ds``'s test as a LAMMPS input in ``folder`` (see the module docstring).
    ``steps_max`` bounds the rain and the consolidation; the cap weighs ``cap_mass_fraction`` of
    the specimen; ``consolidate=False`` (from a
    consolidated test only) puts the dead load on and shears at once, and ``shear_steps`` cuts
    the shear short (both for timing the shear stage alone). Returns the numbers a comparison needs (velocity, dt, steps, F, ...)."""
    c, w, box = ds.cfg, ds.world, ds.box
    start = ds.stage
    if start == "raining" and w.steps_done > 0:
        raise ValueError("LAMMPS shear export: the rain has begun; export a placed, rained or consolidated test")
    if start not in ("raining", "prepared", "consolidated"):
        raise ValueError(f"LAMMPS shear export: the test is at stage {start!r}; export it placed, "
                         "rained ('prepared') or consolidated")
    folder = os.fspath(folder)
    os.makedirs(folder, exist_ok=True)
    w.step(0)
    pts, rad = np.asarray(w.pebble_positions, float), np.asarray(w.pebble_radii, float)
    body, local = np.asarray(w.pebble_body), np.asarray(w.pebble_local, float)
    pos, vel = np.asarray(w.positions, float), np.asarray(w.velocities, float)
    mass, inertia = np.asarray(w.masses, float), np.asarray(w.inertias, float)
    nb = w.n_bodies
    L, h2, top, plate = box.length, box.split, box.top, box.plate
    t = w.params.thickness
    sigma = c.sigma_kpa * 1e3
    F = sigma * L * t
    # wall spheres overlap (spaced by their radius), so nothing passes between them whatever its
    # size; their radius only sets the bumps (13 % of it): 5 % of d50
    d50 = ds.info.get("d50_mm", 1.0) * 1e-3
    rw = 0.05 * d50
    sp = rw
    # the side walls' rows stop a sphere radius short of the split, so that no sphere reaches
    # across it (the plates' rows, shifted by ∓rw, close the corners); the gap plates start
    # outside the side walls' rows, so that none of their spheres stands in the box
    lower = [_row((0, 0), (L, 0), (0, -1), rw, sp), _row((0, 0), (0, h2 - rw), (-1, 0), rw, sp),
             _row((L, 0), (L, h2 - rw), (1, 0), rw, sp), _row((-plate, h2), (-rw, h2), (0, -1), rw, sp)]
    upper = [_row((0, h2 + rw), (0, top), (-1, 0), rw, sp), _row((L, h2 + rw), (L, top), (1, 0), rw, sp),
             _row((L + rw, h2), (L + plate, h2), (0, 1), rw, sp)]
    y_cap = float(w.wall_points()[box.cap, 1]) if start == "consolidated" else top
    cap = _row((0, y_cap), (L, y_cap), (0, 1), rw, sp)
    lower, upper = np.vstack(lower), np.vstack(upper)
    reach = float(np.max(np.hypot(*(pts - pos[body, :2]).T) + rad))
    allp = np.vstack([pts, lower, upper, cap])
    lo = allp.min(0) - 4 * reach - [0.0, 0.0]
    hi = allp.max(0) + 4 * reach + [c.shear_fraction * L * 1.5, 0.0]
    n_p, n_l, n_u, n_c = len(pts), len(lower), len(upper), len(cap)
    ids = np.cumsum([0, n_p, n_l, n_u, n_c])
    # materials
    mp, mw = w.material("particle"), w.material("wall")
    m_med = float(np.median(mass))
    kn, kt, gn, _, knw, ktw, gnw, _ = contact_coefficients(mp, mw, t, m_med)
    xt, xtw = mp.beta_s / mp.beta_n * math.sqrt(1 / mp.kappa), mw.beta_s / mw.beta_n * math.sqrt(1 / mw.kappa)
    dens = w.density * t
    # discs (one-pebble bodies: LAMMPS's rigid bodies need two atoms) are type 3, plain spheres
    # integrated as discs (nve/sphere disc: I = m r²/2, ours)
    disc = np.bincount(body, minlength=nb) == 1
    ptype = np.where(disc[body], 3, 1)
    rows = [f"{i + 1} {ptype[i]} {number(pts[i, 0])} {number(pts[i, 1])} 0 {number(2 * rad[i])} {number(dens)} {body[i] + 1}"
            for i in range(n_p)]
    for k, p in enumerate(np.vstack([lower, upper, cap])):
        rows.append(f"{n_p + k + 1} 2 {number(p[0])} {number(p[1])} 0 {number(2 * rw)} {number(dens)} 0")
    data = ["clumpcore direct shear box", "", f"{len(rows)} atoms", "3 atom types", "0 bonds", "1 bond types", "",
            f"{number(lo[0])} {number(hi[0])} xlo xhi", f"{number(lo[1])} {number(hi[1])} ylo yhi",
            f"{number(-t / 2)} {number(t / 2)} zlo zhi", "", "Masses", "", "1 1.0", "2 1.0", "3 1.0", "", "Atoms # hybrid", "", *rows]
    write_text(os.path.join(folder, "shear.data"), "\n".join(data) + "\n")
    write_rigid_infile(os.path.join(folder, "bodies.infile"), np.flatnonzero(~disc), mass, pos, vel, inertia)
    first = np.searchsorted(body, np.arange(nb + 1))
    m_atom = np.concatenate([mass_shares(local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]], mass[b])
                             for b in range(nb)])
    # wall spheres do not move by forces (any mass); the cap's spheres share its mass
    m_cap = cap_mass_fraction * float(mass.sum())
    m_all = np.concatenate([m_atom, np.full(n_l + n_u, m_med), np.full(n_c, m_cap / n_c)])
    write_text(os.path.join(folder, "masses.atoms"),
                f"# atom-ID mass (kg)\n{len(m_all)}\n" + "\n".join(f"{i + 1} {number(m)}" for i, m in enumerate(m_all)) + "\n")
    # stages
    v = shear_velocity(c.inertial, sigma, c.density, c.band_d50) if "velocity" not in ds.info else ds.info["velocity"]
    dt = float(w.dt)
    total = int(math.ceil(c.shear_fraction * L / (v * dt)))
    every = max(1, total // c.samples)
    total = every * math.ceil(total / every)
    if shear_steps is not None:
        total = int(shear_steps)
    if not consolidate and start != "consolidated":
        raise ValueError("LAMMPS shear export: consolidate=False needs a consolidated test")
    H = c.box[1]
    g_rain = GRAVITY * c.rain_gravity
    ke_end = c.rain_energy * float(mass.sum()) * g_rain * 0.5 * H
    t_fall = math.sqrt(2 * max(top, 1e-9) / g_rain)
    skin = w.skin_used
    def pair(mu, muw):
        p = f"hooke {number(kn)} {number(gn)} tangential linear_history {number(kt)} {number(xt)} {number(mu)} damping mass_velocity"
        # wall contacts: a dashpot of its own (damping velocity), the wall's mass infinite
        q = (f"hooke {number(knw)} {number(gnw * m_med)} tangential linear_history {number(ktw)} {number(xtw)} {number(muw)} "
             "damping velocity")
        return [f"pair_coeff 1 1 {p}", f"pair_coeff 1 3 {p}", f"pair_coeff 3 3 {p}", f"pair_coeff 1 2 {q}",
                f"pair_coeff 2 3 {q}", f"pair_coeff 2 2 {q}"]
    mu_c = c.mu_consolidate
    deck = [
        "# clumpcore direct shear test for LAMMPS (clumpcore.shear.lammps.to_lammps_shear); SI units",
        f"# from stage {start}: {c.preset} {c.state}, scale {c.scale:g}, sigma_n {c.sigma_kpa:g} kPa, I {c.inertial:g}",
        "units si", "dimension 2", "atom_style hybrid sphere bond", "boundary f f p", "atom_modify map array",
        # ranks split the box along x (the column is taller than the specimen: a split in y
        # would leave one rank the whole pile), evened out by atom counts, again every 20,000 steps
        "processors * 1 1",
        f"comm_modify vel yes cutoff {number(2.5 * reach)}", "newton off", "read_data shear.data",
        "balance 1.0 shift x 20 1.0",
        "variable m atomfile masses.atoms", "set group all mass v_m",
        "group peb type 1 3", "group clumps type 1", "group discs type 3", f"group lower id {ids[1] + 1}:{ids[2]}", f"group upper id {ids[2] + 1}:{ids[3]}",
        f"group cap id {ids[3] + 1}:{ids[4]}",
        f"neighbor {number(max(skin, 0.2 * rw))} bin",
        "neigh_modify delay 0 every 1 check yes exclude molecule/intra peb exclude type 2 2",
        "pair_style granular", *pair(mu_c, mu_c),
        *(["fix bodies clumps rigid/small molecule infile bodies.infile"] if np.any(~disc) else []),
        *(["fix discs discs nve/sphere disc"] if np.any(disc) else []), "fix 2d all enforce2d",
        # rigid/small takes 3 degrees of freedom per sphere (2-D: two moves and a spin) where the
        # temperature counts 2: a negative count for boxes with few free spheres. The kinetic
        # energy (thermo ke, used below) does not depend on the count; keep it positive
        f"compute_modify thermo_temp extra/dof {-3 * n_p}",
        f"timestep {number(dt)}", "fix bal all balance 20000 1.05 shift x 20 1.05",
        "thermo_style custom step time ke", "thermo 10000", "thermo_modify flush yes",
        "variable ycap equal xcm(cap,y)", "variable vcap equal abs(vcm(cap,y))"]
    if start == "raining":
        deck += [f"# rain: {c.rain_gravity:g} g until KE < {c.rain_energy:g} M g H/2, after the fall",
                 f"fix grav peb gravity {number(g_rain)} vector 0 -1 0",
                 f"variable rained equal (ke<{number(ke_end)})*(time>{number(t_fall)})",
                 "fix rainend all halt 2000 v_rained > 0.5 error continue",
                 f"run {int(steps_max)}", "unfix rainend", "unfix grav",
                 "variable rainsteps equal step", 'print "RAIN_STEPS ${rainsteps}"']
    if start in ("raining", "prepared"):
        deck += ["# the cap lowered onto the pile",
                 f"variable dy equal bound(peb,ymax)+{number(float(rad.max()) + 2 * rw + 0.02 * d50)}-v_ycap",
                 "displace_atoms cap move 0 v_dy 0"]
    deck += [f"# consolidation under a dead load of sigma_n L t = {number(F)} N",
             f"fix grav peb gravity {number(GRAVITY)} vector 0 -1 0",
             "fix capnve cap nve", "fix capx cap setforce 0 NULL 0",
             f"fix load cap aveforce NULL {number(-F / n_c)} NULL",
             # while it comes down, a dashpot holds the cap at our approach speed (cap_approach)
             # until it carries half the load (over 2000 steps); the contacts' dashpots settle it
             f"fix capdamp cap viscous {number(F / max(c.cap_approach, c.cap_vmax) / n_c)}",
             "fix capf all ave/time 10 200 2000 f_load[2]",    # the cap's load over 2000 steps
             f"variable landed equal f_capf>{number(0.5 * F)}",
             "fix landend all halt 2000 v_landed > 0.5 error continue",
             f"run {int(steps_max)}", "unfix landend", "unfix capf", "unfix capdamp",
             "fix capv all ave/time 100 20 2000 v_vcap",
             f"variable settled equal (elapsed>10000)*(f_capv<{number(0.01 * v)})",
             *(["fix consend all halt 2000 v_settled > 0.5 error continue",
                f"run {int(steps_max)}", "unfix consend"] if consolidate else []),
             "variable h0 equal v_ycap", 'print "CONSOLIDATED_CAP ${h0}"',
             "variable s0 equal step", 'print "CONSOLIDATED_STEP ${s0}"',
             "# shear",
             *pair(c.friction_shear, c.friction_wall),
             f"fix mv lower move linear {number(v)} 0 0",
             "compute fu upper reduce sum fx", "compute fl lower reduce sum fx",
             "variable S0 equal ${s0}", "variable Y0 equal ${h0}",
             f"variable ux equal {number(v)}*(step-v_S0)*dt", "variable uy equal v_ycap-v_Y0",
             # the cap belongs to the upper half (as ours): T adds its horizontal force, which
             # setforce zeroes after summing it (f_capx[1]); P is the cap's contact force
             # before the load is added (f_load[2])
             "variable T equal c_fu+f_capx[1]", "variable Tl equal -c_fl", "variable P equal f_load[2]",
             f"fix rec all ave/time {every} 1 {every} v_ux v_uy v_T v_Tl v_P file shear.out format \" %.10g\"",
             f"run {total}", 'print "SHEAR_DONE"']
    write_text(os.path.join(folder, "in.shear"), "\n".join(deck) + "\n")
    return {"folder": folder, "start": start, "bodies": nb, "discs": int(disc.sum()), "pebbles": n_p, "wall_atoms": n_l + n_u, "cap_atoms": n_c,
            "velocity": v, "dt": dt, "shear_steps": total, "record_every": every, "dead_load_N": F,
            "wall_radius": rw, "kn": kn, "kn_wall": knw, "gamma_n": gn, "gamma_n_wall": gnw,
            "window": c.window_fraction * L}


def read_shear_out(path) -> dict:
    """The curves of ``shear.out`` (fix ave/time): step, ux, uy, T, T_lower, P as arrays."""
    rows = []
    with open(os.fspath(path)) as f:
        for ln in f:
            if ln.startswith("#") or not ln.strip():
                continue
            rows.append([float(x) for x in ln.split()])
    a = np.array(rows, float).reshape(-1, 6)
    return {k: a[:, i] for i, k in enumerate(("step", "ux", "uy", "T", "T_lower", "P"))}
