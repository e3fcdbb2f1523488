"""A byte-flip sweep over one small file of each kind we write (a clump library, a specimen, a DEM
checkpoint): every attribute's value and name, every dataset chunk, and a stride over the whole
file. Each flipped copy must be refused (a ValueError or OSError naming the file) or load to
contents identical to the original's: nothing loads changed without a word."""
import json
import os
import warnings

import h5py
import numpy as np
import pytest

from clumpcore import dem
from clumpcore.library import ClumpLibrary
from clumpcore.psd import RosinRammler
from clumpcore.sampling import ShapeDistribution
from clumpcore.specimen import Specimen, make_specimen


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("flip")
    lib_path = str(d / "lib.h5")
    ClumpLibrary.build(lib_path, synthetic=40, seed=3, shape_check="off", progress=False).close()
    lib = ClumpLibrary.open(lib_path)
    shape = ShapeDistribution(mean=(0.5, 0.7), cov=((0.01, 0.0), (0.0, 0.01)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # a 40-grain library is sparse: said, and beside the point
        spec = make_specimen(lib, RosinRammler(D=1.0, lam=4.0), shape, vessel_mm=(6.0, 4.0), seed=2)
    lib.close()
    spec_path = str(d / "spec.h5")
    spec.save(spec_path)
    sc = dem.rain_scene(12, seed=5)
    sc.world.step(200)
    ck_path = str(d / "ck.h5")
    dem.save_checkpoint(sc.world, ck_path, attrs={"taken_rain": 178000, "stage": "raining"},
                        arrays={"areas": np.linspace(1e-7, 2e-7, 12)})
    return {"library": lib_path, "specimen": spec_path, "checkpoint": ck_path}


def content(kind: str, path: str):
    """What a reader gets from the file, as plain comparable values."""
    if kind == "library":
        with ClumpLibrary.open(path) as lib:
            recs = []
            for k in range(len(lib)):
                c = lib.record(k)
                recs.append((c.key, c.R, c.S, c.d_px, c.area, c.clump_area, c.inertia, c.source, c.label,
                             c.circles.tobytes(), c.is_corner.tobytes()))
            return (json.dumps({k: str(v) for k, v in lib.attrs.items()}, sort_keys=True), recs,
                    lib.counts().tobytes(), lib.keys())
    if kind == "specimen":
        s = Specimen.load(path)
        return (s.thickness_mm, json.dumps(s.info, sort_keys=True),
                [getattr(s, n).tobytes() for n in ("key_loc", "d", "R", "S", "circles", "offset", "area", "polar")])
    w, attrs, arrays = dem.load_checkpoint(path)
    st = w.get_state()
    return (json.dumps(attrs, sort_keys=True), {k: np.asarray(v).tobytes() for k, v in st.items()},
            {k: np.asarray(v).tobytes() for k, v in arrays.items()}, w.density)


def read_bytes(path: str) -> bytes:
    with open(path, "rb") as f:
        return f.read()


def targets(path: str) -> dict:
    """{byte offset: what is there} for every attribute value and name, every dataset chunk
    (or contiguous block), and a stride over the file."""
    data = read_bytes(path)
    out = {}

    def attr_spots(name, obj):
        for k in obj.attrs:
            v = obj.attrs[k]
            raw = v.encode() if isinstance(v, str) else (v if isinstance(v, bytes) else np.asarray(v).tobytes())
            for what, b in ((f"{name}@{k} value", raw), (f"{name}@{k} name", k.encode())):
                i = data.find(b) if len(b) else -1
                if i >= 0:
                    out.setdefault(i + len(b) // 2, what)

    def ds_spots(name, obj):
        if not isinstance(obj, h5py.Dataset) or obj.size == 0:
            return
        dsid = obj.id
        if obj.chunks is None:
            off = dsid.get_offset()
            if off is not None:
                out.setdefault(int(off) + dsid.get_storage_size() // 2, f"{name} data")
            return
        for c in range(dsid.get_num_chunks()):
            info = dsid.get_chunk_info(c)
            out.setdefault(int(info.byte_offset) + int(info.size) // 2, f"{name} chunk {c}")
            out.setdefault(int(info.byte_offset), f"{name} chunk {c} start")

    with h5py.File(path, "r") as f:
        attr_spots("/", f)
        f.visititems(attr_spots)
        f.visititems(ds_spots)
    for i in range(0, len(data), max(1, len(data) // 400)):
        out.setdefault(i, "stride")
    return out


@pytest.mark.parametrize("kind", ["specimen", "checkpoint", "library"])
def test_every_flip_is_refused_or_harmless(files, tmp_path, kind):
    path = files[kind]
    ref = content(kind, path)
    data = bytearray(read_bytes(path))
    spots = targets(path)
    assert sum(w.endswith("value") for w in spots.values()) >= 4     # the attributes were found
    refused = harmless = 0
    silent = []
    flipped = str(tmp_path / f"flipped_{kind}.h5")
    for off, what in sorted(spots.items()):
        if off >= len(data):
            continue
        b = bytearray(data)
        b[off] ^= 0x5A
        with open(flipped, "wb") as f:
            f.write(b)
        try:
            got = content(kind, flipped)
        except (ValueError, OSError) as e:
            assert flipped in str(e) or os.path.basename(flipped) in str(e), (what, str(e))
            refused += 1
            continue
        if got == ref:
            harmless += 1
        else:
            silent.append(f"{off} ({what})")
    assert not silent, f"{kind}: {len(silent)} flips loaded changed contents: {silent[:10]}"
    assert refused > 0 and refused + harmless >= len(spots) - 1
