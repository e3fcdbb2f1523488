"""Small helpers shared by the writers: atomic output files, text files, JSON of numpy values and
terminal detection."""
from __future__ import annotations

import contextlib
import io
import os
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
