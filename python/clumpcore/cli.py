"""Command line: ``clumpcore measure | clump | library | specimen | shear | study | export | demo``.
User errors print one line, never a traceback."""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys

import numpy as np
from .specimen import PRESETS

__all__ = ["main"]


def _write_csv_atomic(path: str, rows: list) -> None:
    """Write rows (dicts) to CSV through a temporary file renamed into place."""
    from ._io import atomic_output

    if not rows:
        raise ValueError("no grain was measured; nothing to write")
    keys = list(rows[0].keys())
    with atomic_output(path, ".csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v))
                        for k, v in r.items()})


def _reason_class(why: str) -> str:
    """The kind of a rejection reason (its text up to the first number or colon)."""
    import re

    return re.split(r"[:(0-9]", str(why), maxsplit=1)[0].strip() or str(why)


def _writable_parent(path: str, what: str) -> None:
    """The nearest existing folder above ``path`` must be a writable folder."""
    d = os.path.abspath(path)
    while not os.path.exists(d):
        d = os.path.dirname(d)
    if not os.path.isdir(d):
        raise ValueError(f"{what}: {d} is a file, so {path} cannot be created")
    if not os.access(d, os.W_OK | os.X_OK):
        raise PermissionError(f"{what}: cannot write in {d} (permission denied)")


def check_output_file(path: str, what: str) -> None:
    """Before long work: an output file must not be a folder, and its folder must be writable."""
    if os.path.isdir(path):
        raise ValueError(f"{what}: {path} is a folder, not a file")
    _writable_parent(os.path.dirname(os.path.abspath(path)), what)


def check_output_dir(path: str, what: str) -> None:
    """Before long work: an output folder must be a folder (or creatable) and writable."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{what}: {path} exists and is not a folder")
    _writable_parent(path, what)


def _params_from_args(a):
    from .shape import params

    kw = {}
    for name in ("loess_span", "max_dev", "max_dev_px", "inside_factor", "min_window_px"):
        v = getattr(a, name, None)
        if v is not None:
            kw[name] = v
    kw.update(_param_overrides(a))
    return params(**kw)


def _param_overrides(a) -> dict:
    """The --param NAME=VALUE items as keyword arguments of clumpcore.params()."""
    kw = {}
    for item in getattr(a, "param", None) or []:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise ValueError(f"--param takes NAME=VALUE, got {item!r}")
        try:
            kw[name.strip()] = float(value)
        except ValueError:
            kw[name.strip()] = value.strip()   # corner_method
    return kw


def _add_param_args(p):
    g = p.add_argument_group("roundness parameters (defaults in clumpcore.params())")
    g.add_argument("--loess-span", dest="loess_span", type=float)
    g.add_argument("--min-window-px", dest="min_window_px", type=float)
    g.add_argument("--max-dev", dest="max_dev", type=float)
    g.add_argument("--max-dev-px", dest="max_dev_px", type=float)
    g.add_argument("--inside-factor", dest="inside_factor", type=float)
    g.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="any roundness parameter (README table), e.g. --param corner_softness=0; repeatable")


def _read_inputs(a, what: str):
    """Grains of the command's paths; each skipped grain is reported on stderr."""
    from .image import read_grains

    gs = read_grains(a.paths, kind=a.kind, min_area=a.min_area, strict=getattr(a, "strict", False),
                     split_merged=getattr(a, "split_merged", False), edge_margin=a.edge_margin, pattern=a.glob)
    for src, lab, why in gs.skipped:
        print(f"skipped {os.path.basename(src)}{'' if lab < 0 else f'#{lab}'}: {why}", file=sys.stderr)
    for g in gs.merged:
        print(f"flagged {g.key}: looks like {g.lobes} touching grains joined by a narrow neck "
              "(measured as one; --split-merged cuts such grains apart)", file=sys.stderr)
    if not gs.grains:
        raise ValueError(f"no grain to {what} in the input (see the skipped lines above)")
    return gs


def cmd_measure(a) -> int:
    from .plots import plot_distribution, plot_measurement
    from .shape import measure_many

    if a.pixel_size_mm is not None and not (math.isfinite(a.pixel_size_mm) and a.pixel_size_mm > 0):
        raise ValueError(f"--pixel-size-mm must be > 0, got {a.pixel_size_mm}")
    if a.csv:
        check_output_file(a.csv, "--csv")
    if a.plot:
        check_output_dir(a.plot, "--plot")
    gs = _read_inputs(a, "measure")
    ms, errors = measure_many(gs.grains, _params_from_args(a), threads=a.threads, warn_resolution=False)
    for i, src, lab, msg in errors:
        print(f"failed {os.path.basename(src)}#{lab}: {msg}", file=sys.stderr)
    from .shape import resolution_warning

    w = resolution_warning(ms)
    if w:
        print(f"warning: {w}", file=sys.stderr)
    good = [m for m in ms if m is not None]
    if not good:
        raise ValueError(f"none of the {len(gs.grains)} grains could be measured (see the failed lines above)")
    rows = [m.row(a.pixel_size_mm) for m in good]
    if a.csv:
        _write_csv_atomic(a.csv, rows)
    if a.plot:
        from tqdm.auto import tqdm

        os.makedirs(a.plot, exist_ok=True)
        for g, m in tqdm(list(zip(gs.grains, ms)), desc="plot", unit="grain",
                         disable=not sys.stderr.isatty()):
            if m is None:
                continue
            name = f"{os.path.splitext(os.path.basename(g.source))[0]}_{g.label:04d}.png"
            plot_measurement(m, g.outline, os.path.join(a.plot, name))
        plot_distribution(good, os.path.join(a.plot, "distribution.png"))
    R = np.array([m.R for m in good])
    S = np.array([m.S for m in good])
    defined = R[np.isfinite(R)]
    summary = {"grains": len(good), "skipped": len(gs.skipped), "failed": len(errors),
               "R_mean": float(defined.mean()) if len(defined) else None,
               "R_std": float(defined.std()) if len(defined) else None,
               "R_undefined": int(np.isnan(R).sum()),
               "S_mean": float(S.mean()), "S_std": float(S.std())}
    if a.pixel_size_mm is not None:
        d = np.array([r["d_mm"] for r in rows])
        summary.update(pixel_size_mm=a.pixel_size_mm, d_mm_median=float(np.median(d)),
                       d_mm_range=[float(d.min()), float(d.max())])
    print(json.dumps(summary, allow_nan=False))
    return 0


