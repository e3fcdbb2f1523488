"""Small helpers shared by the writers: atomic output files, text files, JSON of numpy values and
terminal detection."""
from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
import sys
import tempfile

import h5py
import numpy as np


@contextlib.contextmanager
def atomic_output(path, suffix: str = ".tmp"):
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path`` (readers
    never see a half-written file), on failure it is removed and ``path`` is untouched."""
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=suffix)
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())      # mkstemp makes 0600; honour the umask instead
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_output(os.fspath(path)) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


@contextlib.contextmanager
def atomic_h5(path):
    """Yield an ``h5py.File`` to fill; it is built in memory and written beside ``path`` in one
    plain write, then renamed onto it. A full disk or any other write error is an OSError naming
    the file, with ``path`` untouched and no temporary file left (HDF5's own writer crashes the
    process when the disk fills during its close)."""
    path = os.fspath(path)
    buf = io.BytesIO()
    f = h5py.File(buf, "w")
    try:
        yield f
    finally:
        f.close()
    data = buf.getbuffer()
    try:
        with atomic_output(path, ".h5") as tmp, open(tmp, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
    except OSError as e:
        raise OSError(e.errno, f"cannot write {path} ({e.strerror}; {len(data) / 1e6:.1f} MB); "
                               "an existing file there is unchanged") from None


def isatty() -> bool:
    return hasattr(sys.stderr, "isatty") and sys.stderr.isatty()


def json_default(o):
    """json.dump's fallback for numpy scalars and arrays (anything else as its str)."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# ---- attribute checksums ---------------------------------------------------------------------
# HDF5 checksums a chunked dataset's data (fletcher32) but not attributes: a flipped byte in an
# attribute (a specimen's thickness, a checkpoint's JSON, a library's parameters) loads without a
# word. Every file we write carries ATTRS_SUM, a JSON table {"<object path>@<name>": sha256} of
# every attribute of every object, checked on load.
ATTRS_SUM = "attrs_sha256"


def _attr_bytes(v) -> bytes:
    if isinstance(v, str):
        return b"s:" + v.encode("utf-8", "surrogatepass")
    if isinstance(v, bytes):
        return b"b:" + v
    a = np.asarray(v)
    if a.dtype.kind == "O":
        return b"o:" + repr([x.decode() if isinstance(x, bytes) else x for x in a.ravel().tolist()]).encode()
    return f"n:{a.dtype.str}:{a.shape}:".encode() + a.tobytes()


def _data_bytes(ds) -> bytes:
    a = ds[()]
    a = np.asarray(a)
    if a.dtype.kind == "O":
        return repr([x.decode() if isinstance(x, bytes) else x for x in a.ravel().tolist()]).encode()
    return f"{a.dtype.str}:{a.shape}:".encode() + a.tobytes()


def attr_digests(f, data: bool = True) -> dict:
    """{"<object path>@<attribute>": sha256 hex} over every attribute of ``f`` and of every group
    and dataset in it, ``ATTRS_SUM`` itself left out; "<path>@@objects" over the names, kinds,
    shapes and types of every object; with ``data``, "<dataset>@@data" over each dataset's values
    (HDF5's chunk checksums do not see a chunk whose index was damaged: it reads as fill values)."""
    out = {}

    def add(name, obj):
        for k in obj.attrs:
            if name == "/" and k == ATTRS_SUM:
                continue
            out[f"{name}@{k}"] = hashlib.sha256(_attr_bytes(obj.attrs[k])).hexdigest()

    add("/", f)
    tree = []

    def visit(name, obj):
        add(name, obj)
        kind = "g" if isinstance(obj, h5py.Group) else "d" if isinstance(obj, h5py.Dataset) else "t"
        tree.append(f"{kind}:{name}:{getattr(obj, 'shape', '')}:{getattr(obj, 'dtype', '')}")
        if data and kind == "d":
            out[f"{name}@@data"] = hashlib.sha256(_data_bytes(obj)).hexdigest()

    f.visititems(visit)
    # the objects themselves: a renamed, lost or retyped group or dataset is a change too
    out["/@@objects"] = hashlib.sha256("\n".join(sorted(tree)).encode()).hexdigest()
    return out


def seal_attrs(f) -> None:
    """Store the checksums of every attribute of the open, writable file ``f`` (call it last)."""
    f.attrs[ATTRS_SUM] = json.dumps(attr_digests(f), sort_keys=True)


def check_attrs(f, path, what: str, data: bool = True) -> None:
    """Refuse (ValueError naming the file and the attribute or dataset) a file whose attributes,
    objects or (with ``data``) dataset values do not match their stored checksums. A file written
    before 0.11.0 has none and is read as before; one whose generator is 0.11.0 or later must."""
    if ATTRS_SUM not in f.attrs:
        gen = str(f.attrs.get("generator", ""))
        try:
            ver = tuple(int(x) for x in gen.split()[-1].split(".")[:2])
        except (ValueError, IndexError):
            ver = (0, 0)
        if gen.startswith("clumpcore") and ver >= (0, 11):
            raise ValueError(f"{path}: {what} written by {gen} has lost its checksums ({ATTRS_SUM}): a damaged file")
        return
    try:
        want = json.loads(f.attrs[ATTRS_SUM])
        if not isinstance(want, dict):
            raise ValueError
    except (ValueError, TypeError):
        raise ValueError(f"{path}: {what} attribute checksums ({ATTRS_SUM}) are damaged") from None
    try:
        have = attr_digests(f, data)
    except (OSError, KeyError, ValueError, TypeError, UnicodeError, RuntimeError, AttributeError) as e:
        raise ValueError(f"{path}: corrupt {what} (a dataset or attribute fails to read: {h5_reason(e)})") from None
    if not data:
        want = {k: v for k, v in want.items() if not k.endswith("@@data")}
    for k in sorted(set(want) | set(have)):
        if want.get(k) != have.get(k):
            where, name = k.split("@", 1)
            field = ("its groups and datasets" if name == "@objects" else f"dataset {where}" if name == "@data"
                     else name if where == "/" else f"{where} {name}")
            why = ("missing" if k not in have else "not among the checksummed ones" if k not in want
                   else "does not match its checksum")
            raise ValueError(f"{path}: {what} attribute {field!r} {why} (a damaged file)")


def h5_reason(e: BaseException) -> str:
    """HDF5's reason in a few words (its messages run to several lines of internals)."""
    m = re.search(r"error message = '([^']*)'", str(e))
    return m.group(1) if m else str(e).splitlines()[0] if str(e) else type(e).__name__


def open_h5(path, what: str):
    """``h5py.File(path, "r")``, or one clean ValueError naming the file and why not."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ValueError(f"{path}: a folder, not a {what} file")
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such {what} file")
    try:
        return h5py.File(path, "r")
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a readable HDF5 file, so no {what} (truncated or corrupt: {h5_reason(e)})") from None


def seeded(seed, what: str = "seed") -> np.random.Generator:
    """``np.random.default_rng(seed)`` for a whole number >= 0, else a ValueError naming ``what``
    (numpy's own message, "expected non-negative integer", names nothing)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{what} must be a whole number >= 0, got {seed!r}")
    return np.random.default_rng(int(seed))
