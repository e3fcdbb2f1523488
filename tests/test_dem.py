"""clumpcore.dem through the Python API (the physics is verified natively in
cpp/tests/test_dem_*.cpp; these tests check the same laws end to end through the bindings)."""
import math

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import dem

MM = 1e-3


def two_discs(beta, safety=0.005):
    # restitution error is O(beta·omega·dt) and depends on where in a step the contact starts:
    # safety 0.005 keeps it under 1 % for any phase (bench_dem.py tabulates it)
    w = dem.World(gravity=(0, 0), safety=safety)
    w.set_material("particle", friction=0.0, beta_n=beta)
    w.add_disc(-MM - 1e-6, 0, MM)
    w.add_disc(MM + 1e-6, 0, MM)
    v = w.velocities
    v[0, 0], v[1, 0] = 0.1, -0.1
    return w


def test_defaults_are_the_papers_materials():
    w = dem.World()
    p, q = w.material("particle"), w.material("wall")
    assert (p.modulus, p.kappa, p.beta_n, p.beta_s) == (5e8, 1.5, 0.5, 0.5)
    assert q.modulus == 5e9
    assert w.density == 2650.0
    assert w.params.thickness == 1e-3
    m = w.set_material("particle", friction=0.5)
    assert m.friction == 0.5 and w.material("particle").friction == 0.5
    assert w.material("particle").modulus == 5e8  # other fields kept
    with pytest.raises(cc.InputError, match="unknown material field"):
        w.set_material("particle", mu=0.3)
    with pytest.raises(cc.InputError, match="particle"):
        w.set_material("grain", friction=0.3)
    with pytest.raises(cc.InputError, match="beta_n"):
        w.set_material("wall", beta_n=1.5)


@pytest.mark.parametrize("beta", [0.2, 0.5])
def test_restitution_of_a_binary_impact(beta):
    w = two_discs(beta)
    m, k = w.masses[0], 5e8 * 1e-3
    tc = math.pi / (math.sqrt(k / (m / 2)) * math.sqrt(1 - beta ** 2))
    w.step(int((2e-6 / 0.2 + 2 * tc) / w.dt))  # approach, contact, and some flight
    v = w.velocities
    e = (v[1, 0] - v[0, 0]) / 0.2
    assert e == pytest.approx(math.exp(-math.pi * beta / math.sqrt(1 - beta ** 2)), rel=0.01)
    assert w.contacts() == 0


def test_views_write_through_and_free_flight_is_exact():
    w = dem.World(gravity=(0, 0))
    b = w.add_clump([[0, 0, MM], [1.2 * MM, 0, 0.5 * MM]], 0.0, 0.0, 0.3)
    w.velocities[b] = (0.01, -0.02, 5.0)
    w.step(1000)
    x, y, th = w.positions[b]
    assert x == pytest.approx(0.01 * w.time, rel=1e-12)
    assert y == pytest.approx(-0.02 * w.time, rel=1e-12)
    assert th == pytest.approx(0.3 + 5.0 * w.time, rel=1e-12)
    # the world-frame circles follow the pose
    c = dem.circles_of(w, b)
    d = np.hypot(*(c[1, :2] - c[0, :2]))
    assert c[:, 2].tolist() == [MM, 0.5 * MM]
    assert d == pytest.approx(1.2 * MM, rel=1e-12)


def test_mass_and_inertia_from_the_exact_union():
    circles = np.array([[0, 0, MM], [0.8 * MM, 0.2 * MM, 0.7 * MM]])
    area, cx, cy, polar = cc._core.union_properties(circles)
    w = dem.World()
    w.add_clump(circles, 0, 0)
    assert w.masses[0] == pytest.approx(2650 * area * 1e-3, rel=1e-12)
    assert w.inertias[0] == pytest.approx(2650 * polar * 1e-3, rel=1e-12)
    # pebbles are stored about the centre of mass
    assert np.allclose(w.pebble_local[0], [-cx, -cy], atol=1e-15)


