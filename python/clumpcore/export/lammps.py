"""LAMMPS: clump molecule templates, a scene as a data file and input deck (rigid/small), and
readers for what LAMMPS writes back."""
from __future__ import annotations

import math
import os

import numpy as np

from .._io import write_text
from .common import mass_shares, number, read_dump, scene_arrays


def contact_coefficients(mp, mw, thickness: float, m_med: float) -> tuple:
    """LAMMPS's Hooke coefficients for our materials (pebble-pebble ``mp``, pebble-wall ``mw``),
    the one place they are computed: kn = E*·t for pebble pairs (ours for equal radii), 2·E*_w·t
    for wall contacts, kt = kn/κ, and dashpots γ = 2β·sqrt(k/m) for two median clumps (pairs:
    m_eff = m_med/2) or one (walls). Returns (kn, kt, γn, γt, kn_w, kt_w, γn_w, γt_w)."""
    kn, knw = mp.modulus * thickness, 2 * mw.modulus * thickness
    kt, ktw = kn / mp.kappa, knw / mw.kappa
    gn, gt = 2 * mp.beta_n * math.sqrt(kn / (m_med / 2)), 2 * mp.beta_s * math.sqrt(kt / (m_med / 2))
    gnw, gtw = 2 * mw.beta_n * math.sqrt(knw / m_med), 2 * mw.beta_s * math.sqrt(ktw / m_med)
    return kn, kt, gn, gt, knw, ktw, gnw, gtw

def lammps_molecule(circles_m, mass: float, inertia_zz: float, path, comment: str = "clumpcore clump") -> None:
    """A LAMMPS molecule template of one clump: circles (x, y, r in m, about the centre of mass)
    as spheres, with the header lines ``mass``, ``com`` and ``inertia`` giving the exact-union
    values (LAMMPS would otherwise sum the member spheres and count their overlaps twice). In 2-D
    only Izz acts; Ixx = Iyy = Izz/2 (a plate's, for a disc exactly) keep the tensor valid."""
    c = np.asarray(circles_m, float).reshape(-1, 3)
    lines = [f"# {comment}", "", f"{len(c)} atoms", f"mass {number(mass)}", "com 0 0 0",
             f"inertia {number(inertia_zz / 2)} {number(inertia_zz / 2)} {number(inertia_zz)} 0 0 0", "", "Coords", ""]
    lines += [f"{i + 1} {number(x)} {number(y)} 0" for i, (x, y, _) in enumerate(c)]
    lines += ["", "Types", ""] + [f"{i + 1} 1" for i in range(len(c))]
    lines += ["", "Diameters", ""] + [f"{i + 1} {number(2 * r)}" for i, (_, _, r) in enumerate(c)]
    share = mass_shares(c[:, :2], c[:, 2], mass)      # per-sphere masses: the body's, centred on its COM
    lines += ["", "Masses", ""] + [f"{i + 1} {number(m)}" for i, m in enumerate(share)]
    write_text(path, "\n".join(lines) + "\n")


def read_lammps_molecule(path) -> dict:
    """circles (x, y, r), mass, com and inertia back from :func:`lammps_molecule` (round trip)."""
    with open(os.fspath(path)) as f:
        text = f.read().splitlines()
    out, sec, coords, diam = {}, None, {}, {}
    for line in text:
        s = line.split("#")[0].strip()
        if not s:
            continue
        w = s.split()
        if w[0] in ("Coords", "Types", "Diameters", "Masses"):
            sec = w[0]
            continue
        if sec is None:
            if len(w) == 2 and w[1] == "atoms":
                out["atoms"] = int(w[0])
            elif w[0] in ("mass", "com", "inertia"):
                vals = [float(v) for v in w[1:]]
                out[w[0]] = vals[0] if w[0] == "mass" else vals
        elif sec == "Coords":
            coords[int(w[0])] = (float(w[1]), float(w[2]))
        elif sec == "Diameters":
            diam[int(w[0])] = float(w[1])
    ids = sorted(coords)
    out["circles"] = np.array([[coords[i][0], coords[i][1], diam[i] / 2] for i in ids])
    return out


