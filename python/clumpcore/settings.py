"""Settings declared once: each a dataclass field whose metadata holds its help, unit, range,
choices and what None means. From these declarations come the validation (``check``), the
command-line options (``add_options``, ``given``) and the parameter tables of docs/parameters.md
(``table``), so a default, a range or a help text is written in one place.

    @dataclass
    class Knobs:
        safety: float = setting(0.25, "time step / critical step", range="(0, 1]")

Ranges are intervals, ``"(0, 1]"``, ``"[0, inf)"``, or one-sided, ``"> 0"``, ``">= 1"``; a tuple
setting (``length`` values) applies its range to each value.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import re
from dataclasses import MISSING, dataclass

__all__ = ["Spec", "setting", "specs", "check", "check_value", "add_options", "validate", "arguments", "given",
           "table", "Interval"]


@dataclass(frozen=True)
class Interval:
    """A range of numbers: lo and hi (inf for none) with open or closed ends."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = True
    hi_open: bool = True

    @classmethod
    def parse(cls, text: str) -> "Interval":
        t = text.strip()
        m = re.fullmatch(r"([\[(])\s*([^,]+?)\s*,\s*([^,]+?)\s*([\])])", t)
        if m:
            return cls(float(m.group(2)), float(m.group(3)), m.group(1) == "(", m.group(4) == ")")
        m = re.fullmatch(r"(>=|>|<=|<)\s*(\S+)", t)
        if m:
            op, v = m.group(1), float(m.group(2))
            return cls(lo=v, lo_open=op == ">") if op[0] == ">" else cls(hi=v, hi_open=op == "<")
        raise ValueError(f"not a range: {text!r}")

    def __contains__(self, v: float) -> bool:
        lo_ok = v > self.lo if self.lo_open else v >= self.lo
        hi_ok = v < self.hi if self.hi_open else v <= self.hi
        return lo_ok and hi_ok

    def __str__(self) -> str:
        if math.isinf(self.hi):
            return f"{'>' if self.lo_open else '>='} {self.lo:g}"
        if math.isinf(self.lo):
            return f"{'<' if self.hi_open else '<='} {self.hi:g}"
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"


@dataclass(frozen=True)
class Spec:
    """What a setting is: its help (the first clause names it in messages), unit, range,
    choices, what None means (empty: None is not allowed), its type, and its command line."""

    help: str
    unit: str = ""
    range: Interval | None = None
    choices: tuple = ()
    none: str = ""
    type: type = float
    length: int = 0            # a tuple of this many values
    cli: bool = True           # offered on the command line
    flag: str = ""             # the option's spelling (default --name-with-dashes)
    metavar: tuple | str | None = None
    positional: bool = False   # a positional argument of the command line
    nargs: str | None = None   # "+", "*" or "?" (lists of values)
    repeat: bool = False       # an option given several times (a list)
    required: bool = False     # an option that must be given
    const: object = None       # the value of a bare option that takes an optional value (nargs "?")

    @property
    def what(self) -> str:
        return self.help.split(";")[0].split(" (")[0]

    def describe(self) -> str:
        """Unit, range or choices, and what None means, for help texts and tables."""
        parts = [self.unit] if self.unit else []
        if self.choices:
            parts.append("one of " + ", ".join(map(str, self.choices)))
        elif self.range is not None:
            parts.append(f"range {self.range}")
        if self.none:
            parts.append(f"unset: {self.none}")
        return "; ".join(parts)


