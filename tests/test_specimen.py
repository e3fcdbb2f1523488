from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from clumpcore.library import ClumpLibrary
from clumpcore.psd import RosinRammler
from clumpcore.sampling import ShapeDistribution
from clumpcore.specimen import Specimen, compare, make_specimen, preset

# the 150-grain test library is sparse on purpose; the warning itself is tested below
pytestmark = pytest.mark.filterwarnings("ignore:the library is sparse")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    p = tmp_path_factory.mktemp("sp") / "lib.h5"
    with ThreadPoolExecutor(2) as ex:
        lb = ClumpLibrary.build(p, synthetic=150, seed=5, chunk=25, executor=ex)
    yield lb
    lb.close()


def test_specimen_sizes_shapes_and_mass(lib, tmp_path):
    psd, shape, _ = preset("IB")
    sp = make_specimen(lib, psd, shape, vessel_mm=(30, 15), porosity=0.25, seed=3)
    n = sp.N
    assert n == len(sp.keys) == len(sp.offset) - 1
    # each particle is its library clump scaled to its size
    for k in range(0, n, max(1, n // 15)):
        c = lib.get(sp.keys[k])
        mine = sp.circles[sp.offset[k]:sp.offset[k + 1]]
        assert np.allclose(mine, c.circles * sp.d[k], atol=1e-12)
        assert sp.area[k] == pytest.approx(c.clump_area * sp.d[k] ** 2)
        assert sp.R[k] == c.R and sp.S[k] == c.S
    # mass per particle from the exact union area, density 2650 kg/m^3, t = 1 mm
    assert sp.mass(2650)[0] == pytest.approx(sp.area[0] * 1e-9 * 2650)
    # sizes follow the curve by volume
    assert compare(sp, psd, shape)["ks_size_by_volume"] < 0.05
    sp.save(tmp_path / "s.h5")
    back = Specimen.load(tmp_path / "s.h5")
    assert np.array_equal(back.circles, sp.circles) and back.keys == sp.keys


def test_same_seed_same_specimen(lib):
    psd, shape, _ = preset("IB")
    a = make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=9)
    b = make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=9)
    c = make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=10)
    assert np.array_equal(a.circles, b.circles) and a.keys == b.keys
    assert not np.array_equal(a.circles, c.circles)


def test_glass_beads_are_discs_without_library():
    psd, shape, _ = preset("GB")
    sp = make_specimen(None, psd, shape, vessel_mm=(50, 20), seed=0)
    assert shape is None and (np.diff(sp.offset) == 1).all()
    assert np.allclose(sp.circles[:, 2], sp.d / 2)
    assert sp.keys[0] == "disc"


def test_wglb_drops_fines(lib):
    psd, shape, extra = preset("WGLB")
    sp = make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=0, **extra)
    assert sp.d.min() >= 0.15
    assert sp.info["dropped_fines_fraction"] == pytest.approx(1 - np.exp(-0.15 / 1.4))


def test_bad_inputs(lib):
    psd, shape, _ = preset("IB")
    with pytest.raises(ValueError, match="porosity"):
        make_specimen(lib, psd, shape, porosity=1.2)
    with pytest.raises(ValueError, match="vessel"):
        make_specimen(lib, psd, shape, vessel_mm=(-1, 5))
    far = ShapeDistribution((0.02, 0.05), ((0.0001, 0), (0, 0.0001)))
    with pytest.raises(ValueError, match="does not cover"):
        make_specimen(lib, psd, far, vessel_mm=(10, 10))
    with pytest.raises(ValueError, match="unknown soil preset"):
        preset("XX")


def test_cli_specimen(lib, tmp_path, capsys):
    from clumpcore import cli

    assert cli.main(["specimen", lib.path, "--preset", "IB", "--width-mm", "20", "--height-mm", "10",
                     "--out", str(tmp_path / "s.h5"), "--plot", str(tmp_path / "s.png")]) == 0
    assert '"N":' in capsys.readouterr().out
    assert (tmp_path / "s.png").stat().st_size > 5000
    assert cli.main(["specimen", "--D", "1.0", "--out", str(tmp_path / "x.h5")]) == 2


