"""What the commands share: checked output paths, CSV output, reading grain inputs, the
roundness-parameter and image-reading options."""
from __future__ import annotations

import contextlib
import csv
import os
import re
import sys
import tempfile

from .._io import atomic_output
from ..image import read_grains
from ..shape import params


def write_csv_atomic(path: str, rows: list) -> None:
    """Write rows (dicts) to CSV through a temporary file renamed into place."""
    if not rows:
        raise ValueError("no grain was measured; nothing to write")
    keys = list(rows[0].keys())
    with atomic_output(path, ".csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v))
                        for k, v in r.items()})


def reason_class(why: str) -> str:
    """The kind of a rejection reason (its text up to the first number or colon)."""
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
    try:                               # access() says yes to root where the kernel says no (/proc)
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as e:
        raise PermissionError(f"{what}: cannot write in {d} ({e.strerror or e})") from None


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


def params_from_args(a):
    kw = {}
    for name in ("loess_span", "max_dev", "max_dev_px", "inside_factor", "min_window_px"):
        v = getattr(a, name, None)
        if v is not None:
            kw[name] = v
    kw.update(param_overrides(a))
    return params(**kw)


def param_overrides(a) -> dict:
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


def read_inputs(a, what: str):
    """Grains of the command's paths; each skipped grain is reported on stderr."""
    gs = read_grains(a.paths, kind=a.kind, min_area=a.min_area, strict=getattr(a, "strict", False),
                     split_merged=getattr(a, "split_merged", False), edge_margin=a.edge_margin, pattern=a.glob)
    for src, lab, why in gs.skipped:
        print(f"skipped {os.path.basename(src)}{'' if lab < 0 else f'#{lab}'}: {why}", file=sys.stderr)
    for src, lab, why in gs.notes:
        print(f"note {os.path.basename(src)}#{lab} (measured): {why}", file=sys.stderr)
    for g in gs.merged:
        print(f"flagged {g.key}: looks like {g.lobes} touching grains joined by a narrow neck "
              "(measured as one; --split-merged cuts such grains apart)", file=sys.stderr)
    if not gs.grains:
        raise ValueError(f"no grain to {what} in the input (see the skipped lines above)")
    return gs


@contextlib.contextmanager
def dask_executor(address: str | None, timeout: float, what: str):
    """A concurrent.futures-style executor on the Dask cluster at ``address`` (None: yields
    None), with one clean line when Dask is missing or the scheduler cannot be reached."""
    if not address:
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs Dask: pip install 'dask[distributed]'") from None
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as e:
        raise ValueError(f"--scheduler {address}: cannot reach the Dask scheduler ({e})") from None
    try:
        print(f"{what} on the Dask cluster at {address} ({len(client.scheduler_info()['workers'])} workers)",
              file=sys.stderr)
        yield client.get_executor()
    finally:
        client.close()
