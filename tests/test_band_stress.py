"""The Love-Weber stress of a rectangle (World.band_stress, the recorded band): against the
analytic two-body case, its exact additivity over stacked bands, and the walls' stress on a
packing at rest (the discrete divergence theorem)."""
import numpy as np
import pytest

from clumpcore import dem

MM = 1e-3


def test_two_discs_give_force_times_branch_over_area():
    w = dem.World(gravity=(0, 0))
    w.set_material("particle", friction=0.0, beta_n=0.0)
    w.add_disc(0.0, 0.0, MM)
    w.add_disc(0.99 * 1.6 * MM, 0.99 * 1.2 * MM, MM)   # centres 1.98 mm apart: pressed 1 %
    w.step(1)   # forces of the placed state (velocities tiny after one step)
    f = np.asarray(w.forces)[1, :2]           # on disc 1 from disc 0 (no walls, no gravity)
    xi, xj = np.asarray(w.positions)[0, :2], np.asarray(w.positions)[1, :2]
    branch = xi - xj                          # disc 1's lever arms sum to the branch vector
    box = (-2 * MM, 4 * MM, -2 * MM, 4 * MM)
    a = (box[1] - box[0]) * (box[3] - box[2]) * w.params.thickness
    s = np.asarray(w.band_stress(*box))
    want = np.array([f[0] * branch[0], f[0] * branch[1], f[1] * branch[0], f[1] * branch[1]]) / a
    assert np.linalg.norm(f) > 0
    assert s == pytest.approx(want, rel=1e-9, abs=1e-12 * np.abs(want).max())
    assert s[3] < 0 and s[0] < 0              # compression reads negative
    # a rectangle away from both bodies holds nothing
    assert np.asarray(w.band_stress(5 * MM, 6 * MM, 5 * MM, 6 * MM)) == pytest.approx(np.zeros(4))


@pytest.fixture(scope="module")
def pile():
    sc = dem.rain_scene(60, 8, seed=2, friction=0.4)   # clumps: a disordered, frictional pile
    sc.world.set_material("wall", friction=0.0)         # smooth walls: each carries one component
    dem.pack(sc.world, ratio=1e-5)
    return sc


def test_stacked_bands_add_up_exactly(pile):
    w = pile.world
    top = float(w.positions[:, 1].max())
    x0, x1 = 0.2 * pile.width, 0.8 * pile.width
    y = np.linspace(0.1, 0.9, 4) * top
    parts = [np.asarray(w.band_stress(x0, x1, y[k], y[k + 1])) * (y[k + 1] - y[k]) for k in range(3)]
    whole = np.asarray(w.band_stress(x0, x1, y[0], y[-1])) * (y[-1] - y[0])
    assert np.abs(whole).max() > 0
    assert sum(parts) == pytest.approx(whole, rel=1e-10, abs=1e-12 * np.abs(whole).max())


def test_whole_box_stress_is_the_walls_and_weights_at_rest(pile):
    # at rest, sum over bodies of sum over contacts f (x) (c - X) = sum over wall contacts
    # f (x) c + sum over bodies m g (x) X (each body's forces balance its weight): with smooth
    # walls, the floor at y = 0 and the left wall at x = 0, syy A t = -g sum m Y and
    # sxx A t = -F_right W
    w = pile.world
    assert w.unbalanced_ratio() < 1e-4
    t = w.params.thickness
    area = pile.width * pile.height
    s = np.asarray(w.band_stress(0.0, pile.width, 0.0, pile.height))
    g = -w.params.gravity[1]
    syy = -g * float((w.masses * w.positions[:, 1]).sum()) / (area * t)
    right = 1  # rain_scene's box: bottom, right, left, top
    sxx = -abs(float(w.wall_forces()[right, 0])) * pile.width / (area * t)
    # what is left: the contact points half an overlap off the walls' lines and the residual
    # forces of a pile at rest to 1e-5 (seen: 3e-7 on syy, 1.3e-4 on sxx)
    assert s[3] == pytest.approx(syy, rel=1e-3)
    assert s[0] == pytest.approx(sxx, rel=1e-3) and s[0] < 0    # frictional pile: side load
    # the antisymmetric part is the sum of the bodies' torques: zero at rest
    assert abs(s[1] - s[2]) < 1e-4 * abs(s[3])


def test_the_band_is_recorded_and_survives_a_checkpoint(pile):
    sc = pile
    w = sc.world
    rect = (0.2 * sc.width, 0.8 * sc.width, 0.3 * sc.height, 0.5 * sc.height)
    w.set_band(*rect)
    w.clear_record()
    w.record_every = 200
    w.step(1000)
    state = w.get_state()
    w.step(1000)
    h = w.record()
    assert h["band_mean"].shape == (10, 4)
    # at rest the interval means are the instantaneous stress
    assert h["band_mean"][-1] == pytest.approx(np.asarray(w.band_stress(*rect)), rel=1e-3)
    w2 = dem.World(gravity=(0, 0))
    w2.set_state(state)
    assert w2.band == pytest.approx(list(rect))
    w2.step(1000)
    assert w2.record()["band_mean"] == pytest.approx(h["band_mean"], rel=1e-12)
    with pytest.raises(ValueError, match="band"):
        w.set_band(1.0, 0.5, 0.0, 1.0)
    bad = dict(state)
    bad["band"] = np.array([0.0, -1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="band"):
        dem.World().set_state(bad)