@pytest.mark.filterwarnings("default")
def test_a_sparse_library_warns_and_an_empty_vessel_or_a_huge_one_is_refused(lib):
    psd, shape, _ = preset("IB")
    with pytest.warns(UserWarning, match="library is sparse") as rec:
        make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=1)
    assert "clumpcore library extend" in str(rec[0].message)
    # a dense enough library (here: no warning threshold reached) stays quiet
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=1, warn_shift=1.0)
    with pytest.raises(ValueError, match="holds no particle"):
        make_specimen(None, psd, None, vessel_mm=(0.1, 0.1))
    with pytest.raises(ValueError, match=r"would have [\d,]+ particles .* above max_particles"):
        make_specimen(None, psd, None, vessel_mm=(1e5, 1e5))
    with pytest.raises(ValueError, match="above max_particles = 100"):
        make_specimen(None, psd, None, vessel_mm=(20, 10), max_particles=100)
    with pytest.raises(ValueError, match="floating-point range"):
        make_specimen(None, RosinRammler(1.0, 0.001), None, vessel_mm=(20, 10))


def test_corrupt_specimen_files_are_refused(lib, tmp_path):
    import h5py

    psd, shape, _ = preset("IB")
    sp = make_specimen(lib, psd, shape, vessel_mm=(20, 10), seed=2)
    good = tmp_path / "good.h5"
    sp.save(good)

    def broken(name, edit):
        p = tmp_path / f"{name}.h5"
        p.write_bytes(good.read_bytes())
        with h5py.File(p, "r+") as f:
            edit(f)
            del f.attrs["attrs_sha256"]      # as an older clumpcore's file: the value checks must tell
        return p

    def replace(f, name, data):
        del f[name]
        f.create_dataset(name, data=data)

    cases = {
        "truncated_offset": (lambda f: replace(f, "offset", f["offset"][:-3]), "offset has"),
        "shuffled_offset": (lambda f: replace(f, "offset", f["offset"][()][::-1]), "offset must rise"),
        "negative_radius": (lambda f: replace(f, "circles", f["circles"][()] * [1, 1, -1]), "radii > 0"),
        "short_table": (lambda f: replace(f, "R", f["R"][:-1]), "differ in length"),
        "missing": (lambda f: f.__delitem__("polar"), "corrupt specimen file"),
    }
    for name, (edit, msg) in cases.items():
        with pytest.raises(ValueError, match=msg):
            Specimen.load(broken(name, edit))
    # a flipped byte inside a checksummed chunk is caught by Fletcher-32
    with h5py.File(good, "r") as f:
        assert f["circles"].fletcher32
        at = f["circles"].id.get_chunk_info(0).byte_offset
    raw = bytearray(good.read_bytes())
    raw[at + 20] ^= 0x10
    flipped = tmp_path / "flipped.h5"
    flipped.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="corrupt specimen"):
        Specimen.load(flipped)
    # the same edit on a sealed file is refused by its seal
    p = tmp_path / "sealed_edit.h5"
    p.write_bytes(good.read_bytes())
    with h5py.File(p, "r+") as f:
        replace(f, "R", f["R"][:-1])
    with pytest.raises(ValueError, match="does not match its checksum"):
        Specimen.load(p)


def _ar(sp):
    return sp.area / (np.pi / 4 * sp.d ** 2)


