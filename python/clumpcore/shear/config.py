"""The settings of a direct shear test (``ShearConfig``), its scalar results (``ShearResult``) and
the shear velocity that a target inertial number sets."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from .. import _core
from ..settings import check, setting

__all__ = ["GRAVITY", "ShearConfig", "ShearResult", "shear_velocity"]

GRAVITY = 9.81


@dataclass
class ShearConfig:
    """Every parameter of a direct shear test (mm, kPa at this interface; defaults: the paper's
    test on a box reduced by ``scale``, with the cost knobs measured in bench/RESULTS.md). Each
    is declared once here (``clumpcore.settings``): its range is checked on construction, the
    ``shear`` and ``study`` command lines are made from these declarations, and the ranges of
    those passed to the engine are those the engine checks (tests/test_settings.py)."""

    # the test
    preset: str = setting("IB", "soil preset (the paper's soils, clumpcore.soils)", cli=False)
    state: str = setting("dense", "dense: friction 0 while consolidating; loose: 0.3", choices=("dense", "loose"))
    scale: float = setting(0.3, "box scale (1: the paper's 100 x 48 mm box)", range="> 0")
    sigma_kpa: float = setting(100.0, "normal stress", unit="kPa", range="> 0")
    inertial: float = setting(1e-3, "target inertial number of the shear (sets the velocity; quasi-static below "
                              "1e-3)", range="(0, 0.01]")
    seed: int = setting(0, "seed of the specimen drawn (sizes, shapes, placement)", range=">= 0")
    box_mm: tuple = setting((100.0, 48.0), "full-scale box (length, height)", unit="mm", range="> 0", length=2,
                            metavar=("L", "H"))
    thickness_mm: float = setting(1.0, "out-of-plane thickness", unit="mm", range="> 0")
    porosity: float = setting(0.2, "specimen volume: the box at this porosity (paper: 0.2)", range="(0, 1)")
    # what the scene models
    mass_floor_mm: float = setting(0.4, "bodies lighter than a disc of this diameter weigh as much (it sets the "
                                   "time step; one size for every soil, so every soil's grains are treated "
                                   "alike; 0: off)", unit="mm", range=">= 0")
    mass_floor: float | None = setting(None, "the floor relative to the soil's d50 instead: bodies lighter than "
                                       "a disc of mass_floor x d50 weigh as much (before 0.11.0: 0.5)",
                                       range=">= 0", none="the absolute floor mass_floor_mm")
    box_grains: float = setting(6.0, "the box height must be at least this many times the largest grain's "
                                "diameter (ASTM D3080 asks 6; 0: no check); a smaller box is refused, naming "
                                "the scale that fits", range=">= 0")
    d_cut_mm: float | None = setting(None, "drop fines below this size", unit="mm", range=">= 0",
                                     none="the preset's")
    small_ar: float | None = setting(None, "clumps smaller than small_d50 x d50 keep only the circles reaching "
                                     "this AR", range="(0, 1]", none="off")
    small_d50: float = setting(0.5, "the size below which small_ar applies", unit="d50", range=">= 0")
    disc_rs: float | None = setting(None, "grains whose R and S are both at least this become discs of the "
                                    "same area", range="(0, 1]", none="off")
    # the shear
    shear_fraction: float = setting(0.10, "shear displacement / box length", range="(0, 0.5]")
    band_d50: float = setting(10.0, "shear band thickness assumed for the rate", unit="d50", range="> 0")
    friction_consolidate: float | None = setting(None, "clump-clump and clump-wall friction while raining and "
                                                 "consolidating", range=">= 0", none="0 (dense) or 0.3 (loose)")
    friction_shear: float = setting(0.5, "clump-clump friction while shearing", range=">= 0")
    friction_wall: float = setting(0.95, "clump-wall friction while shearing", range=">= 0")
    friction_side: float | None = setting(None, "friction of the four side walls while shearing", range=">= 0",
                                          none="friction_wall")
    # materials and the engine
    density: float = setting(2650.0, "solid density", unit="kg/m3", range="> 0")
    modulus: float = setting(5e8, "contact modulus E*c of clump-clump contacts", unit="Pa", range="> 0")
    wall_modulus: float = setting(5e9, "contact modulus E*w of clump-wall contacts", unit="Pa", range="> 0")
    kappa: float = setting(1.5, "normal / tangential stiffness ratio", range="> 0")
    beta: float = setting(0.5, "critical damping ratio (beta_n = beta_s)", range="[0, 1)")
    safety: float = setting(0.25, "time step / critical step of the pebble contacts", range="(0, 1]")
    wall_safety: float = setting(0.7, "time step / critical step of the wall contacts (0: safety)",
                                 range="[0, 1]")
    guard: float = setting(0.8, "stability guard (dem.World; 0: off)", range="[0, 1]")
    threads: int = setting(0, "threads (0: all cores; results do not depend on it)", range=">= 0")
    # preparation
    rain_gravity: float = setting(100.0, "gravity boost while raining", unit="g", range="> 0")
    rain_damping: float = setting(0.0, "local damping while raining (it slows the fall)", range="[0, 1)")
    rain_friction: float | None = setting(None, "friction of every contact while raining only (the consolidation "
                                          "then takes friction_consolidate)", range=">= 0",
                                          none="friction_consolidate")
    deposit_speed: float | None = setting(None, "gentle deposition: the bodies fall through a viscous background at "
                                          "this terminal speed, so every body of every soil lands with at most "
                                          "the same energy per unit mass, v^2/2, whatever the column's height",
                                          unit="m/s", range="> 0", none="off: free fall under rain_gravity")
    rain_energy: float = setting(0.01, "raining ends when KE < this x M g_rain H/2", range="> 0")
    rain_settle_checks: int = setting(25, "... or when KE has stayed that low for this many checks", range=">= 1")
    rain_skin: float = setting(3.0, "largest neighbour-list skin while raining, x the engine's", range="> 0")
    prep_damping: float = setting(0.0, "local damping while consolidating (0.7 is 4x slower, looser)",
                                  range="[0, 1)")
    eq_ratio: float = setting(1e-3, "consolidation ends at an unbalanced ratio below this ...", range="> 0")
    eq_stress_tol: float = setting(0.01, "... and the cap stress within this fraction of sigma ...", range="> 0")
    eq_window: int = setting(5, "... over this many consecutive checks", range=">= 1")
    check_steps: int = setting(2000, "steps between equilibrium checks", range=">= 1")
    max_prep_steps: int = setting(20_000_000, "step limit of each preparation stage", range=">= 1")
    prep_checkpoint_steps: int = setting(100_000, "checkpoint raining and consolidation every so many steps "
                                         "(0: none)", range=">= 0")
    # records
    samples: int = setting(500, "recorder samples over the shear", range=">= 1")
    window_fraction: float = setting(0.01, "smoothing window for the peak, x the box length", range="> 0")
    peak_range_fraction: float = setting(0.05, "peaks are looked for at ux up to this x the box length (a late "
                                         "jam is not a peak)", range="(0, 1]")
    mob_window: tuple = setting((0.01, 0.05), "displacement window of the mobilised friction on the split plane, "
                                "x the box length", range="[0, 1]", length=2, metavar=("FROM", "TO"))
    band_height_d50: float = setting(4.0, "height of the measurement band centred on the split (its Love-Weber "
                                     "stress gives phi_band_*), x d50 (at most half the box height)", unit="d50",
                                     range="> 0")
    band_margin: float = setting(0.1, "the measurement band keeps this x the box length from every side wall, "
                                 "the lower half's included at the end of the shear", range="[0, 0.45)")
    cs_fraction: float = setting(0.2, "the critical-state values are means over this last fraction of the shear",
                                 range="(0, 1]")
    checkpoints: int = setting(10, "checkpoints during the shear", range=">= 1")
    vtk_every: int = setting(0, "VTK snapshots (DIR/vtk, ParaView) every so many steps (0: none)", range=">= 0")
    # the servo cap
    cap_vmax: float = setting(0.25, "servo speed limit", unit="m/s", range="> 0")
    cap_approach: float = setting(2.5, "the cap's speed limit until it first carries load", unit="m/s",
                                  range="> 0")
    cap_alpha: float = setting(0.5, "servo relaxation factor", range="(0, 1]")
    cap_ki: float = setting(0.01, "servo integral action (follows dilation without lag)", range="[0, 1]")

    def __post_init__(self):
        for name in ("box_mm", "mob_window"):
            if isinstance(getattr(self, name), list):
                setattr(self, name, tuple(getattr(self, name)))
        check(self)
        limit = _core.thread_limit()
        if self.threads > limit:
            raise ValueError(f"threads must be at most {limit} (8 per core, at least 64), got {self.threads}")
        # the contacts' overlap under sigma is about sigma / E: past 1 % the linear springs and the
        # time step they set no longer describe the grains (and 100 % is a blow-up)
        for name, e in (("modulus", self.modulus), ("wall_modulus", self.wall_modulus)):
            if self.sigma_kpa * 1e3 > 0.01 * e:
                raise ValueError(f"sigma_kpa = {self.sigma_kpa:g} kPa is more than 1 % of the contact {name} "
                                 f"({e:g} Pa): the grains would overlap by more than 1 %; raise {name} or lower "
                                 f"sigma_kpa (at most {0.01 * e / 1e3:g} kPa)")
        if 1.0 - 2.0 * self.band_margin - self.shear_fraction < 0.1:
            raise ValueError(f"band_margin {self.band_margin:g} (each side) and shear_fraction {self.shear_fraction:g} "
                             f"leave less than a tenth of the box length for the measurement band: "
                             f"need 2 x band_margin + shear_fraction <= 0.9")
        if not self.mob_window[0] < self.mob_window[1]:
            raise ValueError(f"mob_window (displacement window of the mobilised friction) must run from a smaller "
                             f"to a larger displacement, got {self.mob_window}")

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
    # on the split plane (every wall contact attributed to the half its body is in; None for a
    # test recorded before 0.10.0): the soil's own strength, without the side walls' share
    phi_split_peak: float | None = None      # atan(peak of T_split / N_split), within the peak range
    phi_mob: float | None = None             # atan(mean T_split / N_split over mob_window)
    psi_max: float | None = None             # atan(max of the smoothed dilation rate) within the peak range
    phi_cs: float | None = None              # atan(mean T_split / N_split over the last cs_fraction)
    n_cs: float | None = None                # mean porosity there
    dilation_cs: float | None = None         # mean duy/dux there (about 0 at the critical state)
    # in the measurement band (the Love-Weber stress of a band about the split, clear of the side
    # walls; None for a test recorded before 0.12.0): -sxy / -syy, the soil's stress ratio where it shears
    phi_band_peak: float | None = None       # atan(peak of the smoothed ratio) within the peak range
    phi_band_mob: float | None = None        # atan(mean ratio over mob_window)
    phi_band_cs: float | None = None         # atan(mean ratio over the last cs_fraction)
    peak_rule: str = ""

    def summary(self) -> dict:
        """The figures a user reads first, the soil's strength first: the friction mobilised in
        the measurement band (the measure the docs name), then the split plane's, the paper's T/P
        peak, dilation, density."""
        r = lambda v, k=2: None if v is None else round(v, k)  # noqa: E731
        return {"phi_band_mob": r(self.phi_band_mob), "phi_band_cs": r(self.phi_band_cs), "phi_mob": r(self.phi_mob), "phi_split_peak": r(self.phi_split_peak), "phi_p": r(self.phi_p),
                "psi_max": r(self.psi_max), "psi_p": r(self.psi_p), "phi_cs": r(self.phi_cs),
                "n": r(self.n_consolidated, 4), "n_cs": r(self.n_cs, 4)}