def write_rigid_infile(path, bodies, mass, pos, vel, inertia) -> None:
    """``fix rigid/small ... infile`` lines for the given body indices (molecule ID = index + 1):
    our exact-union mass, centre of mass, inertia (Ixx = Iyy = Izz/2) and velocities."""
    bodies = list(bodies)
    inf = ["# clumpcore: exact-union mass, centre of mass and inertia per body (molecule ID)", f"{len(bodies)}"]
    for b in bodies:
        izz = inertia[b]
        inf.append(" ".join([str(b + 1), number(mass[b]), number(pos[b, 0]), number(pos[b, 1]), "0",
                             number(izz / 2), number(izz / 2), number(izz), "0", "0", "0",
                             number(vel[b, 0]), number(vel[b, 1]), "0", "0", "0", number(izz * vel[b, 2]), "0", "0", "0"]))
    write_text(path, "\n".join(inf) + "\n")


def to_lammps(world, folder, steps: int = 0, thermo: int = 1000) -> dict:
    """A World as a LAMMPS run: ``clumps.data`` (every pebble a sphere, molecule = its body),
    ``bodies.infile`` (each body's exact-union mass, centre of mass and inertia, given to
    ``fix rigid/small ... infile`` so that LAMMPS does not sum the pebbles), one molecule
    template per body (``mol/body_<k>.txt``) and ``in.clumpcore``: 2-D, gran/hooke/history,
    fix rigid/small, enforce2d, gravity, the box as wall/gran planes, the same time step, and a
    ``compute rigid/local`` dump of every body (``bodies.dump``) at the first and last step.

    Mapping (stated because LAMMPS's model is not ours): LAMMPS has one kn per pair style, we
    have kn = E*·t·2 r_min/(r1+r2) per pebble pair: kn = E*·t (equal radii) is used; walls 2·E*_w·t;
    kt = kn/κ; LAMMPS's dashpots are m_eff·γ·v with one γ, so γn = 2βn·sqrt(kn/m_eff) for two
    median bodies (m_eff = m/2; walls: m) and γt likewise. Walls must be fixed, horizontal or
    vertical segments (an add_box); other walls are refused with their index."""
    folder = os.fspath(folder)
    os.makedirs(os.path.join(folder, "mol"), exist_ok=True)
    sc = scene_arrays(world, "LAMMPS")
    pts, rad, body, local, pos, vel = sc.pts, sc.rad, sc.body, sc.local, sc.pos, sc.vel
    mass, inertia, walls = sc.mass, sc.inertia, sc.walls
    xplanes = {v for axis, v in sc.planes if axis == 0}
    yplanes = {v for axis, v in sc.planes if axis == 1}
    if not xplanes and not yplanes:
        raise ValueError("LAMMPS export: the scene has no walls")
    t = world.params.thickness
    mp, mw = world.material("particle"), world.material("wall")
    m_med = float(np.median(mass))
    kn, kt, gn, gt, knw, ktw, gnw, gtw = contact_coefficients(mp, mw, t, m_med)
    reach = float(np.max(np.hypot(*(pts - pos[body, :2]).T) + rad))
    lo = np.minimum(pts.min(0), walls.reshape(-1, 2).min(0)) - 2 * reach
    hi = np.maximum(pts.max(0), walls.reshape(-1, 2).max(0)) + 2 * reach
    skin = world.skin_used        # the skin the engine uses (chosen at the step(0) of _scene)
    data = ["clumpcore scene", "", f"{len(rad)} atoms", "1 atom types", "0 bonds", "1 bond types", "",
            f"{number(lo[0])} {number(hi[0])} xlo xhi", f"{number(lo[1])} {number(hi[1])} ylo yhi",
            f"{number(-t / 2)} {number(t / 2)} zlo zhi", "", "Masses", "", "1 1.0", "", "Atoms # hybrid", ""]
    # hybrid sphere bond: id type x y z diameter density molecule; the density gives each sphere a
    # mass (pair damping uses the rigid body's, from the infile)
    dens = world.density * t
    data += [f"{i + 1} 1 {number(pts[i, 0])} {number(pts[i, 1])} 0 {number(2 * rad[i])} {number(dens)} {body[i] + 1}"
             for i in range(len(rad))]
    write_text(os.path.join(folder, "clumps.data"), "\n".join(data) + "\n")
    write_rigid_infile(os.path.join(folder, "bodies.infile"), range(world.n_bodies), mass, pos, vel, inertia)
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    # per-sphere masses that sum to each body's mass with their centre at its centre of mass, so
    # that LAMMPS's per-atom gravity gives the right weight and no torque
    atom_mass = np.concatenate([mass_shares(local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]], mass[b])
                                for b in range(world.n_bodies)])
    write_text(os.path.join(folder, "masses.atoms"),
                f"# atom-ID mass (kg)\n{len(atom_mass)}\n" + "\n".join(f"{i + 1} {number(m)}" for i, m in enumerate(atom_mass)) + "\n")
    for b in range(world.n_bodies):
        circ = np.column_stack([local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]]])
        lammps_molecule(circ, mass[b], inertia[b], os.path.join(folder, "mol", f"body_{b + 1}.txt"),
                        comment=f"clumpcore body {b}")
    xs, ys = sorted(xplanes), sorted(yplanes)
    wall_fixes = []
    if xs:
        wall_fixes.append(f"fix xwalls all wall/gran hooke/history {number(knw)} {number(ktw)} {number(gnw)} {number(gtw)} "
                          f"{number(mw.friction)} 1 xplane {number(xs[0])} {number(xs[-1]) if len(xs) > 1 else 'NULL'}")
    if ys:
        wall_fixes.append(f"fix ywalls all wall/gran hooke/history {number(knw)} {number(ktw)} {number(gnw)} {number(gtw)} "
                          f"{number(mw.friction)} 1 yplane {number(ys[0])} {number(ys[-1]) if len(ys) > 1 else 'NULL'}")
    g = world.params.gravity
    gmag = float(np.hypot(*g))
    deck = [
        "# clumpcore scene for LAMMPS (written by clumpcore.export.to_lammps)",
        "units si", "dimension 2", "atom_style hybrid sphere bond", "boundary f f p", "atom_modify map array",
        f"comm_modify vel yes cutoff {number(2.5 * reach)}", "newton off", "read_data clumps.data",
        "variable m atomfile masses.atoms", "set group all mass v_m",
        f"neighbor {number(skin)} bin", "neigh_modify delay 0 every 1 check yes exclude molecule/intra all",
        f"pair_style gran/hooke/history {number(kn)} {number(kt)} {number(gn)} {number(gt)} {number(mp.friction)} 1",
        "pair_coeff * *", *wall_fixes,
        (f"fix grav all gravity {number(gmag)} vector {number(g[0] / gmag)} {number(g[1] / gmag)} 0" if gmag > 0 else ""),
        "fix bodies all rigid/small molecule infile bodies.infile", "fix 2d all enforce2d",
        f"timestep {number(world.dt)}",
        "compute rb all rigid/local bodies mol mass x y vx vy inertiax inertiay inertiaz",
        f"dump rbd all local {max(1, int(steps))} bodies.dump c_rb[1] c_rb[2] c_rb[3] c_rb[4] c_rb[5] c_rb[6] c_rb[7] c_rb[8] c_rb[9]",
        "dump_modify rbd format float %.17g",
        "thermo_style custom step time", f"thermo {max(1, int(thermo))}", f"run {int(steps)}", ""]
    write_text(os.path.join(folder, "in.clumpcore"), "\n".join(line for line in deck if line != "") + "\n")
    return {"folder": folder, "bodies": world.n_bodies, "pebbles": world.n_pebbles, "kn": kn, "kn_wall": knw,
            "gamma_n": gn, "gamma_n_wall": gnw, "steps": int(steps)}


def read_lammps_bodies_dump(path) -> list:
    """[{step, rows}] from the ``compute rigid/local`` dump of :func:`to_lammps`: each row the
    body's molecule ID (our body index + 1), mass, x, y, vx, vy and principal inertias, by ID."""
    return [{"step": f["step"], "rows": f["rows"][np.argsort(f["rows"][:, 0])] if len(f["rows"]) else f["rows"]}
            for f in read_dump(path)]
