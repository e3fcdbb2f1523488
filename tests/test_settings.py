"""Settings declared once (clumpcore.settings): every command-line argument comes from a
declaration, the declared ranges are the ones checked, and those passed to the C++ engine agree
with the engine's own checks at and around every bound."""
from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

import clumpcore as cc
from clumpcore import _core, cli
from clumpcore.clump import ClumpParams
from clumpcore.settings import Interval, arguments, check_value, setting, specs
from clumpcore.shear import ShearConfig


def test_every_cli_argument_is_declared():
    """Each argument of each command carries the Spec it was made from, and its help is that
    declaration's (with the default stated for every optional one)."""
    args = arguments(cli.build_parser())
    assert len(args) > 150
    missing = [f"{' '.join(path)} {act.dest}" for path, act in args
               if not hasattr(act, "spec") and act.dest not in ("cmd", "action", "func")]
    assert not missing, f"arguments not made from a declaration: {missing}"
    for path, act in args:
        s = getattr(act, "spec", None)
        if s is None:
            continue
        assert act.help.startswith(s.help.replace("%", "%%")), (path, act.dest)
        if act.option_strings and not act.required:
            assert "default " in act.help, (path, act.dest, act.help)
        if s.choices:
            assert list(act.choices) == list(s.choices), (path, act.dest)