def cmd_demo(a) -> int:
    """The pipeline on built-in defaults: analytic example grains measured (against their exact
    values) and clumped, a small synthetic library built, an IB specimen drawn from it, and its
    largest clumps settled in a box by the DEM engine."""
    from .image import grains_from_mask
    from .plots import plot_measurement
    from .shape import measure
    from .synthetic import example_grains, rasterize

    check_output_dir(a.out, "--out")
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for i, (shape, dpx) in enumerate(example_grains()):
        img = rasterize(shape, dpx)
        g = grains_from_mask(img > 0, source=f"example:{shape.name}").grains[0]
        g.label = i
        m = measure(g)
        plot_measurement(m, g.outline, os.path.join(a.out, f"example_{i:02d}.png"),
                         title=f"{shape.name}: R={m.R:.3f} (exact {shape.R:.3f}), S={m.S:.3f}")
        row = m.row()
        row.update(shape=shape.name, diameter_px=dpx, R_exact=shape.R)
        rows.append(row)
        print(f"{shape.name:26s} d={dpx:4d}px  R={m.R:.3f} exact={shape.R:.3f}  S={m.S:.3f}  "
              f"corners={m.n_corners}")
    _write_csv_atomic(os.path.join(a.out, "examples.csv"), rows)
    print(f"wrote {len(rows)} rows to {os.path.join(a.out, 'examples.csv')} and pictures to {a.out}/")
    if a.quick:
        return 0

    # the rest of the pipeline on built-in defaults: clumps, a small library, a specimen
    from .clump import make_clump
    from .library import ClumpLibrary
    from .plots import plot_clump, plot_library_map, plot_specimen
    from .specimen import compare, make_specimen, preset

    for i, (shape, dpx) in enumerate(example_grains()[:4]):
        g = grains_from_mask(rasterize(shape, dpx) > 0).grains[0]
        c = make_clump(g)
        plot_clump(c, os.path.join(a.out, f"clump_{i:02d}.png"), g.outline)
        print(f"clump of {shape.name:22s}: {c.n_c:3d} circles ({c.n_corner} corner), AR {c.ar:.3f}, "
              f"R {c.R_grain:.2f} -> {c.R:.2f}, S {c.S_grain:.2f} -> {c.S:.2f}")
    lib_path = os.path.join(a.out, "demo_library.h5")
    lib = ClumpLibrary.build(lib_path, synthetic=a.synthetic, targeted=a.synthetic, seed=0)
    plot_library_map(lib, os.path.join(a.out, "library_map.png"))
    print(f"library: {len(lib)} clumps in {lib_path} ({100 * lib.coverage():.1f} % of the R-S map)")
    psd, shp, _ = preset("IB")
    import warnings

    # the demo library is small on purpose: its sparseness is reported below, not warned about
    warnings.filterwarnings("ignore", message="the library is sparse")
    spec = make_specimen(lib, psd, shp, vessel_mm=(40, 20), porosity=0.2, seed=0)
    spec.save(os.path.join(a.out, "demo_specimen.h5"))
    plot_specimen(spec, psd, shp, os.path.join(a.out, "specimen.png"),
                  title=f"IB sand, 40 x 20 mm vessel: {spec.N} particles")
    ks = compare(spec, psd, shp)
    print(f"specimen: IB sand in a 40 x 20 mm vessel, {spec.N} particles; KS size {ks['ks_size_by_volume']:.3f}, "
          f"R {ks['ks_R_by_number']:.3f}, S {ks['ks_S_by_number']:.3f} (small library: "
          f"{100 * spec.info['empty_mass']:.0f} % of the R-S target moved {spec.info['mean_shift']:.3f} on average)")
    lib.close()

    # DEM: the specimen's 80 largest clumps settled under gravity in a box
    import numpy as np

    from . import dem
    from .plots import plot_world

    big = np.argsort(-spec.d, kind="stable")[:80]
    width = 12 * float(spec.d[big].max()) * 1e-3
    w = dem.World()
    w.set_material("particle", friction=0.3)
    w.set_material("wall", friction=0.3)
    w.add_specimen(spec, width, select=big, seed=0)
    w.add_box(width, float(w.positions[:, 1].max()) + float(spec.d.max()) * 1e-3)
    steps = dem.pack(w, ratio=1e-4)
    weight = float(w.masses.sum()) * 9.81
    plot_world(w, os.path.join(a.out, "dem_packed.png"))
    print(f"dem: {w.n_bodies} clumps ({w.n_pebbles} pebbles) packed in {steps} steps of {w.dt:.3g} s; "
          f"{w.contacts()} contacts, Z = {w.coordination():.2f}; wall reactions / weight = "
          f"{-float(w.wall_forces()[:, 1].sum()) / weight:.5f}")
    if a.shear_scale <= 0:
        return 0

    # a small direct shear test of IB sand (dense) drawn from the demo library
    from .shear import ShearConfig, run_test

    cfg = ShearConfig(preset="IB", state="dense", scale=a.shear_scale, shear_fraction=a.shear_fraction, seed=0)
    shear_out = os.path.join(a.out, "shear")
    if os.path.isdir(os.path.join(shear_out, "checkpoints")):
        import shutil

        shutil.rmtree(os.path.join(shear_out, "checkpoints"))
    ds = run_test(cfg, out=shear_out, library=lib_path)
    r = ds.result
    print(f"direct shear: IB dense in a {cfg.box[0] * 1e3:.0f} x {cfg.box[1] * 1e3:.1f} mm box, {r.N} clumps, "
          f"n = {r.n_consolidated:.3f} at {cfg.sigma_kpa:g} kPa; phi_p = {r.phi_p:.1f} deg, psi_p = {r.psi_p:.1f} deg "
          f"(I = {r.inertial_reached:.2g}; {sum(r.wall_s.values()):.0f} s); {shear_out}/shear_curves.png")
    return 0


