"""The package's layout keeps the pipeline's one-way data flow (docs/DESIGN.md): every import at
the top of its file, no import cycle, no module importing one of a later stage, no private name
used across modules, and no module much over 500 lines without a note saying why. Read from the
installed package's sources with ``ast`` (nothing is imported)."""
from __future__ import annotations

import ast
import itertools
from pathlib import Path

import pytest

import clumpcore

ROOT = Path(clumpcore.__file__).resolve().parent

# the pipeline's stages, in data-flow order: a module may import its own stage or an earlier one.
# Stage 0 holds what every stage uses (the native core, file helpers, settings, pictures, the
# soil presets and the size and shape distributions they are made of).
STAGES = [
    {"_core", "_io", "_version", "settings", "curves", "vtk", "plots", "psd", "sampling", "soils"},
    {"image", "synthetic"},
    {"shape"},
    {"clump"},
    {"library"},
    {"specimen"},
    {"dem"},
    {"shear"},
    {"study"},
    {"export", "cli"},        # at the side: they read every stage, none reads them
    {"__init__"},             # the package itself re-exports the public names
]
# third-party modules a function may import where it needs them, and why
OPTIONAL_IMPORTS = {"distributed": "only for --scheduler (Dask), an optional dependency"}
MAX_LINES = 500
LONG_NOTE = "long-file:"   # a module over MAX_LINES says why on a line holding this


def _modules():
    """{dotted name relative to clumpcore: (path, ast)} of every Python module of the package."""
    out = {}
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts) or "__init__"
        out[name] = (p, ast.parse(p.read_text(encoding="utf-8")))
    return out


MODULES = _modules()
NATIVE = {"_core"}   # the compiled extension (no Python source)
PACKAGES = {n for n, (p, _) in MODULES.items() if p.name == "__init__.py"}


def _package_of(name: str, path: Path) -> list:
    parts = [] if name == "__init__" else name.split(".")
    return parts if path.name == "__init__.py" else parts[:-1]


def _resolve(name: str, path: Path, node: ast.ImportFrom) -> list:
    """The package modules an ``import from`` statement of module ``name`` loads."""
    if node.level == 0:
        if not (node.module or "").startswith("clumpcore"):
            return []
        base = node.module.split(".")[1:]
    else:
        pkg = _package_of(name, path)
        base = pkg[:len(pkg) - (node.level - 1)] + (node.module.split(".") if node.module else [])
    out = []
    for a in node.names:
        sub = ".".join(base + [a.name])
        out.append(sub if sub in MODULES or sub in NATIVE else ".".join(base) or "__init__")
    return out


def _stage(name: str) -> int:
    top = name.split(".")[0]
    return next(i for i, s in enumerate(STAGES) if top in s)


def _edges():
    edges = {}
    for name, (path, tree) in MODULES.items():
        targets = set()
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                targets.update(_resolve(name, path, node))
            elif isinstance(node, ast.Import):
                targets.update(a.name.split(".", 1)[1] for a in node.names if a.name.startswith("clumpcore."))
        edges[name] = targets - {name}
    return edges


def test_every_module_has_a_stage():
    missing = sorted({n.split(".")[0] for n in MODULES} - set().union(*STAGES))
    assert not missing, f"modules with no pipeline stage in this test's STAGES: {missing}"


def inner_imports(tree) -> list:
    """Line numbers of the import statements of a module's functions and classes (optional
    third-party imports excepted)."""
    top = set(map(id, tree.body))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in top:
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            if not all(m.split(".")[0] in OPTIONAL_IMPORTS for m in mods):
                out.append(node.lineno)
    return out


def find_cycles(edges: dict) -> list:
    """Every loop a depth-first walk of the import graph closes (module lists, first = last)."""
    state, stack, cycles = {}, [], []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(edges.get(n, ())):
            if state.get(m) == 1:
                cycles.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(edges):
        if n not in state:
            visit(n)
    return cycles


def upward(edges: dict) -> list:
    return [f"{a} -> {b}" for a, bs in edges.items() for b in bs if _stage(b) > _stage(a)]


def test_imports_at_the_top():
    inner = [f"{p.relative_to(ROOT)}:{ln}" for p, tree in MODULES.values() for ln in inner_imports(tree)]
    assert not inner, f"imports inside functions or classes: {inner}"


def test_no_upward_import():
    bad = upward(_edges())
    assert not bad, f"imports of a later stage (the data flow is one way): {bad}"


def test_no_import_cycle():
    # a package's __init__ importing its own submodules is how it re-exports them; a submodule
    # importing its package's __init__ back closes a loop, and is caught here
    cycles = find_cycles(_edges())
    assert not cycles, f"import cycles: {[' -> '.join(c) for c in cycles]}"


def test_the_checks_can_fail():
    """Each check catches what it is for, on made-up modules and graphs."""
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": {"c"}, "d": {"a", "c"}}) == []
    assert inner_imports(ast.parse("import os\ndef f():\n    from .shear import run\n")) == [3]
    assert inner_imports(ast.parse("def f():\n    from distributed import Client\n")) == []
    assert upward({"library.store": {"shear.run", "image.masks"}}) == ["library.store -> shear.run"]
    fake = ast.parse("from ..shear import run_test\nfrom .store import ClumpLibrary").body
    assert _resolve("library.default", ROOT / "library" / "default.py", fake[0]) == ["shear"]
    assert _resolve("library.default", ROOT / "library" / "default.py", fake[1]) == ["library.store"]
    assert _resolve("cli", ROOT / "cli" / "__init__.py", ast.parse("from .parser import build_parser").body[0]) \
        == ["cli.parser"]


def test_no_private_name_across_modules():
    bad = []
    for name, (path, tree) in MODULES.items():
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("clumpcore")):
                bad += [f"{path.relative_to(ROOT)}:{node.lineno} {a.name}" for a in node.names
                        if a.name.startswith("_") and a.name not in ("_core", "_io", "_version", "__version__")]
    assert not bad, f"private names imported from another module: {bad}"


def test_module_sizes():
    long = []
    for name, (path, tree) in MODULES.items():
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > MAX_LINES and LONG_NOTE not in text:
            long.append(f"{path.relative_to(ROOT)} ({text.count(chr(10))} lines)")
    assert not long, f"modules over {MAX_LINES} lines without a '{LONG_NOTE}' note: {long}"


@pytest.mark.parametrize("name", sorted(PACKAGES - {"__init__"}))
def test_package_docstring(name):
    """Every subpackage says what it holds (a newcomer's map)."""
    path, tree = MODULES[name]
    assert ast.get_docstring(tree), f"{path.relative_to(ROOT)} has no docstring"


def test_stage_table_is_consistent():
    names = list(itertools.chain.from_iterable(STAGES))
    assert len(names) == len(set(names)), "a module is listed in two stages"


def test_every_module_imports():
    """Each module imports on its own (a relative import one level off fails here)."""
    import importlib

    for name in MODULES:
        if name.endswith("__main__"):
            continue
        importlib.import_module("clumpcore" if name == "__init__" else f"clumpcore.{name}")
