"""Write docs/parameters.md from the settings' declarations (clumpcore.settings): the direct
shear test's settings, the clump settings and every command's arguments. Run after changing a
declaration; tests/test_docs.py fails while the page is out of date.

    .venv/bin/python scripts/make_parameters.py            # rewrite docs/parameters.md
    .venv/bin/python scripts/make_parameters.py --check    # exit 1 if it is out of date
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from clumpcore import __version__
from clumpcore.cli import options as o
from clumpcore.clump import ClumpParams
from clumpcore.settings import table
from clumpcore.shear import ShearConfig

PAGE = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"

SECTIONS = [
    ("The direct shear test (`ShearConfig`; `clumpcore shear`, `clumpcore study`)", ShearConfig,
     "Units as the names say (mm, kPa); the engine works in SI. `clumpcore shear` takes each as "
     "`--name-with-dashes`; an option not typed keeps the default (or, with `--resume`, the test's own)."),
    ("Clumps (`ClumpParams`; `clumpcore clump`, `clumpcore library build --ar`)", ClumpParams,
     "The C++ builder's struct has the same field names (`ClumpParams(...).native()`)."),
    ("Reading grain images (every command that reads them)", o.Reading, ""),
    ("Which grains are kept (`measure`, `clump`)", o.GrainChoice, ""),
    ("Roundness parameters offered by name (`measure`)", o.Roundness,
     "Every roundness parameter (there are 38) can be set with `--param NAME=VALUE`; their meanings "
     "and defaults are in [measuring.md](measuring.md#resolution-independence-and-parameters-ccparams)."),
]

# one section per command, titled by its class's docstring
COMMANDS = [o.Measure, o.Clump, o.LibraryBuild, o.LibraryInfo, o.LibraryExtend, o.LibraryPlot, o.Specimen,
            o.ShearRun, o.StudyRun, o.Export, o.Demo]


def page() -> str:
    out = [f"# Parameters ({__version__})", "",
           "Generated from the declarations (`scripts/make_parameters.py`); each setting is declared once "
           "with its type, unit, range, default and meaning, and the command line, the checks and this "
           "page are made from that declaration.", ""]
    commands = [(cls.__doc__.split(".")[0].replace("``", "`"), cls, "") for cls in COMMANDS]
    for title, cls, note in SECTIONS + commands:
        out += [f"## {title}", ""]
        if note:
            out += [note, ""]
        out += [table(cls), ""]
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/parameters.md is out of date")
    a = ap.parse_args()
    text = page()
    if a.check:
        if not PAGE.exists() or PAGE.read_text() != text:
            print(f"{PAGE} is out of date: run scripts/make_parameters.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