def cmd_clump(a) -> int:
    """Clump every grain of the inputs; one JSON line per clump, pictures on request."""
    from .clump import make_clump
    from .plots import plot_clump
    from .shape import params

    rp = params(**_param_overrides(a))   # (--max-dev here is the clump's, not the roundness one)
    gs = _read_inputs(a, "clump")
    if a.label is not None:
        gs.grains = [g for g in gs.grains if g.label == a.label]
        if not gs.grains:
            why = [r for _, lab, r in gs.skipped if lab == a.label]
            raise ValueError(f"no grain labelled {a.label} in the input" + (f": it was skipped ({why[0]})" if why else
                             " (labels are the component numbers of `clumpcore measure`, or a label image's values)"))
    failed = []
    for i, g in enumerate(gs.grains):
        try:
            c = make_clump(g, ar=a.ar, max_dev=a.max_dev or None, roundness=rp)
        except (ValueError, RuntimeError) as e:
            if a.strict:
                raise
            failed.append((g, e))
            print(f"failed {os.path.basename(g.source)}#{g.label}: {e}", file=sys.stderr)
            continue
        print(json.dumps({"source": g.source, "label": g.label, "n_c": c.n_c, "n_corner": c.n_corner,
                          "ar": round(c.ar, 5), "hausdorff": round(c.hausdorff, 5),
                          "R_grain": c.R_grain, "S_grain": c.S_grain, "R": c.R, "S": c.S}))
        if a.plot:
            path = a.plot if len(gs.grains) == 1 else f"{os.path.splitext(a.plot)[0]}_{i:04d}.png"
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            plot_clump(c, path, g.outline)
    if failed:
        print(f"{len(failed)} of {len(gs.grains)} grains could not be clumped (listed above)", file=sys.stderr)
        if len(failed) == len(gs.grains):
            return 1
    return 0


def default_data_dir():
    """../shared/data/grains beside the checkout, when present (the real grains)."""
    here = os.path.dirname(os.path.abspath(__file__))
    for up in (3, 4):
        d = os.path.join(here, *[".."] * up, "shared", "data", "grains")
        if os.path.isdir(d):
            return os.path.normpath(d)
    return None


def cmd_library(a) -> int:
    from .library import ClumpLibrary
    from .shape import params
    from .plots import plot_library_gallery, plot_library_histograms, plot_library_map

    if a.action == "build":
        sources = a.sources
        if a.default:
            d = default_data_dir()
            sources = [d] if d else []
            if not a.synthetic and not a.targeted:   # the default size: ~100,000 clumps
                a.synthetic, a.targeted = 50_000, 50_000
            print(f"default library: {a.synthetic} synthetic + {a.targeted} targeted grains, seed {a.seed}, "
                  f"real grains from {d or '(none: data folder absent)'}", file=sys.stderr)
        check_output_file(a.path, "library path")
        executor, client = None, None
        if a.scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise ValueError("--scheduler needs Dask: pip install 'dask[distributed]'") from None
            try:
                client = Client(a.scheduler, timeout=a.scheduler_timeout)
            except (OSError, TimeoutError) as e:
                raise ValueError(f"--scheduler {a.scheduler}: cannot reach the Dask scheduler ({e})") from None
            executor = client.get_executor()
            print(f"building on the Dask cluster at {a.scheduler} "
                  f"({len(client.scheduler_info()['workers'])} workers)", file=sys.stderr)
        try:
            lib = ClumpLibrary.build(a.path, sources=sources, synthetic=a.synthetic, targeted=a.targeted,
                                     seed=a.seed, ar=a.ar, chunk=a.chunk, min_area=a.min_area, kind=a.kind,
                                     edge_margin=a.edge_margin, pattern=a.glob, min_d_px=a.min_d_px,
                                     shape_check=a.shape_check, executor=executor,
                                     roundness=params(**_param_overrides(a)))
        finally:
            if client is not None:
                client.close()
        rej = lib.rejected()
        if lib.shape_measured():
            miss = lib.shape_misses()
            print(f"{len(miss)} of {lib.shape_measured()} clumps measured miss their grain's R or S by more than "
                  f"the shape guard's tolerance (recorded: R_clump, S_clump; --shape-check reject leaves them "
                  f"out)", file=sys.stderr)
        if rej:
            from collections import Counter

            why = Counter(_reason_class(r[2]) for r in rej)
            print(f"{len(rej)} grains left out: " + "; ".join(f"{n} {k}" for k, n in why.most_common()) +
                  f" (every one with its reason: clumpcore library info {a.path} --rejected)", file=sys.stderr)
        if a.default:
            from .shear.run import extend_for_presets

            lib.close()
            extend_for_presets(a.path)
            lib = ClumpLibrary.open(a.path)
        print(json.dumps({"path": a.path, "clumps": len(lib), "rejected": len(lib.rejected()),
                          "coverage_R0.1-0.9_S0.2-1.0": round(lib.coverage(), 4),
                          "bytes": os.path.getsize(a.path)}))
        return 0
    if a.action == "extend":
        from .shear.run import extend_for_presets
        from .specimen import preset

        if a.out and a.out != a.path:
            import shutil

            shutil.copyfile(a.path, a.out + ".tmp-copy")
            os.replace(a.out + ".tmp-copy", a.out)
        target = a.out or a.path
        rep = {}
        for name in a.preset or [n for n in PRESETS if not PRESETS[n].get("discs")]:
            _, shape, _ = preset(name)
            if shape is None:
                raise ValueError(f"preset {name} is made of discs; it needs no library")
            rep[name] = ClumpLibrary.extend(target, shape, per_cell=a.per_cell, seed=a.seed, name=name,
                                            max_grains=a.max_grains)
        print(json.dumps({"path": target, **{k: {"clumps_added": v["clumps_added"],
                                                  "empty_mass": [round(v["before"]["empty_mass"], 4),
                                                                 round(v["after"]["empty_mass"], 4)],
                                                  "mean_shift": [round(v["before"]["mean_shift"], 4),
                                                                 round(v["after"]["mean_shift"], 4)]}
                                              for k, v in rep.items()}}))
        return 0
    lib = ClumpLibrary.open(a.path)
    if a.action == "info":
        if a.rejected:
            for src, lab, why in lib.rejected():
                print(json.dumps({"source": src, "label": lab, "reason": why}))
            return 0
        if a.preset:
            from .sampling import supply
            from .specimen import preset

            out = {}
            for name in a.preset:
                _, shape, _ = preset(name)
                if shape is not None:
                    out[name] = {k: (round(v, 4) if isinstance(v, float) else
                                     [round(x, 4) for x in v] if isinstance(v, list) else v)
                                 for k, v in supply(lib.counts(), shape).items()}
            print(json.dumps({"path": a.path, "supply": out}))
            return 0
        n_c = lib.n_c
        print(json.dumps({"path": a.path, "clumps": len(lib), "locations": int((lib.counts() > 0).sum()),
                          "coverage_R0.1-0.9_S0.2-1.0": round(lib.coverage(), 4),
                          "n_c_median": float(np.median(n_c)) if len(n_c) else None,
                          "R_range": [float(lib.R.min()), float(lib.R.max())] if len(lib) else None,
                          "S_range": [float(lib.S.min()), float(lib.S.max())] if len(lib) else None,
                          "rejected": len(lib.rejected()), "shape_measured": lib.shape_measured(),
                          "shape_misses": int(len(lib.shape_misses())),
                          "format_version": int(lib.attrs["format_version"]),
                          "created": str(lib.attrs["created"])}))
        return 0
    check_output_dir(a.out, "--out")
    os.makedirs(a.out, exist_ok=True)
    plot_library_map(lib, os.path.join(a.out, "library_map.png"))
    plot_library_histograms(lib, os.path.join(a.out, "library_histograms.png"))
    plot_library_gallery(lib, os.path.join(a.out, "library_gallery.png"))
    print(f"wrote library_map.png, library_histograms.png, library_gallery.png to {a.out}/")
    return 0