def test_cli_refuses_a_value_out_of_range(capsys):
    rc = cli.main(["shear", "--preset", "GB", "--out", "/nonexistent/x", "--safety", "1.5"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--safety" in err and "(0, 1]" in err and "1.5" in err
    rc = cli.main(["study", "paper", "--out", "/nonexistent/x", "--seeds", "0"])
    assert rc == 2 and "--seeds" in capsys.readouterr().err


def test_shear_defaults_come_from_the_declaration():
    p = cli.build_parser()
    a = p.parse_args(["shear", "--out", "x"])
    assert a.safety is None                      # not typed: the test's own (or the default)
    sh = [act for path, act in arguments(p) if path == ("shear",) and act.dest == "safety"][0]
    assert f"default {ShearConfig().safety:g}" in sh.help


def test_interval_parsing_and_membership():
    r = Interval.parse("(0, 1]")
    assert 0 not in r and 1e-12 in r and 1 in r and 1 + 1e-12 not in r
    assert str(r) == "(0, 1]"
    g = Interval.parse(">= 1")
    assert 1 in g and 0.999 not in g and math.inf not in g
    with pytest.raises(ValueError):
        Interval.parse("between 0 and 1")


def test_check_value_messages_name_the_setting():
    @dataclass
    class K:
        n: int = setting(3, "how many things", range=">= 1")
        f: float | None = setting(None, "a fraction", range="[0, 1)", none="off")

    sp = specs(K)
    assert check_value("n", sp["n"][0], 2.0) == 2 and isinstance(check_value("n", sp["n"][0], 2.0), int)
    with pytest.raises(ValueError, match=r"n \(how many things\) must be a whole number"):
        check_value("n", sp["n"][0], 2.5)
    with pytest.raises(ValueError, match=r"n \(how many things\) must be >= 1, got 0"):
        check_value("n", sp["n"][0], 0)
    assert check_value("f", sp["f"][0], None) is None
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        check_value("f", sp["f"][0], 1.0)
    with pytest.raises(ValueError, match="finite|must be"):
        check_value("f", sp["f"][0], float("nan"))


# ---- Python declarations against the C++ checks -------------------------------------------------
def _probes(r: Interval) -> list:
    """Values at and just around each finite bound of a range, and one inside."""
    out = []
    for b in (r.lo, r.hi):
        if math.isfinite(b):
            eps = max(abs(b), 1.0) * 1e-9
            out += [b - eps, b, b + eps]
    lo = r.lo if math.isfinite(r.lo) else (r.hi - 1 if math.isfinite(r.hi) else 0.0)
    hi = r.hi if math.isfinite(r.hi) else lo + 2
    out.append(0.5 * (lo + hi))
    return out


def _engine_accepts(setter) -> bool:
    try:
        setter()
        return True
    except (cc.InputError, ValueError):
        return False


def _dem_params(**kw):
    p = _core.DemParams()
    for k, v in kw.items():
        setattr(p, k, v)
    p.check()


def _material(**kw):
    m = _core.Material()
    for k, v in kw.items():
        setattr(m, k, v)
    w = _core.World()
    w.set_material("particle", m)


def _servo(**kw):
    w = _core.World()
    wall = w.add_wall((0.0, 1.0), (1.0, 1.0))
    args = dict(target=1.0, length=1.0, alpha=0.5, vmax=0.1, ki=0.0) | kw
    w.add_servo([wall], (0.0, -1.0), args["target"], args["length"], args["alpha"], args["vmax"], args["ki"])


# (settings class, field, how the engine receives it)
ENGINE = [
    (ShearConfig, "safety", lambda v: _dem_params(safety=v)),
    (ShearConfig, "wall_safety", lambda v: _dem_params(wall_safety=v)),
    (ShearConfig, "guard", lambda v: _dem_params(guard=v)),
    (ShearConfig, "rain_damping", lambda v: _dem_params(local_damping=v)),
    (ShearConfig, "prep_damping", lambda v: _dem_params(local_damping=v)),
    (ShearConfig, "thickness_mm", lambda v: _dem_params(thickness=v * 1e-3)),
    (ShearConfig, "modulus", lambda v: _material(modulus=v)),
    (ShearConfig, "wall_modulus", lambda v: _material(modulus=v)),
    (ShearConfig, "kappa", lambda v: _material(kappa=v)),
    (ShearConfig, "beta", lambda v: _material(beta_n=v, beta_s=v)),
    (ShearConfig, "friction_shear", lambda v: _material(friction=v)),
    (ShearConfig, "friction_wall", lambda v: _material(friction=v)),
    (ShearConfig, "cap_alpha", lambda v: _servo(alpha=v)),
    (ShearConfig, "cap_vmax", lambda v: _servo(vmax=v)),
    (ShearConfig, "cap_ki", lambda v: _servo(ki=v)),
    (ClumpParams, "ar", lambda v: _clump_native(ar=v)),
    (ClumpParams, "max_dev", lambda v: _clump_native(max_dev=v)),
    (ClumpParams, "max_circles", lambda v: _clump_native(max_circles=int(v))),
    (ClumpParams, "grid", lambda v: _clump_native(grid=v)),
]


def _clump_native(**kw):
    p = _core.ClumpParams()
    for k, v in kw.items():
        setattr(p, k, v)
    p.check()


@pytest.mark.parametrize("cls,name,engine", ENGINE, ids=[f"{c.__name__}.{n}" for c, n, _ in ENGINE])
def test_declared_range_matches_the_engine(cls, name, engine):
    spec = specs(cls)[name][0]
    assert spec.range is not None
    for v in _probes(spec.range):
        if spec.type is int and not float(v).is_integer():
            continue
        py = _engine_accepts(lambda: check_value(name, spec, v))
        cpp = _engine_accepts(lambda: engine(v))
        assert py == cpp, f"{cls.__name__}.{name} = {v!r}: Python {'accepts' if py else 'refuses'}, " \
                          f"the engine {'accepts' if cpp else 'refuses'}"


def test_clump_params_one_name_to_cpp():
    cp = ClumpParams(ar=0.97, max_dev=0.01)
    n = cp.native()
    assert (n.ar, n.max_dev, n.max_circles, n.grid) == (0.97, 0.01, 400, 0.01)
    assert ClumpParams.from_dict({"target_ar": 0.98, "max_dev": None, "max_circles": 300, "grid": 0.02}) == \
        ClumpParams(ar=0.98, max_dev=0.0, max_circles=300, grid=0.02)