def setting(default, help: str, *, unit: str = "", range: str | None = None, choices=(), none: str = "",
            type: type | None = None, length: int = 0, cli: bool = True, flag: str = "", metavar=None,
            positional: bool = False, nargs: str | None = None, repeat: bool = False, required: bool = False,
            const=None):
    """A dataclass field declared with its metadata (see ``Spec``)."""
    if type is None:
        sample = default[0] if isinstance(default, tuple) and default else default
        type = int if isinstance(sample, bool) is False and isinstance(sample, int) else \
            bool if isinstance(sample, bool) else str if isinstance(sample, str) else float
    spec = Spec(help=help, unit=unit, range=Interval.parse(range) if range else None, choices=tuple(choices),
                none=none, type=type, length=length, cli=cli, flag=flag, metavar=metavar, positional=positional,
                nargs=nargs, repeat=repeat, required=required, const=const)
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: default, metadata={"setting": spec})
    return dataclasses.field(default=default, metadata={"setting": spec})


def specs(cls) -> dict:
    """{name: (Spec, default)} of a settings dataclass, in declaration order."""
    out = {}
    for f in dataclasses.fields(cls):
        s = f.metadata.get("setting")
        if s is not None:
            out[f.name] = (s, f.default if f.default is not MISSING else f.default_factory())
    return out


def _fail(name: str, spec: Spec, v, must: str):
    raise ValueError(f"{name} ({spec.what}) must be {must}, got {v!r}")


def check_value(name: str, spec: Spec, v):
    """``v`` converted to the setting's type, or a ValueError naming the setting and its range."""
    if v is None:
        if spec.none:
            return None
        _fail(name, spec, v, "given")
    if spec.nargs in ("+", "*") or spec.repeat:
        if not isinstance(v, (tuple, list)) or (spec.nargs == "+" and not v):
            _fail(name, spec, v, "a list of values")
        one = dataclasses.replace(spec, nargs=None, repeat=False)
        return [check_value(name, one, x) for x in v]
    if spec.length:
        if not isinstance(v, (tuple, list)) or len(v) != spec.length:
            _fail(name, spec, v, f"{spec.length} values")
        return tuple(check_value(name, dataclasses.replace(spec, length=0), x) for x in v)
    if spec.type is bool:
        if not isinstance(v, bool):
            _fail(name, spec, v, "True or False")
        return v
    if spec.type is str:
        if not isinstance(v, str):
            _fail(name, spec, v, "a string")
        if spec.choices and v not in spec.choices:
            _fail(name, spec, v, "one of " + ", ".join(map(repr, spec.choices)))
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)) and not hasattr(v, "__float__"):
        _fail(name, spec, v, "a number")
    if spec.type is int:
        if not float(v).is_integer():
            _fail(name, spec, v, "a whole number" + (f" {spec.range}" if spec.range else ""))
        v = int(v)
    else:
        v = float(v)
        if not math.isfinite(v):      # no setting means infinity: inf and nan are refused alike
            _fail(name, spec, v, "finite" + ("" if spec.range is None else " and " + str(spec.range).replace(
                "range ", "")))
    if spec.range is not None and v not in spec.range:
        r = spec.range
        _fail(name, spec, v, f"in {r}" if not (math.isinf(r.lo) or math.isinf(r.hi)) else str(r))
    if spec.choices and v not in spec.choices:
        _fail(name, spec, v, "one of " + ", ".join(map(str, spec.choices)))
    return v


def check(obj) -> None:
    """Validate (and normalise: ints, floats, tuples) every declared setting of ``obj`` in place."""
    for name, (spec, _) in specs(type(obj)).items():
        object.__setattr__(obj, name, check_value(name, spec, getattr(obj, name)))


def _flag(name: str, spec: Spec) -> str:
    return spec.flag or "--" + name.replace("_", "-")


