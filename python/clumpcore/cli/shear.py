"""``clumpcore shear`` and ``clumpcore study``: direct shear tests and the paper's study."""
from __future__ import annotations

import json
import os
import shutil

from ..plots import (
    plot_shear_curves,
)
from ..settings import given
from ..shear import DirectShear, ShearConfig, run_test
from ..study import run_study, study_status
from .common import check_output_dir, dask_executor
from .options import STUDY_OWN


def _shear_status(a) -> int:
    """--status: where the test in --out stands (its newest checkpoint, read only); while
    shearing or sheared, the curves so far in --out/status_curves.png."""
    if a.resume:
        raise ValueError("--status only reads the test: leave out --resume")
    ds = DirectShear.resume(a.out, progress=False)
    st = ds.status()
    if ds.curves and ds.result is not None:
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
    if a.status:
        return _shear_status(a)
    check_output_dir(a.out, "--out")
    if a.resume:
        ds = run_test(None, out=a.out, resume=True, threads=a.threads)
    else:
        ck = os.path.join(a.out, "checkpoints")
        # a test is there when a checkpoint is (a folder left empty, by a full disk say, is not one)
        held = os.path.isdir(ck) and any(n.endswith(".h5") for n in os.listdir(ck))
        if held and not a.force:
            raise ValueError(f"{a.out} already holds a test: --resume it, or --force to start again")
        if a.force and os.path.isdir(os.path.join(a.out, "checkpoints")):
            shutil.rmtree(os.path.join(a.out, "checkpoints"))
        cfg = ShearConfig(preset=a.preset, **given(a, ShearConfig))
        os.makedirs(a.out, exist_ok=True)
        ds = run_test(cfg, out=a.out, library=a.library)
    r = ds.result
    print(json.dumps({"out": a.out, **r.summary(), "height_mm": round(r.height_mm, 3), "N": r.N,
                      "I": round(r.inertial_reached, 6), "wall_s": {k: round(v, 1) for k, v in r.wall_s.items()}}))
    return 0


def cmd_study(a) -> int:
    """The paper's parametric studies (resumable)."""
    if a.status:
        if a.resume or a.report_only or a.only:
            raise ValueError("--status only reads the study: leave out --resume, --report-only and --only")

        print(json.dumps(study_status(a.out), default=float))
        return 0
    over = {k: v for k, v in given(a, ShearConfig).items() if k not in STUDY_OWN}
    if a.report_only and not a.resume:
        raise ValueError("--report-only works on an existing study: add --resume")
    if a.resume and not os.path.exists(os.path.join(a.out, "plan.json")):
        raise ValueError(f"{a.out}: no study here (no plan.json) to resume or report on")
    if a.workers > 1 and a.scheduler:
        raise ValueError("--workers runs the tests here, --scheduler on a cluster: give one of them")
    check_output_dir(a.out, "--out")
    with dask_executor(a.scheduler, a.scheduler_timeout, "running the tests") as executor:
        s = run_study(a.out, scale=a.scale, seeds=a.seeds, soils=a.soils, library=a.library, resume=a.resume,
                      overrides=over, run_tests=not a.report_only, only=a.only, executor=executor,
                      workers=a.workers)
    print(json.dumps({"out": a.out, "tests_done": s["tests_done"], "tests_failed": s["tests_failed"],
                      "soils": {k: {q: (None if v[q]["mean"] is None else round(v[q]["mean"], 3))
                                    for q in ("phi_band_mob", "phi_mob", "phi_p", "psi_max", "n")}
                                for k, v in s["soils"].items()}}))
    return 0