def cmd_specimen(a) -> int:
    from .library import ClumpLibrary
    from .plots import plot_specimen
    from .psd import RosinRammler
    from .sampling import ShapeDistribution
    from .specimen import compare, make_specimen, preset

    psd, shape, extra = preset(a.preset) if a.preset else (None, None, {})
    soil = None
    if a.from_grains:
        from .specimen import from_grains

        if a.preset or a.D is not None or a.lam is not None or a.mean is not None:
            raise ValueError("--from-grains makes the size and shape distributions: leave out --preset, "
                             "--D, --lam and --mean")
        if a.pixel_size_mm is None:
            raise ValueError("--from-grains needs --pixel-size-mm (the size of one pixel in mm)")
        soil = from_grains(a.from_grains, a.pixel_size_mm, psd=a.psd, shape=a.shape, kind=a.kind,
                           edge_margin=a.edge_margin, pattern=a.glob)
        psd, shape = soil.psd, soil.shape
        print(json.dumps({"from_grains": soil.report}, default=float), file=sys.stderr)
    elif a.shear:
        raise ValueError("--shear runs on a specimen made --from-grains (for the presets use `clumpcore shear`)")
    if a.D is not None or a.lam is not None:
        if a.D is None or a.lam is None:
            raise ValueError("give both --D and --lam (or a --preset)")
        psd = RosinRammler(a.D, a.lam)
    if psd is None:
        raise ValueError("give a --preset, --D and --lam, or --from-grains for the size distribution")
    if a.mean is not None:
        shape = ShapeDistribution(tuple(a.mean), ((a.cov[0], a.cov[1]), (a.cov[1], a.cov[2])))
    if a.shear:
        return _shear_from_grains(a, soil)
    if shape is not None and a.library is None:
        raise ValueError("a specimen of clumps needs a library: give its path")
    check_output_file(a.out, "--out")
    lib = ClumpLibrary.open(a.library) if shape is not None else None
    spec = make_specimen(lib, psd, shape, vessel_mm=(a.width_mm, a.height_mm), porosity=a.porosity,
                         seed=a.seed, d_cut_mm=a.d_cut_mm if a.d_cut_mm is not None else extra.get("d_cut_mm"))
    spec.save(a.out)
    if a.plot:
        plot_specimen(spec, psd, shape, a.plot)
    print(json.dumps({"out": a.out, "N": spec.N, **compare(spec, psd, shape),
                      **{k: v for k, v in spec.info.items() if k in ("empty_mass", "empty_policy", "dropped_fines_fraction")}}))
    return 0


def _shear_from_grains(a, soil) -> int:
    """Direct shear on a specimen drawn for the (scaled) box from a soil measured on images."""
    from .library import ClumpLibrary
    from .shear import DirectShear, ShearConfig
    from .shear.run import open_default_library
    from .specimen import compare, make_specimen

    check_output_dir(a.shear, "--shear")
    cfg = ShearConfig(preset="from-grains", state=a.state, scale=a.scale, seed=a.seed, porosity=a.porosity)
    L, H = (v * cfg.scale for v in cfg.box_mm)
    lib = ClumpLibrary.open(a.library) if a.library else open_default_library()
    with lib:
        spec = make_specimen(lib, soil.psd, soil.shape, vessel_mm=(L, H), porosity=cfg.porosity,
                             seed=cfg.seed, d_cut_mm=a.d_cut_mm)
    if spec.N == 0:
        raise ValueError(f"the {L:.3g} x {H:.3g} mm box holds no particle of these grains (raise --scale, "
                         "or check --pixel-size-mm)")
    spec.info["from_grains"] = soil.report
    os.makedirs(a.shear, exist_ok=True)
    spec.save(os.path.join(a.shear, "specimen.h5"))
    ds = DirectShear(spec, cfg, a.shear, psd=soil.psd)
    ds.run()
    r = ds.result
    print(json.dumps({"out": a.shear, "N": spec.N, **compare(spec, soil.psd, soil.shape),
                      "phi_p": round(r.phi_p, 2), "psi_p": round(r.psi_p, 2), "n": round(r.n_consolidated, 4),
                      "wall_s": {k: round(v, 1) for k, v in r.wall_s.items()}}))
    return 0


def _shear_status(a) -> int:
    """--status: where the test in --out stands (its newest checkpoint, read only); while
    shearing or sheared, the curves so far in --out/status_curves.png."""
    from .shear import DirectShear

    if a.resume:
        raise ValueError("--status only reads the test: leave out --resume")
    ds = DirectShear.resume(a.out, progress=False)
    st = ds.status()
    if ds.curves and ds.result is not None:
        from .plots import plot_shear_curves

        where = "provisional" if st["stage"] == "shearing" else "final"
        path = os.path.join(a.out, "status_curves.png")
        cfg = ds.cfg
        plot_shear_curves(ds, path, label=f"{cfg.preset} {cfg.state}, scale {cfg.scale:g}: {where}, "
                                          f"ux {st['shear']['ux_mm']:.2f} of {st['shear']['ux_target_mm']:.2f} mm",
                          ux_max_mm=st["shear"]["ux_target_mm"])
        st["picture"] = path
    print(json.dumps(st, default=float))
    return 0


