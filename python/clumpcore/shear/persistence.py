"""A direct shear test's files: checkpoints (writing, resuming from the newest), its status read
from a checkpoint, and results.json, curves.csv and the pictures."""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict

import numpy as np

from .. import dem
from .._io import atomic_output, json_default
from .._version import __version__
from ..plots import plot_shear_curves
from .apparatus import ShearBox
from .config import ShearConfig
from .stopping import STOP, TestStopped

__all__ = ["CHECKPOINTS", "TestFiles"]

# checkpoint files, newest stage first: a stage's end, then the one written inside it
CHECKPOINTS = ("sheared", "shear", "consolidated", "consolidate", "prepared", "rain")


class TestFiles:
    """Checkpoints, status and outputs of ``DirectShear`` (a mixin: the state lives in DirectShear)."""

    def _stopped_here(self, name: str) -> None:
        """Raise TestStopped when a stop was asked for (the checkpoint is already written)."""
        if STOP["signal"] is None:
            return
        where = os.path.join(self.out, "checkpoints", f"{name}.h5") if self.out else "memory only (no out folder)"
        raise TestStopped(f"stopped by {STOP['signal']} at step {self.world.steps_done} ({self.stage}); "
                          f"state saved in {where}: resume with --resume")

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
    def resume(cls, out: str, progress: bool | None = None, threads: int | None = None) -> "TestFiles":
        """The test in ``out`` at its newest checkpoint (sheared > shear > consolidated >
        consolidate > prepared > rain); a ValueError when there is none. ``threads``: run on
        that many (0: all cores) instead of the test's own setting (the results do not depend on
        it)."""
        d = os.path.join(out, "checkpoints")
        for name in CHECKPOINTS:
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
    def from_checkpoint(cls, path: str, out: str | None = None, progress: bool | None = None) -> "TestFiles":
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

        os.makedirs(self.out, exist_ok=True)
        res = asdict(self.result)
        res.update(version=__version__, created=time.strftime("%Y-%m-%dT%H:%M:%S"), config=asdict(self.cfg),
                   info={k: v for k, v in self.info.items() if k != "specimen_info"},
                   specimen=self.info.get("specimen_info"))
        with atomic_output(os.path.join(self.out, "results.json"), ".json") as tmp:
            with open(tmp, "w") as f:
                json.dump(res, f, indent=1, sort_keys=True, default=json_default)
        names = list(self.curves)
        with atomic_output(os.path.join(self.out, "curves.csv"), ".csv") as tmp:
            np.savetxt(tmp, np.column_stack([self.curves[k] for k in names]), delimiter=",",
                       header=",".join(names), comments="", fmt="%.9g")

        plot_shear_curves(self, os.path.join(self.out, "shear_curves.png"))