def test_recorder_and_servo_hold_a_stress():
    sc = dem.disc_scene(60, radius=0.5 * MM, seed=1)
    w = sc.world
    dem.pack(w)
    top = float((w.positions[:, 1]).max() + 0.6 * MM)
    lid = w.add_wall((0, top), (sc.width, top))
    w.add_servo([lid], (0, -1), 20e3, sc.width, vmax=0.05)
    w.record_every = 500
    w.run(40_000, progress=False)
    h = w.history()
    n = len(h["step"])
    assert n == 80 and h["step"][-1] == w.steps_done
    assert h["wall_force"].shape == (n, w.n_walls, 2)
    assert h["servo_stress"].shape == (n, 1)
    assert h["servo_stress"][-1, 0] == pytest.approx(20e3, rel=0.01)
    assert w.wall_forces()[lid, 1] == pytest.approx(20e3 * sc.width * 1e-3, rel=0.01)
    assert h["wall_moved"][-1, lid, 1] < 0  # the lid came down
    assert np.all(np.isfinite(h["kinetic"])) and np.all(h["coordination"] >= 0)


def test_blow_up_names_the_body_and_the_step():
    def scene(**kw):
        w = dem.World(gravity=(0, -1e4), **kw)
        w.set_material("wall", friction=0.0)
        w.add_disc(0, 0, MM)
        w.add_wall((-MM, -MM), (MM, -MM))
        return w

    # a step 1.3 x the critical one (given explicitly: a safety factor above 1 is refused),
    # with the stability guard off (it would scale the disc's inertia until stable: below)
    w = scene(dt=1.3 * scene(safety=1.0).critical_step(), guard=0.0)
    w.positions[0, 1] = -1e-9
    with pytest.raises(dem.SimulationError) as e:
        w.step(50_000)
    assert isinstance(e.value, RuntimeError)
    assert e.value.body == 0 and e.value.step > 0
    assert "body 0" in str(e.value)
    # guarded, the same step is stable: the disc's inertia is scaled by about (1.3 / 0.8)²
    g = scene(dt=1.3 * scene(safety=1.0).critical_step())
    g.positions[0, 1] = -1e-9
    g.step(50_000)
    assert 1.3 ** 2 < float(np.asarray(g.guard_scale)[0]) < 3.0


def test_bad_input_is_named():
    with pytest.raises(cc.InputError, match="safety"):
        dem.World(safety=0)
    with pytest.raises(cc.InputError, match=r"\(0, 1\]"):
        dem.World(safety=5)
    with pytest.raises(cc.InputError, match="wall safety"):
        dem.World(wall_safety=1.5)
    with pytest.raises(cc.InputError, match="density"):
        dem.World(density=-1)
    w = dem.World()
    with pytest.raises(cc.InputError, match="no bodies"):
        w.step(1)
    with pytest.raises(cc.InputError, match="at least one circle"):
        w.add_clump(np.zeros((0, 3)), 0, 0)
    with pytest.raises(cc.InputError):
        w.add_clump([[0, 0, -1]], 0, 0)
    with pytest.raises(cc.InputError, match="zero length"):
        w.add_wall((0, 0), (0, 0))
    with pytest.raises(cc.InputError, match="servo"):
        w.add_servo([3], (0, -1), 1e3, 0.01)
    with pytest.raises(cc.InputError, match="domain"):
        w.set_domain((0, 0), (0, -1))
    w.add_disc(0, 0, MM)
    with pytest.raises(cc.InputError, match=">= 0"):
        w.run(-1)


def test_settle_gives_up_with_a_clear_error():
    w = dem.World(gravity=(0, 0))
    w.add_disc(0, 0, MM)
    w.add_disc(3 * MM, 0, MM)
    w.velocities[0, 0] = 1.0
    with pytest.raises(dem.SimulationError, match="did not settle") as e:
        w.settle(1e-6, max_steps=2000, chunk=1000)
    assert e.value.body == -1 and e.value.step == 2000


def test_same_hash_on_one_and_two_threads():
    hashes = []
    for threads in (1, 2, 1):
        sc = dem.rain_scene(40, 8, seed=3, threads=threads)
        p = sc.world.params
        p.parallel_min = 1
        sc.world.params = p
        sc.world.step(3000)
        hashes.append(sc.world.state_hash())
    assert hashes[0] == hashes[1] == hashes[2]


