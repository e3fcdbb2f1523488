"""The direct shear test: prepare (rain) → consolidate → shear, with checkpoints per stage.

SI inside; the config speaks mm and kPa. Each stage ends with a checkpoint
(``DIR/checkpoints/<stage>.h5``), and the shear stage writes ``shear.h5`` every so many steps,
so a killed run resumes where it was and ends bit-identical to an uninterrupted one.
"""
from __future__ import annotations

import logging
import os
import time

import numpy as np
from tqdm.auto import tqdm

from .. import dem
from .._io import isatty
from ..vtk import VTKRecorder
from .apparatus import ShearBox
from .config import GRAVITY, ShearConfig, ShearResult, shear_velocity
from .persistence import CHECKPOINTS, TestFiles
from .stages import Stages
from .stopping import STOP, TestStopped, stop_on_signals

__all__ = ["ShearConfig", "ShearResult", "DirectShear", "STAGES", "shear_velocity", "TestStopped",
           "stop_on_signals", "GRAVITY", "CHECKPOINTS"]

STAGES = ("prepared", "consolidated", "sheared")
log = logging.getLogger("clumpcore.shear")


class DirectShear(Stages, TestFiles):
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

    # ---- helpers --------------------------------------------------------------------------------
    def _vtk(self):
        """The VTK recorder of this test (DIR/vtk), or None."""
        if not self.cfg.vtk_every or self.out is None:
            return None
        if getattr(self, "_vtk_rec", None) is None:
            self._vtk_rec = VTKRecorder(os.path.join(self.out, "vtk"), self.cfg.vtk_every, prefix="shear")
        return self._vtk_rec

    def _step(self, k: int) -> None:
        """k steps, and a VTK snapshot where one is due (at the first chunk end past it)."""
        self.world.step(k)
        rec = self._vtk()
        if rec is not None:
            rec.maybe(self.world)

    def _run_chunks(self, n: int, bar, chunk: int = 20000) -> None:
        def after(k):
            if bar is not None:
                bar.update(k)
            return STOP["signal"] is not None   # the caller checkpoints and stops

        dem.step_in_chunks(n, chunk, lambda: self.world.steps_done, self._step, self._vtk(), after)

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
                if due or STOP["signal"] is not None:
                    self._checkpoint(desc)
                    log.info("%s: %d steps, %.0f s%s", desc, taken, self.info[f"wall_s_{stage}"],
                             f"; {state()}" if state is not None else "")
                self._stopped_here(desc)
        finally:
            if bar is not None:
                bar.close()
