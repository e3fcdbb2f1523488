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
    with pytest.raises(ValueError, match="corrupt specimen file"):
        Specimen.load(flipped)