def cmd_shear(a) -> int:
    """A direct shear test of a preset soil (or its continuation with --resume)."""
    from .shear import ShearConfig, run_test

    if a.status:
        return _shear_status(a)
    check_output_dir(a.out, "--out")
    if a.resume:
        ds = run_test(None, out=a.out, resume=True, threads=a.threads)
    else:
        if os.path.exists(os.path.join(a.out, "checkpoints")) and not a.force:
            raise ValueError(f"{a.out} already holds a test: --resume it, or --force to start again")
        if a.force and os.path.isdir(os.path.join(a.out, "checkpoints")):
            import shutil

            shutil.rmtree(os.path.join(a.out, "checkpoints"))
        kw = dict(preset=a.preset, state=a.state, scale=a.scale, sigma_kpa=a.sigma_kpa, inertial=a.inertial,
                  seed=a.seed, mass_floor=a.mass_floor, shear_fraction=a.shear_fraction, threads=a.threads or 0)
        for name in ("d_cut_mm", "safety", "wall_safety", "friction_shear", "friction_wall",
                     "friction_side", "friction_consolidate", "samples", "vtk_every", "checkpoints",
                     "prep_checkpoint_steps", "small_ar", "small_d50", "disc_rs"):
            if getattr(a, name) is not None:
                kw[name] = getattr(a, name)
        cfg = ShearConfig(**kw)
        os.makedirs(a.out, exist_ok=True)
        ds = run_test(cfg, out=a.out, library=a.library)
    r = ds.result
    print(json.dumps({"out": a.out, "phi_p": round(r.phi_p, 2), "psi_p": round(r.psi_p, 2),
                      "n": round(r.n_consolidated, 4), "height_mm": round(r.height_mm, 3), "N": r.N,
                      "I": round(r.inertial_reached, 6), "wall_s": {k: round(v, 1) for k, v in r.wall_s.items()}}))
    return 0


def cmd_study(a) -> int:
    """The paper's parametric studies (resumable)."""
    from .study import run_study

    if a.status:
        if a.resume or a.report_only or a.only:
            raise ValueError("--status only reads the study: leave out --resume, --report-only and --only")
        from .study import study_status

        print(json.dumps(study_status(a.out), default=float))
        return 0
    over = {}
    for name in ("inertial", "mass_floor", "threads", "safety", "d_cut_mm", "small_ar", "small_d50", "disc_rs"):
        if getattr(a, name, None) is not None:
            over[name] = getattr(a, name)
    check_output_dir(a.out, "--out")
    if a.report_only and not a.resume:
        raise ValueError("--report-only works on an existing study: add --resume")
    s = run_study(a.out, scale=a.scale, seeds=a.seeds, soils=a.soils, library=a.library, resume=a.resume,
                  overrides=over, run_tests=not a.report_only, only=a.only)
    print(json.dumps({"out": a.out, "tests_done": s["tests_done"], "tests_failed": s["tests_failed"],
                      "soils": {k: {q: (None if v[q]["mean"] is None else round(v[q]["mean"], 3))
                                    for q in ("n", "phi_p", "psi_p")} for k, v in s["soils"].items()}}))
    return 0

EXPORT_FORMATS = ("lammps", "yade", "liggghts", "pfc", "csv", "json", "vtk")


def _export_source(path: str):
    """('scene', World) for a checkpoint, ('specimen', Specimen) or ('library', ClumpLibrary)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a readable HDF5 file ({e})") from None
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    if fmt == "clumpcore-checkpoint":
        from .dem import load_checkpoint

        world, attrs, _ = load_checkpoint(path)
        if "stage" in attrs and "config" in attrs:     # a direct shear test's checkpoint
            return "shear", world
        return "scene", world
    if fmt == "clumpcore-specimen":
        from .specimen import Specimen

        return "specimen", Specimen.load(path)
    from .library import ClumpLibrary

    try:
        return "library", ClumpLibrary.open(path)
    except ValueError:
        raise ValueError(f"{path}: neither a checkpoint, a specimen nor a clump library (format {fmt!r})") from None


def _library_templates(lib, a) -> list:
    """Templates (SI, about the centre of mass) of the chosen library records at size --d-mm."""
    from ._core import union_properties

    if a.keys:
        idx = [lib.index(k) for k in a.keys]
    elif a.window:
        idx = [int(k) for k in lib.rect(*a.window)]
    else:
        raise ValueError("exporting from a library needs --keys or --window R_MIN R_MAX S_MIN S_MAX")
    if not idx:
        raise ValueError(f"no clump of {lib.path} in the R-S window {a.window}")
    if len(idx) > a.max_clumps:
        raise ValueError(f"{len(idx)} clumps chosen, more than --max-clumps {a.max_clumps}")
    k, t = a.d_mm * 1e-3, a.thickness_mm * 1e-3
    out = []
    for i in idx:
        rec = lib.record(i)
        c = np.asarray(rec.circles, float) * k
        area, cx, cy, polar = union_properties(c)
        out.append({"name": rec.key, "circles": c - [cx, cy, 0.0], "mass": a.density * area * t,
                    "inertia": a.density * polar * t, "count": 1})
    return out


def _scene_templates(world) -> tuple[list, tuple]:
    """One template per body of a World (its pebbles about its centre of mass, the engine's mass
    and inertia) and the walls' bounding box (L, H)."""
    pts, rad, body = (np.asarray(v) for v in (world.pebble_positions, world.pebble_radii, world.pebble_body))
    pos, m, inertia = (np.asarray(v, float) for v in (world.positions, world.masses, world.inertias))
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    temps = [{"name": f"b{b}", "circles": np.column_stack([pts[first[b]:first[b + 1]] - pos[b, :2], rad[first[b]:first[b + 1]]]),
              "mass": float(m[b]), "inertia": float(inertia[b]), "count": 1} for b in range(world.n_bodies)]
    wp = np.asarray(world.wall_points(), float).reshape(-1, 2)
    if not len(wp):
        raise ValueError("the scene has no walls to take a box from")
    lo, hi = wp.min(0), wp.max(0)
    return temps, (float(hi[0] - lo[0]), float(hi[1] - lo[1]))