@pytest.mark.slow
def test_rain_scene_packs_and_its_walls_carry_its_weight():
    sc = dem.rain_scene(30, 8, seed=2)
    w = sc.world
    assert w.n_bodies == 30 and w.n_pebbles == 240
    dem.pack(w, ratio=1e-5)
    weight = w.masses.sum() * 9.81
    assert -w.wall_forces()[:, 1].sum() == pytest.approx(weight, rel=1e-3)
    x, y = w.positions[:, 0], w.positions[:, 1]
    assert np.all((x > 0) & (x < sc.width) & (y > 0) & (y < sc.height))


def test_picture_of_a_world(tmp_path):
    from clumpcore.plots import plot_world

    sc = dem.rain_scene(20, 8, seed=1)
    sc.world.step(100)
    for how in ("body", "speed"):
        out = tmp_path / f"w_{how}.png"
        plot_world(sc.world, out, color_by=how)
        assert out.stat().st_size > 5000
    with pytest.raises(ValueError, match="color_by"):
        plot_world(sc.world, tmp_path / "x.png", color_by="mass")


def test_add_specimen_places_clumps_without_overlap():
    # three hand-made particles in mm: a disc and two two-circle clumps
    circles = np.array([[0, 0, 0.5], [-0.3, 0, 0.4], [0.3, 0, 0.4], [-0.6, 0, 0.5], [0.6, 0, 0.5]])
    offset = np.array([0, 1, 3, 5])
    areas = [cc._core.union_properties(circles[offset[k]:offset[k + 1]])[0] for k in range(3)]
    spec = cc.Specimen(key_loc=np.array([[-1, -1, -1], [50, 60, 0], [50, 60, 1]]),
                       d=np.array([1.0, 1.2, 1.6]), R=np.array([1.0, 0.5, 0.5]),
                       S=np.array([1.0, 0.6, 0.5]), circles=circles, offset=offset,
                       area=np.array(areas), polar=np.zeros(3))
    w = dem.World()
    ids = w.add_specimen(spec, width=2.5e-3, seed=1)
    assert sorted(ids.tolist()) == [0, 1, 2]
    w.step(0)
    assert w.contacts() == 0
    assert np.allclose(w.masses[ids], 2650 * np.array(areas) * 1e-6 * 1e-3, rtol=1e-12)
    x, r = w.pebble_positions[:, 0], w.pebble_radii
    assert np.all(x - r >= 0) and np.all(x + r <= 2.5e-3)
    with pytest.raises(cc.InputError, match="does not fit"):
        dem.World().add_specimen(spec, width=1e-3)


def test_thread_counts_are_checked_not_crashed_on():
    from clumpcore._core import thread_limit

    lim = thread_limit()
    assert lim >= 64
    with pytest.raises(cc.InputError, match="above the limit"):
        dem.World(threads=100_000)
    with pytest.raises(cc.InputError, match="threads must be >= 0"):
        dem.World(threads=-1)
    circle = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 200, endpoint=False)),
                              np.sin(np.linspace(0, 2 * np.pi, 200, endpoint=False))]) * 50
    with pytest.raises(cc.InputError, match="measure: threads = 100000 is above the limit"):
        cc.measure_many([circle] * 4, threads=100_000)
    ms, err = cc.measure_many([circle] * 4, threads=lim)      # the limit itself is allowed
    assert not err and all(m.S == pytest.approx(1, abs=0.01) for m in ms)


def test_internal_arrays_are_read_only_copies_and_views_never_dangle():
    w = dem.World(gravity=(0, 0))
    w.add_disc(0, 0, MM)
    for name in ("masses", "inertias", "pebble_radii", "pebble_body", "pebble_local", "pebble_positions", "forces"):
        a = getattr(w, name)
        assert not a.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            a[0] = -1
    assert w.pebble_radii[0] == MM and w.pebble_body[0] == 0
    # a live view of the pose blocks adding bodies (the view would point at freed memory)
    p = w.positions
    assert w.live_views == 1
    with pytest.raises(cc.InputError, match="numpy view"):
        w.add_disc(3 * MM, 0, MM)
    assert w.n_bodies == 1                    # nothing half-added
    p[0, 0] = 1e-4                            # the view still writes through
    assert w.positions[0, 0] == 1e-4
    del p
    assert w.live_views == 0
    w.add_disc(3 * MM, 0, MM)
    assert w.n_bodies == 2
    # a view keeps its world alive; writes land in it
    v = w.velocities
    del w
    v[1, 0] = 2.0
    assert v.base is not None and v[1, 0] == 2.0