def add_options(parser, cls, names=None, exclude=(), defaults: bool = True, group: str | None = None) -> list:
    """Arguments of ``cls``'s settings (``names``: those, in that order; else every one offered
    on the command line, less ``exclude``). ``defaults``: an option defaults to the setting's
    default; False: to None, so that ``given`` returns only what was typed (a resumed run keeps
    its own settings). The help always states the default. Each argparse action carries its
    ``spec``; ``validate`` checks the parsed values against them. Returns the names added."""
    sp = specs(cls)
    chosen = list(names) if names is not None else [n for n, (s, _) in sp.items() if s.cli and n not in exclude]
    target = parser.add_argument_group(group) if group else parser
    for n in chosen:
        s, d = sp[n]
        kw = dict(help=_help(s, d))
        if s.positional:
            kw.update(type=s.type)
            if s.nargs:
                kw["nargs"] = s.nargs
            if s.nargs in ("?", "*"):
                kw["default"] = d
            if s.choices:
                kw["choices"] = list(s.choices)
            action = target.add_argument(n, **kw)
        else:
            kw["dest"] = n
            if s.type is bool:
                kw.update(action="store_true", default=d if defaults else None)
            else:
                kw.update(type=s.type, default=d if defaults else None)
                if s.choices:
                    kw["choices"] = list(s.choices)
                if s.length:
                    kw["nargs"] = s.length
                elif s.nargs:
                    kw["nargs"] = s.nargs
                    if s.const is not None:
                        kw["const"] = s.const
                if s.repeat:
                    kw["action"] = "append"
                if s.metavar is not None:
                    kw["metavar"] = s.metavar
                if s.required:
                    kw["required"] = True
                    kw.pop("default")
            action = target.add_argument(_flag(n, s), **kw)
        action.spec = s
    return chosen


def validate(args: argparse.Namespace, parser) -> None:
    """Check every parsed value (None: not given) against its declaration: a ValueError naming
    the option, before any work starts."""
    for action in _actions(parser, args):
        s = getattr(action, "spec", None)
        v = getattr(args, action.dest, None)
        if s is not None and v is not None:
            check_value(action.option_strings[0] if action.option_strings else action.dest, s,
                        tuple(v) if s.length else v)


def _actions(parser, args) -> list:
    """The actions of ``parser`` and of the subcommands ``args`` chose."""
    out = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            chosen = getattr(args, a.dest, None)
            if chosen in a.choices:
                out += _actions(a.choices[chosen], args)
        else:
            out.append(a)
    return out


def arguments(parser) -> list:
    """Every argument of ``parser`` and its subcommands, as (command path, action)."""
    out = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                out += [((name,) + path, act) for path, act in arguments(sub)]
        elif not isinstance(a, argparse._HelpAction):
            out.append(((), a))
    return out


def _help(s: Spec, default) -> str:
    d = s.describe()
    if s.required or (s.positional and s.nargs not in ("?", "*")):
        return (s.help + (f" ({d})" if d else "")).replace("%", "%%")
    if default is None:
        shown = "unset"
    elif isinstance(default, (tuple, list)):
        shown = " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in default) or "none"
    else:
        shown = f"{default:g}" if isinstance(default, float) else str(default)
    return f"{s.help} ({d + '; ' if d else ''}default {shown})".replace("%", "%%")


def given(args: argparse.Namespace, cls, names=None) -> dict:
    """The settings of ``cls`` that were typed on the command line (options left None are not)."""
    sp = specs(cls)
    out = {}
    for n in (names if names is not None else [k for k, (s, _) in sp.items() if s.cli]):
        v = getattr(args, n, None)
        if v is not None and not (sp[n][0].type is bool and v is False and sp[n][1] is not True):
            out[n] = tuple(v) if sp[n][0].length else v
    return out


def table(cls, names=None) -> str:
    """A markdown table of the settings (name, default, unit and range, meaning)."""
    rows = ["| setting | option | default | unit, range | meaning |", "|---|---|---|---|---|"]
    for n, (s, d) in specs(cls).items():
        if names is not None and n not in names:
            continue
        shown = "unset" if d is None else d
        opt = f"`{n.upper()}`" if s.positional else f"`{_flag(n, s)}`" if s.cli else "(API)"
        rows.append(f"| `{n}` | {opt} | {shown} | {s.describe()} | {s.help} |")
    return "\n".join(rows)