def test_small_clumps_cut_to_a_lower_area_ratio(lib):
    from clumpcore import _core

    psd, shape, _ = preset("IB")
    kw = dict(vessel_mm=(30, 15), porosity=0.25, seed=3)
    full = make_specimen(lib, psd, shape, **kw)
    cut = make_specimen(lib, psd, shape, small_ar=0.95, small_d_mm=0.9, **kw)
    assert cut.keys == full.keys and np.array_equal(cut.d, full.d)      # the same draws
    info = cut.info["simplified"]
    assert info["reduced_small"] > 0 and info["circles_after"] < info["circles_before"]
    small, changed = full.d < 0.9, np.diff(cut.offset) < np.diff(full.offset)
    assert changed.sum() == info["reduced_small"] and not (changed & ~small).any()
    big = ~small
    for k in np.flatnonzero(big)[:20]:           # the large ones untouched
        assert np.array_equal(cut.circles[cut.offset[k]:cut.offset[k + 1]],
                              full.circles[full.offset[k]:full.offset[k + 1]])
    ar_cut, ar_full = _ar(cut), _ar(full)
    assert (ar_cut[changed] >= 0.95 - 1e-12).all() and (ar_cut[changed] < ar_full[changed]).all()
    for k in np.flatnonzero(changed)[:25]:
        c = cut.circles[cut.offset[k]:cut.offset[k + 1]]
        f = full.circles[full.offset[k]:full.offset[k + 1]]
        n = len(c)
        # a prefix of the library clump (every corner circle in it), moved to its own centroid
        a, cx, cy, j = _core.union_properties(f[:n])
        assert np.allclose(c, f[:n] - [cx, cy, 0], atol=1e-12)
        rec = lib.get(full.keys[k])
        assert n > int(np.count_nonzero(rec.is_corner))
        assert cut.area[k] == pytest.approx(a, rel=1e-12) and cut.polar[k] == pytest.approx(j, rel=1e-12)
        a2, cx2, cy2, _ = _core.union_properties(c)
        assert abs(cx2) < 1e-12 and abs(cy2) < 1e-12
        # the shortest such prefix: one circle fewer falls short of the target or leaves the
        # union in pieces (or would drop a corner circle or the one body circle kept)
        if n - 1 >= np.count_nonzero(rec.is_corner) + 1:
            short = _core.union_properties(f[:n - 1])[0] / (np.pi / 4 * cut.d[k] ** 2)
            assert short < 0.95 or not _connected(f[:n - 1])


def _connected(c):
    """Whether the union of circles c is one piece (breadth-first over overlapping pairs)."""
    todo, seen = [0], {0}
    while todo:
        i = todo.pop()
        for j in range(len(c)):
            if j not in seen and np.hypot(*(c[i, :2] - c[j, :2])) < c[i, 2] + c[j, 2]:
                seen.add(j)
                todo.append(j)
    return len(seen) == len(c)


def test_prefix_is_the_clump_built_at_that_area_ratio():
    # the claim behind small_ar: a clump's corner circles and then its greedy circles, cut where
    # the union reaches a lower AR, are the clump the algorithm builds at that AR (but for the
    # last circle, which the builder may swap for a smaller one that just reaches the target)
    import clumpcore as cc
    from clumpcore import _core, synthetic as sy

    checked = 0
    for spec in sy.random_specs(6, seed=21):
        g = cc.grains_from_mask(spec.mask()).grains[0]
        hi, lo = cc.make_clump(g, ar=0.995), cc.make_clump(g, ar=0.95)
        target = 0.95 * hi.grain_area
        c = np.asarray(hi.circles)
        n = next(k for k in range(1, len(c) + 1) if _core.union_properties(c[:k])[0] >= target)
        n = max(n, int(np.count_nonzero(hi.is_corner)) + 1)
        assert abs(n - len(lo.circles)) <= 1
        m = min(n, len(lo.circles)) - 1                          # all but the last
        assert np.allclose(c[:m], np.asarray(lo.circles)[:m], atol=1e-9)
        checked += 1
    assert checked >= 4


def test_round_grains_become_discs_of_the_same_area(lib):
    psd, shape, _ = preset("IB")
    kw = dict(vessel_mm=(30, 15), porosity=0.25, seed=3)
    full = make_specimen(lib, psd, shape, **kw)
    t = float(np.quantile(np.minimum(full.R, full.S), 0.8))        # the roundest fifth
    sp = make_specimen(lib, psd, shape, disc_rs=t, **kw)
    want = (full.R >= t) & (full.S >= t) & (np.diff(full.offset) > 1)
    one = np.diff(sp.offset) == 1
    assert want.any() and sp.info["simplified"]["discs"] == want.sum()
    assert np.array_equal(one, want | (np.diff(full.offset) == 1))
    k = np.flatnonzero(want)
    c = sp.circles[sp.offset[k]]
    assert np.allclose(c[:, :2], 0) and np.allclose(np.pi * c[:, 2] ** 2, full.area[k], rtol=1e-12)
    assert np.allclose(sp.area[k], full.area[k]) and np.allclose(sp.polar[k], np.pi / 2 * c[:, 2] ** 4)
    with pytest.raises(ValueError, match="disc_rs"):
        make_specimen(lib, psd, shape, disc_rs=1.5, **kw)
    with pytest.raises(ValueError, match="small_ar"):
        make_specimen(lib, psd, shape, small_ar=0, small_d_mm=1, **kw)