def _flat_clump_on_a_wall(n_pebbles, guard, wall_safety=0.9):
    """A light clump of n pebbles in a row resting on a wall (all n touch it), frictionless.
    The step is set from one contact; n aligned contacts make a mode √n faster and √n more
    damped (their dashpots add like their springs), which the step alone does not cover."""
    w = dem.World(wall_safety=wall_safety, guard=guard)
    w.set_material("particle", friction=0.0)
    w.set_material("wall", friction=0.0)
    r = 0.05 * MM
    w.add_wall((-1 * MM, 0), (1 * MM, 0))
    circles = [((i - (n_pebbles - 1) / 2) * r, 0.0, r) for i in range(n_pebbles)]
    w.add_clump(np.array(circles), 0.0, r, 0.0)
    w.step(20000)
    weight = float(w.masses[0]) * 9.81
    return w, abs(float(w.wall_forces()[0][1])) / weight


@pytest.mark.parametrize("n", [3, 9])
def test_stability_guard_brings_a_multi_contact_body_to_rest(n):
    # unguarded, the resting state is unstable at this step: the clump hops on the wall and the
    # wall carries no load at the sample; guarded, it rests with its weight on the wall
    bare, load_bare = _flat_clump_on_a_wall(n, guard=0.0)
    assert load_bare < 0.5 or bare.kinetic_energy() > 1e-12
    w, load = _flat_clump_on_a_wall(n, guard=0.8)
    assert load == pytest.approx(1.0, rel=1e-6)
    assert w.kinetic_energy() < 1e-25
    scale = np.asarray(w.guard_scale)
    assert scale[0] > 1.0
    # the factor is the smallest that is stable with the margin: n = 9 needs more than n = 3
    assert scale[0] < (10.0 if n == 9 else 3.0)


def test_stability_guard_costs_nothing_where_one_contact_sets_the_step():
    # a single pebble on the wall is what the step was computed for: no scaling, same state
    a, load_a = _flat_clump_on_a_wall(1, guard=0.8)
    b, load_b = _flat_clump_on_a_wall(1, guard=0.0)
    assert np.asarray(a.guard_scale)[0] == 1.0
    assert a.state_hash() == b.state_hash()
    with pytest.raises(cc.InputError, match="stability guard"):
        dem.World(guard=1.5)


def test_checkpoint_without_the_guard_fields_loads_with_the_guard_off():
    # checkpoints written before the guard existed lack its two fields: they load, guard off
    w, _ = _flat_clump_on_a_wall(3, guard=0.8)
    s = w.get_state()
    assert "guard_scale" in s and "params_guard" in s
    old = {k: v for k, v in s.items() if k not in ("guard_scale", "params_guard")}
    w2 = dem.World()
    w2.set_state(old)
    assert w2.params.guard == 0.0 and np.all(np.asarray(w2.guard_scale) == 1.0)
    w3 = dem.World()
    w3.set_state(s)
    assert w3.params.guard == 0.8 and np.asarray(w3.guard_scale)[0] == np.asarray(w.guard_scale)[0]


def test_step_zero_prepares_the_state_as_placed():
    # step(0) evaluates the placed state (pebble positions, forces) without stepping
    w = dem.World()
    w.add_clump(np.array([[-0.2 * MM, 0, 0.3 * MM], [0.2 * MM, 0, 0.3 * MM]]), 1 * MM, 2 * MM, 0.5)
    w.step(0)
    assert w.steps_done == 0
    p = np.asarray(w.pebble_positions)
    c, s = math.cos(0.5), math.sin(0.5)
    assert p[1] == pytest.approx([1 * MM + 0.2 * MM * c, 2 * MM + 0.2 * MM * s], abs=1e-12)
    assert np.asarray(w.forces)[0, 1] == pytest.approx(float(w.masses[0]) * -9.81, rel=1e-12)
