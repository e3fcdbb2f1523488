"""LIGGGHTS: clump templates as multisphere files and an insertion deck."""
from __future__ import annotations

import os

import numpy as np

from .._io import write_text
from .common import number


def _primes(n: int, above: int = 15_000_000) -> list:
    """n primes above ``above`` (LIGGGHTS wants prime seeds greater than 10,000)."""
    out, k = [], above + 1
    while len(out) < n:
        if k % 2 and all(k % d for d in range(3, int(k ** 0.5) + 1, 2)):
            out.append(k)
        k += 1
    return out


def specimen_templates(spec, density: float = 2650.0) -> list:
    """A specimen's particles as export templates: circles (m, about the centre of mass),
    exact-union mass and inertia about z for its thickness, count 1 each."""
    t = spec.thickness_mm * 1e-3
    return [{"circles": np.asarray(spec.circles[spec.offset[k]:spec.offset[k + 1]], float) * 1e-3,
             "mass": float(density * spec.area[k] * 1e-6 * t), "inertia": float(density * spec.polar[k] * 1e-12 * t),
             "count": 1} for k in range(spec.N)]


def to_liggghts(templates, folder, box, thickness: float = 1e-3, steps: int = 0, modulus: float = 5e8,
                poisson: float = 0.3, beta: float = 0.5, friction: float = 0.5, dt: float = 1e-7,
                gravity: float = 9.81, seed: int = 0, dump_every: int | None = None) -> dict:
    """Clump templates as a LIGGGHTS run (``in.liggghts`` and one ``templates/clump_<k>.multisphere``
    sphere file each): ``fix particletemplate/multisphere`` with the exact-union ``mass`` and
    ``inertia_tensor`` given (LIGGGHTS would otherwise integrate the sphere union by Monte Carlo,
    and a 3-D union of spheres is not a 2-D union of discs), the template's origin at our centre of
    mass; 2-D by the templates' fflag (no z motion) and tflag (rotation about z only); a
    ``particledistribution/discrete`` weighted by the templates' counts (as the mass fractions
    LIGGGHTS's weights are) and one ``insert/pack`` of
    their sum into the box (centres within 1 % of a body's reach of the plane z = 0, a reach inside 0 < x < L,
    0 < y < H; LIGGGHTS draws which template goes where, and
    places them itself: the mix, not the arrangement, is what LIGGGHTS takes). The run dumps each
    body's template type, mass, inertia and centre of mass (``bodies.dump``) and its spheres
    (``spheres.dump``) every ``dump_every`` steps (default: at the start and the end;
    ``read_dump`` reads them).

    ``templates``: dicts with circles (m, x y r about the centre of mass), mass (kg), inertia
    (about z, kg m²) and count (see ``specimen_templates``); a one-circle body is written as two
    coincident spheres (LIGGGHTS's multisphere needs two). Mapping: LIGGGHTS's Hooke model
    takes Young's modulus (``modulus``, our E*), a Poisson ratio and a restitution coefficient:
    e = exp(-πβ/sqrt(1-β²)) for our critical ratio β."""
    folder = os.fspath(folder)
    os.makedirs(os.path.join(folder, "templates"), exist_ok=True)
    if not templates:
        raise ValueError("LIGGGHTS export: no templates")
    L, H = (float(v) for v in box)
    if not (L > 0 and H > 0):
        raise ValueError(f"LIGGGHTS export: box must be > 0, got {box}")
    if not 0 <= beta < 1:
        raise ValueError(f"LIGGGHTS export: beta must be in [0, 1), got {beta}")
    e = float(np.exp(-np.pi * beta / np.sqrt(1 - beta ** 2)))
    reach = max(float(np.max(np.hypot(t["circles"][:, 0], t["circles"][:, 1]) + t["circles"][:, 2])) for t in templates)
    zhalf = max(2 * reach, thickness)
    seeds = _primes(len(templates) + 2, above=15_000_000 + 1000 * int(seed))
    total = sum(int(t["count"]) for t in templates)
    mass_total = sum(int(t["count"]) * float(t["mass"]) for t in templates)
    every = max(1, int(dump_every or steps or 1))
    deck = ["# clumpcore clump templates for LIGGGHTS (written by clumpcore.export.to_liggghts)",
            "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
            "communicate single vel yes", "units si",
            f"region domain block {number(-reach)} {number(L + reach)} {number(-reach)} {number(H + reach)} "
            f"{number(-zhalf)} {number(zhalf)} units box",
            "create_box 1 domain", f"neighbor {number(0.1 * reach)} bin", "neigh_modify delay 0",
            f"fix m1 all property/global youngsModulus peratomtype {number(modulus)}",
            f"fix m2 all property/global poissonsRatio peratomtype {number(poisson)}",
            f"fix m3 all property/global coefficientRestitution peratomtypepair 1 {number(e)}",
            f"fix m4 all property/global coefficientFriction peratomtypepair 1 {number(friction)}",
            "fix m5 all property/global characteristicVelocity scalar 1.0",
            "pair_style gran model hooke tangential history", "pair_coeff * *", f"timestep {number(dt)}",
            f"fix gravi all gravity {number(gravity)} vector 0.0 -1.0 0.0"]
    dist = []
    for k, t in enumerate(templates):
        c = np.asarray(t["circles"], float).reshape(-1, 3)
        if len(c) == 1:      # a multisphere template needs two spheres: a disc is given twice
            c = np.vstack([c, c])
        write_text(os.path.join(folder, "templates", f"clump_{k + 1}.multisphere"),
                    "\n".join(f"{number(x)} {number(y)} 0 {number(r)}" for x, y, r in c) + "\n")
        izz = float(t["inertia"])
        deck.append(f"fix tpl{k + 1} all particletemplate/multisphere {seeds[k]} atom_type 1 density constant 2650 "
                    f"nspheres {len(c)} ntry 100000 spheres file templates/clump_{k + 1}.multisphere scale 1 "
                    f"type {k + 1} mass {number(t['mass'])} inertia_tensor {number(izz / 2)} 0 0 {number(izz / 2)} 0 "
                    f"{number(izz)} use_density fflag on on off tflag off off on")
        dist += [f"tpl{k + 1}", number(int(t["count"]) * float(t["mass"]) / mass_total)]   # LIGGGHTS weighs by mass
    deck += [f"fix pdd all particledistribution/discrete {seeds[-2]} {len(templates)} {' '.join(dist)}",
             # centres within 1 % of a body's reach of the plane z = 0 (a thinner region defeats
             # LIGGGHTS's Monte Carlo region volume), and a reach inside the box
             f"region inbox block {number(reach)} {number(L - reach)} {number(reach)} {number(H - reach)} "
             f"{number(-1e-2 * reach)} {number(1e-2 * reach)} units box",
             f"fix ins all insert/pack seed {seeds[-1]} distributiontemplate pdd insert_every once "
             f"overlapcheck yes all_in no particles_in_region {total} region inbox",
             "fix integr all multisphere",
             "compute mt all multisphere property clumptype", "compute mm all multisphere property masstotal",
             "compute mi all multisphere property inertia", "compute mx all multisphere property xcm",
             f"dump bd all local {every} bodies.dump c_mt c_mm c_mi[1] c_mi[2] c_mi[3] c_mx[1] c_mx[2] c_mx[3]",
             'dump_modify bd format "' + " ".join(["%.17g"] * 8) + '"',
             f"dump sd all custom {every} spheres.dump id x y z radius",
             'dump_modify sd format "%d' + " %.17g" * 4 + '" sort id',
             "thermo 1000", f"run {max(1, int(steps))}", ""]
    write_text(os.path.join(folder, "in.liggghts"), "\n".join(deck))
    return {"folder": folder, "templates": len(templates), "bodies": total, "restitution": e, "steps": int(steps)}