def cmd_export(a) -> int:
    """A checkpoint (a scene), a specimen or library records in another DEM code's format."""
    from . import export as ex

    check_output_dir(a.out, "--out")
    kind, src = _export_source(a.source)
    os.makedirs(a.out, exist_ok=True)
    f, out = a.format, a.out
    info = {"format": f, "source": a.source, "kind": kind, "out": out}
    if kind == "shear" and f == "lammps":
        # the test's stages still to do, as a LAMMPS run (the box, the dead-load cap, shear.out)
        from .shear.lammps import to_lammps_shear
        from .shear.protocol import DirectShear

        info.update(to_lammps_shear(DirectShear.from_checkpoint(a.source, progress=False), out))
        return _print_export(info)
    if kind == "shear":
        kind = info["kind"] = "scene"
    if kind == "scene":
        w = src
        w.step(0)
        if f == "lammps":
            info.update(ex.to_lammps(w, out, steps=a.steps))
        elif f == "yade":
            info.update(ex.to_yade(w, out, steps=a.steps))
        elif f == "pfc":
            info.update(ex.to_pfc(w, out, dim=a.dim, steps=a.steps))
        elif f == "liggghts":
            temps, box = _scene_templates(w)
            info.update(ex.to_liggghts(temps, out, box, thickness=w.params.thickness, steps=a.steps, dt=w.dt))
        elif f == "csv":
            ex.world_to_csv(w, os.path.join(out, "scene.csv"))
        elif f == "json":
            ex.world_to_json(w, os.path.join(out, "scene.json"))
        elif f == "vtk":
            ex.write_vtu(w, os.path.join(out, "scene.vtu"))
    else:
        if f in ("yade", "vtk"):
            raise ValueError(f"{f} exports a scene (a checkpoint); a {kind} has no placements: "
                             "export its templates as lammps, liggghts, pfc, csv or json")
        if kind == "specimen":
            if f == "csv":
                ex.specimen_to_csv(src, os.path.join(out, "specimen.csv"))
                return _print_export(info)
            if f == "json":
                ex.specimen_to_json(src, os.path.join(out, "specimen.json"), density=a.density)
                return _print_export(info)
            temps = ex.specimen_templates(src, density=a.density)
            for k, tp in enumerate(temps):
                tp["name"] = src.keys[k]
            t = src.thickness_mm * 1e-3
        else:
            temps = _library_templates(src, a)
            t = a.thickness_mm * 1e-3
        if f == "lammps":
            os.makedirs(os.path.join(out, "mol"), exist_ok=True)
            for k, tp in enumerate(temps):
                ex.lammps_molecule(tp["circles"], tp["mass"], tp["inertia"], os.path.join(out, "mol", f"clump_{k + 1}.txt"),
                                   comment=f"clumpcore {tp['name']}")
        elif f == "pfc":
            info.update(ex.to_pfc(temps, out, dim=a.dim))
        elif f == "liggghts":
            if not a.box:
                raise ValueError("a LIGGGHTS export of templates needs the box to insert them into: --box L_MM H_MM")
            info.update(ex.to_liggghts(temps, out, (a.box[0] * 1e-3, a.box[1] * 1e-3), thickness=t, steps=a.steps))
        elif f in ("csv", "json"):
            rows = [(tp["name"], *c) for tp in temps for c in tp["circles"]]
            if f == "csv":
                ex._write_rows(os.path.join(out, "clumps.csv"), ["key", "x", "y", "r"], rows)
            else:
                doc = {"format": "clumpcore-templates", "units": "SI", "thickness_m": t,
                       "clumps": [{"key": tp["name"], "circles": np.asarray(tp["circles"]).tolist(), "mass_kg": tp["mass"],
                                   "inertia_kg_m2": tp["inertia"]} for tp in temps]}
                ex._write_text(os.path.join(out, "clumps.json"), json.dumps(doc))
        info["templates"] = len(temps)
        if kind == "library":
            src.close()
    return _print_export(info)


def _print_export(info: dict) -> int:
    print(json.dumps({k: v for k, v in info.items() if isinstance(v, (str, int, float))}))
    return 0


def _image_args(p) -> None:
    """The options of every command that reads grain images."""
    from .image import EDGE_MARGIN

    p.add_argument("--edge-margin", dest="edge_margin", type=int, default=EDGE_MARGIN,
                   help="px of clearance a grain needs from the image edge or a mask's frame (nearer: cut, skipped)")
    p.add_argument("--glob", help="in folders, read only files matching this pattern, e.g. '*_mask.tif'")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="clumpcore", description="soil grain images to DEM clumps")
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure", help="measure d, S and R of grains in images/GeoJSON/folders")
    m.add_argument("paths", nargs="+")
    m.add_argument("--csv", help="write the table here (atomically)")
    m.add_argument("--plot", metavar="DIR", help="write one picture per grain into DIR")
    m.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    m.add_argument("--pixel-size-mm", dest="pixel_size_mm", type=float,
                   help="mm per pixel: adds d_mm, r_ins_mm, corner_r_mm ... to the CSV and summary")
    _image_args(m)
    m.add_argument("--min-area", dest="min_area", type=float, default=100.0, help="pixels")
    m.add_argument("--threads", type=int, default=0, help="0: all cores")
    m.add_argument("--strict", action="store_true", help="stop at the first unreadable file")
    m.add_argument("--split-merged", action="store_true",
                   help="cut grains that look like touching grains (narrow necks) apart before measuring")
    _add_param_args(m)
    m.set_defaults(func=cmd_measure)
    c = sub.add_parser("clump", help="turn grains into corner-preserving clumps")
    c.add_argument("paths", nargs="+")
    c.add_argument("--ar", type=float, default=0.995, help="target clump area / grain area")
    c.add_argument("--max-dev", dest="max_dev", type=float, default=0.0,
                   help="also stop at this Hausdorff deviation (units of d); 0: off")
    c.add_argument("--plot", help="picture path (one grain) or prefix (several)")
    c.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    c.add_argument("--label", type=int, help="clump only the grain with this label (a component of a mask, a label value)")
    _image_args(c)
    c.add_argument("--min-area", dest="min_area", type=float, default=100.0)
    c.add_argument("--strict", action="store_true", help="stop at the first unreadable file or failed grain")
    c.add_argument("--split-merged", action="store_true", help="cut likely touching grains apart first")
    c.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="any roundness parameter (README table); repeatable")
    c.set_defaults(func=cmd_clump)
    lb = sub.add_parser("library", help="build, inspect or draw a clump library (HDF5)")
    lsub = lb.add_subparsers(dest="action", required=True)
    b = lsub.add_parser("build", help="build a library (resumable: rerun after an interruption)")
    b.add_argument("path")
    b.add_argument("sources", nargs="*", help="real grain files or folders")
    b.add_argument("--synthetic", type=int, default=0, help="random synthetic grains")
    b.add_argument("--scheduler", metavar="ADDRESS",
                   help="build on a Dask distributed cluster (e.g. tcp://host:8786) instead of local processes")
    b.add_argument("--scheduler-timeout", dest="scheduler_timeout", type=float, default=30.0,
                   help="seconds to wait for the scheduler")
    b.add_argument("--targeted", type=int, default=0, help="more synthetic grains aimed at empty map cells")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--ar", type=float, default=0.995)
    b.add_argument("--chunk", type=int, default=64)
    b.add_argument("--min-area", type=float, default=2000.0,
                   help="real grains under this many pixels are left out")
    b.add_argument("--min-d-px", dest="min_d_px", type=float, default=None,
                   help="real grains smaller across (equal-area diameter) are left out, their roundness "
                        "unreliable (default R_MIN_D_PX = 120; 0 keeps them)")
    b.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    _image_args(b)
    b.add_argument("--shape-check", dest="shape_check", nargs="?", const="reject", default="record",
                   choices=["record", "reject", "off"],
                   help="record (default): measure each clump's own R and S and file them; reject (the bare "
                        "flag): leave out clumps whose own R or S misses the grain's after the shape guard's "
                        "retries; off: file unmeasured (fastest)")
    b.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="any roundness parameter (README table); repeatable")
    b.add_argument("--default", action="store_true",
                   help="the default library: 50,000 uniform + 50,000 targeted synthetic grains (seed 0) "
                        "plus the real grains of ../shared/data/grains when present")
    i = lsub.add_parser("info")
    i.add_argument("path")
    i.add_argument("--rejected", action="store_true", help="list every grain left out, with its reason")
    i.add_argument("--preset", action="append", choices=list(PRESETS),
                   help="report how well the library supplies this soil's R-S distribution (repeatable)")
    ex = lsub.add_parser("extend", help="add grains aimed at the R-S locations a soil needs but finds empty")
    ex.add_argument("path")
    ex.add_argument("--preset", action="append", choices=list(PRESETS),
                    help="soil to extend for (repeatable; default: every non-disc preset)")
    ex.add_argument("--out", help="write the extended library here (default: replace PATH atomically)")
    ex.add_argument("--per-cell", type=int, default=3, help="clumps wanted at every location the soil needs")
    ex.add_argument("--max-grains", type=int, default=20_000, help="at most this many new grains per soil")
    ex.add_argument("--seed", type=int, default=0)
    pl = lsub.add_parser("plot")
    pl.add_argument("path")
    pl.add_argument("--out", default="out/library")
    lb.set_defaults(func=cmd_library)
    sp = sub.add_parser("specimen", help="draw a virtual specimen from a library")
    sp.add_argument("library", nargs="?", help="clump library (not needed for discs)")
    sp.add_argument("--preset", choices=list(PRESETS))
    sp.add_argument("--D", type=float, help="Rosin-Rammler D (mm)")
    sp.add_argument("--lam", type=float, help="Rosin-Rammler lambda")
    sp.add_argument("--mean", type=float, nargs=2, metavar=("R", "S"))
    sp.add_argument("--cov", type=float, nargs=3, metavar=("RR", "RS", "SS"), default=(0.0193, -0.0019, 0.0293))
    sp.add_argument("--width-mm", dest="width_mm", type=float, default=100.0)
    sp.add_argument("--height-mm", dest="height_mm", type=float, default=48.0)
    sp.add_argument("--porosity", type=float, default=0.2)
    sp.add_argument("--d-cut-mm", dest="d_cut_mm", type=float)
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--out", default="specimen.h5")
    sp.add_argument("--plot")
    sp.add_argument("--from-grains", nargs="+", metavar="PATH",
                    help="measure these grain images/GeoJSON/folders and draw a specimen of that soil")
    sp.add_argument("--pixel-size-mm", type=float, help="size of one pixel of the grain images (mm)")
    sp.add_argument("--psd", choices=["fit", "measured"], default="fit",
                    help="sizes: Rosin-Rammler fitted to the area-weighted curve, or the curve itself")
    sp.add_argument("--shape", choices=["gaussian", "empirical"], default="gaussian",
                    help="(R, S): the fitted 2-D Gaussian, or the measured pairs")
    sp.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    _image_args(sp)
    sp.add_argument("--shear", metavar="DIR", help="run the direct shear test on it (box at --scale) into DIR")
    sp.add_argument("--scale", type=float, default=0.3, help="box scale for --shear")
    sp.add_argument("--state", choices=["dense", "loose"], default="dense", help="for --shear")
    sp.set_defaults(func=cmd_specimen)
    sh = sub.add_parser("shear", help="a 2D DEM direct shear test: rain, consolidate, shear; phi_p and psi_p")
    sh.add_argument("--preset", default="IB", choices=list(PRESETS), help="soil preset (the paper's soils)")
    sh.add_argument("--state", default="dense", choices=["dense", "loose"])
    sh.add_argument("--library", help="clump library (default: the cached default library, built once)")
    sh.add_argument("--scale", type=float, default=0.3, help="box scale (1: the paper's 100 x 48 mm box)")
    sh.add_argument("--sigma-kpa", dest="sigma_kpa", type=float, default=100.0)
    sh.add_argument("--inertial", type=float, default=1e-3, help="target inertial number (sets the velocity)")
    sh.add_argument("--seed", type=int, default=0)
    sh.add_argument("--mass-floor", dest="mass_floor", type=float, default=0.5,
                    help="bodies lighter than a disc of this x d50 weigh as much (0: off)")
    sh.add_argument("--d-cut-mm", dest="d_cut_mm", type=float, help="drop fines below this size")
    sh.add_argument("--small-ar", dest="small_ar", type=float,
                    help="clumps smaller than --small-d50 x d50 keep only the circles reaching this AR")
    sh.add_argument("--small-d50", dest="small_d50", type=float, help="size below which --small-ar applies, in d50 (0.5)")
    sh.add_argument("--disc-rs", dest="disc_rs", type=float,
                    help="grains whose R and S are both at least this become discs of the same area")
    sh.add_argument("--shear-fraction", dest="shear_fraction", type=float, default=0.1,
                    help="shear displacement / box length")
    sh.add_argument("--safety", type=float, help="time step / critical step of pebble contacts")
    sh.add_argument("--wall-safety", dest="wall_safety", type=float, help="... of wall contacts")
    sh.add_argument("--friction-shear", dest="friction_shear", type=float)
    sh.add_argument("--friction-wall", dest="friction_wall", type=float)
    sh.add_argument("--friction-side", dest="friction_side", type=float,
                    help="friction of the four side walls while shearing (default: --friction-wall)")
    sh.add_argument("--friction-consolidate", dest="friction_consolidate", type=float)
    sh.add_argument("--samples", type=int, help="recorder samples over the shear")
    sh.add_argument("--vtk-every", dest="vtk_every", type=int,
                    help="write VTK snapshots (DIR/vtk/shear.pvd, for ParaView) every so many steps")
    sh.add_argument("--checkpoints", type=int, help="checkpoints during the shear (default 10)")
    sh.add_argument("--prep-checkpoint-steps", dest="prep_checkpoint_steps", type=int,
                    help="checkpoint raining and consolidation every so many steps (default 100000; 0: none)")
    sh.add_argument("--threads", type=int, default=None,
                    help="0: all cores (the default; with --resume: the test's own setting)")
    sh.add_argument("--out", required=True)
    sh.add_argument("--resume", action="store_true", help="continue the test in --out from its newest checkpoint")
    sh.add_argument("--force", action="store_true", help="start again even if --out holds a test")
    sh.add_argument("--status", action="store_true",
                    help="where the test in --out stands, from its newest checkpoint, without running it "
                         "(stage, steps, time, time left; provisional phi_p and psi_p while shearing)")
    sh.set_defaults(func=cmd_shear)
    st = sub.add_parser("study", help="the paper's parametric studies (roundness, sphericity, gradation)")
    st.add_argument("which", choices=["paper"], help="which study: the paper's Table 1 soils")
    st.add_argument("--out", required=True, help="study folder (summary, figures, report, one folder per test)")
    st.add_argument("--scale", type=float, default=0.3, help="box scale (1: the paper's 100 x 48 mm)")
    st.add_argument("--seeds", type=int, default=3)
    st.add_argument("--soils", nargs="+", choices=list(PRESETS), help="a subset of the soils")
    st.add_argument("--only", nargs="+", choices=list(PRESETS),
                    help="run (or continue) only these soils' tests this time; the plan, summary and "
                         "report still cover every soil of the study")
    st.add_argument("--library", help="clump library (default: the cached default library, extended)")
    st.add_argument("--resume", action="store_true", help="continue the study in --out")
    st.add_argument("--status", action="store_true",
                    help="where the study in --out stands, running nothing: each test done, failed, "
                         "under way (its stage, provisional phi_p) or not started")
    st.add_argument("--report-only", action="store_true",
                    help="with --resume: run nothing, write the summary, figures and report of the tests done")
    st.add_argument("--inertial", type=float)
    st.add_argument("--mass-floor", type=float)
    st.add_argument("--safety", type=float)
    st.add_argument("--d-cut-mm", type=float)
    st.add_argument("--small-ar", type=float, help="as for shear: small clumps cut to this AR")
    st.add_argument("--small-d50", type=float, help="as for shear: the size below which --small-ar applies, in d50")
    st.add_argument("--disc-rs", type=float, help="as for shear: grains with R and S at least this become discs")
    st.add_argument("--threads", type=int)
    st.set_defaults(func=cmd_study)
    ex = sub.add_parser("export", help="a checkpoint, specimen or library records for LAMMPS, YADE, LIGGGHTS, "
                                       "PFC, CSV/JSON or ParaView (VTK)")
    ex.add_argument("format", choices=EXPORT_FORMATS)
    ex.add_argument("source", help="a DEM checkpoint (.h5: the scene), a specimen (.h5) or a clump library (.h5)")
    ex.add_argument("--out", required=True, help="folder to write into")
    ex.add_argument("--steps", type=int, default=0, help="steps the exported run takes (scene formats)")
    ex.add_argument("--dim", type=int, default=2, choices=[2, 3], help="PFC2D or PFC3D")
    ex.add_argument("--keys", nargs="+", help="library records by key RL_SL_id")
    ex.add_argument("--window", type=float, nargs=4, metavar=("R_MIN", "R_MAX", "S_MIN", "S_MAX"),
                    help="library records in an R-S window")
    ex.add_argument("--max-clumps", dest="max_clumps", type=int, default=10000)
    ex.add_argument("--d-mm", dest="d_mm", type=float, default=1.0, help="size library records are scaled to")
    ex.add_argument("--thickness-mm", dest="thickness_mm", type=float, default=1.0)
    ex.add_argument("--density", type=float, default=2650.0)
    ex.add_argument("--box", type=float, nargs=2, metavar=("L_MM", "H_MM"), help="LIGGGHTS insertion box")
    ex.set_defaults(func=cmd_export)
    d = sub.add_parser("demo", help="the main job on built-in defaults: example grains measured and "
                                     "clumped, a small library, a specimen drawn from it")
    d.add_argument("--out", default="out/demo")
    d.add_argument("--synthetic", type=int, default=600, help="library size of the demo (x2 with targeted)")
    d.add_argument("--quick", action="store_true", help="measure the example grains only")
    d.add_argument("--shear-scale", dest="shear_scale", type=float, default=0.15,
                   help="box scale of the closing direct shear test (0: skip it)")
    d.add_argument("--shear-fraction", dest="shear_fraction", type=float, default=0.1,
                   help="shear displacement / box length of that test")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    try:
        return a.func(a)
    except (ValueError, OSError, RuntimeError, KeyError, OverflowError) as e:
        # OSError covers missing, unwritable and full outputs (PermissionError, IsADirectoryError,
        # FileExistsError, ENOSPC): one line naming the problem, no traceback
        msg = str(e) if not isinstance(e, KeyError) else str(e.args[0]) if e.args else "key error"
        print(f"clumpcore {a.cmd}: error: {msg}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"clumpcore {a.cmd}: error: out of memory (the job is too large for this machine)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"clumpcore {a.cmd}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        from .shear import TestStopped

        if not isinstance(e, TestStopped):
            raise
        print(f"clumpcore {a.cmd}: {e}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
