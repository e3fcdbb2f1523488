"""PFC2D / PFC3D export: no PFC here, so the data file is parsed back and every number compared
with the World it came from and with independent computations (the C++ union properties, a
Monte Carlo integral)."""
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import dem, export

MM = 1e-3


def scene():
    w = dem.World()
    w.set_material("particle", friction=0.3, modulus=4e8, kappa=1.7, beta_n=0.4, beta_s=0.3)
    w.set_material("wall", friction=0.9, modulus=6e9)
    w.add_box(8 * MM, 12 * MM)
    r = 0.4 * MM
    lopsided = np.array([[-0.6 * r, 0, r], [0.4 * r, 0, 0.6 * r], [0.2 * r, 0.5 * r, 0.3 * r]])
    three = np.array([[-0.5 * r, 0, r], [0.5 * r, 0, r], [0, 0.6 * r, r]])
    w.add_clump(lopsided, 2 * MM, 4 * MM, 0.3)
    w.add_clump(three, 5 * MM, 4 * MM, 1.1, density=4000.0)
    w.add_clump(lopsided, 3 * MM, 7 * MM, 2.0)
    w.add_disc(6 * MM, 8 * MM, 0.5 * r)
    w.step(50)      # moving bodies: velocities are exported too
    return w


def monte_carlo(c, n=2_000_000, seed=0):
    lo = (c[:, :2] - c[:, 2:]).min(0)
    hi = (c[:, :2] + c[:, 2:]).max(0)
    p = np.random.default_rng(seed).uniform(lo, hi, (n, 2))
    inside = np.zeros(n, bool)
    for x, y, r in c:
        inside |= (p[:, 0] - x) ** 2 + (p[:, 1] - y) ** 2 <= r * r
    a = inside.mean() * np.prod(hi - lo)
    q = p[inside]
    cx, cy = q.mean(0)
    return a, cx, cy, ((q[:, 1] - cy) ** 2).mean() * a, ((q[:, 0] - cx) ** 2).mean() * a, \
        ((q[:, 0] - cx) * (q[:, 1] - cy)).mean() * a


def test_union_moments_against_discs_the_core_and_monte_carlo():
    one = export.union_moments([[0.3, -0.2, 1.0]])
    np.testing.assert_allclose([one["area"], one["Ixx"], one["Iyy"], one["Ixy"]], [np.pi, np.pi / 4, np.pi / 4, 0],
                               atol=1e-13)
    # a circle inside another, and an exact duplicate, add nothing
    two = export.union_moments([[0, 0, 2], [0.5, 0, 1], [0, 0, 2]])
    np.testing.assert_allclose([two["area"], two["Ixx"], two["Iyy"]], [4 * np.pi, 4 * np.pi, 4 * np.pi], rtol=1e-13)
    c = np.array([[0, 0, 1], [1.2, 0.3, 0.7], [-0.5, 0.8, 0.6], [0.4, -0.5, 0.5]])
    m = export.union_moments(c)
    area, cx, cy, polar = cc._core.union_properties(c)        # the engine's exact union (C++)
    np.testing.assert_allclose([m["area"], m["cx"], m["cy"], m["Ixx"] + m["Iyy"]], [area, cx, cy, polar], rtol=1e-12)
    # the tensor's split into Ixx, Iyy, Ixy: Monte Carlo with 2e6 points (relative error ~1e-3)
    a, mcx, mcy, ixx, iyy, ixy = monte_carlo(c)
    np.testing.assert_allclose([m["Ixx"], m["Iyy"]], [ixx, iyy], rtol=6e-3)
    assert abs(m["Ixy"] - ixy) < 6e-3 * polar
    # rotating the clump by 90 degrees swaps Ixx and Iyy and flips Ixy
    rot = np.column_stack([-c[:, 1], c[:, 0], c[:, 2]])
    mr = export.union_moments(rot)
    np.testing.assert_allclose([mr["Ixx"], mr["Iyy"], mr["Ixy"]], [m["Iyy"], m["Ixx"], -m["Ixy"]], rtol=1e-11,
                               atol=1e-14)


@pytest.mark.parametrize("dim", [2, 3])
def test_pfc_scene_parsed_back_matches_the_world(tmp_path, dim):
    w = scene()
    info = export.to_pfc(w, tmp_path, dim=dim, steps=1000)
    got = export.read_pfc(info["path"])
    t = w.params.thickness
    pos, vel = np.asarray(w.positions), np.asarray(w.velocities)
    pts, rad, body = np.asarray(w.pebble_positions), np.asarray(w.pebble_radii), np.asarray(w.pebble_body)
    assert len(got["templates"]) == len(got["replicates"]) == w.n_bodies
    for rep in got["replicates"]:
        b = rep["id"] - 1
        tp = got["templates"][rep["name"]]
        peb = tp["pebbles"]
        # pebbles: radius and position (template frame + replicate position) = the world's pebbles
        sel = body == b
        world_xy = peb[:, 1:3] + rep["position"][:2]
        np.testing.assert_allclose(peb[:, 0], rad[sel], rtol=1e-15)
        np.testing.assert_allclose(world_xy, pts[sel], rtol=0, atol=1e-12 * MM)
        if dim == 3:
            assert np.all(peb[:, 3] == 0) and rep["position"][2] == 0
        # the replicate sits at the body's centre of mass
        np.testing.assert_allclose(rep["position"][:2], pos[b, :2], rtol=0, atol=1e-12 * MM)
        area, _, _, polar = cc._core.union_properties(np.column_stack([pts[sel], rad[sel]]))
        vol = area * (t if dim == 3 else 1.0)
        np.testing.assert_allclose(tp["volume"], vol, rtol=1e-12)
        # mass: PFC2D per metre of thickness, PFC3D the slab
        mass = rep["density"] * tp["volume"] * (t if dim == 2 else 1.0)
        np.testing.assert_allclose(mass, w.masses[b], rtol=1e-12)
        # inertia for unit density; about z it is the engine's inertia / density
        I = tp["inertia"]
        if dim == 2:
            assert len(I) == 3
            izz = (I[0] + I[1]) * rep["density"] * t
        else:
            assert len(I) == 6 and I[4] == I[5] == 0
            izz = I[2] * rep["density"]
            np.testing.assert_allclose(I[0] + I[1] - I[2], area * t ** 3 / 6, rtol=1e-9)   # slab's thickness terms
        np.testing.assert_allclose(izz, w.inertias[b], rtol=1e-11)
        np.testing.assert_allclose(izz, polar * t * w.masses[b] / (area * t), rtol=1e-11)
        assert tp["position"] == [0.0] * dim
    # velocities of the moving bodies
    att = {a["id"] - 1: a for a in got["attributes"]}
    assert set(att) == {b for b in range(w.n_bodies) if np.any(vel[b] != 0)} and att
    for b, a in att.items():
        np.testing.assert_allclose(a["velocity"][:2], vel[b, :2], rtol=1e-15)
        np.testing.assert_allclose(a["spin"][-1], vel[b, 2], rtol=1e-15)
    # walls, contact models, gravity, time step
    wp = np.asarray(w.wall_points()).reshape(-1, 4)
    assert [x["id"] for x in got["walls"]] == list(range(1, len(wp) + 1))
    for x, seg in zip(got["walls"], wp):
        v = np.array(x["vertices"]).reshape(-1, dim)
        assert np.allclose(v[0, :2], seg[:2]) and np.allclose(v[1, :2], seg[2:])
        if dim == 3:   # two triangles spanning the slab
            assert len(v) == 6 and v[:, 2].min() < -t / 2 and v[:, 2].max() > t / 2
    mp, mw = w.material("particle"), w.material("wall")
    assert got["cmat"][0] == {"emod": mp.modulus, "kratio": mp.kappa, "fric": mp.friction, "dp_nratio": mp.beta_n,
                              "dp_sratio": mp.beta_s, "range": ""}
    assert got["cmat"][1] == {"emod": mw.modulus, "kratio": mw.kappa, "fric": mw.friction, "dp_nratio": mw.beta_n,
                              "dp_sratio": mw.beta_s, "range": "contact type 'pebble-facet'"}
    assert got["gravity"][:2] == list(w.params.gravity)
    assert got["timestep"] == w.dt and got["cycles"] == 1000


def test_pfc_templates_alone(tmp_path):
    """Templates without a scene (a specimen's, say): pebbles about the exact centroid."""
    circles = [np.array([[0, 0, 0.3e-3], [0.2e-3, 0.1e-3, 0.2e-3]]), np.array([[0, 0, 0.5e-3]])]
    temps = [{"circles": c} for c in circles]
    got = export.read_pfc(export.to_pfc(temps, tmp_path, dim=2)["path"])
    assert list(got["templates"]) == ["c0", "c1"] and not got["replicates"]
    for k, c in enumerate(circles):
        tp = got["templates"][f"c{k}"]
        area, cx, cy, polar = cc._core.union_properties(c)
        np.testing.assert_allclose(tp["pebbles"][:, 1:3] + [cx, cy], c[:, :2], atol=1e-15)
        np.testing.assert_allclose([tp["volume"], sum(tp["inertia"][:2])], [area, polar], rtol=1e-12)


def test_pfc_refuses_a_bad_dimension(tmp_path):
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        export.to_pfc(scene(), tmp_path, dim=1)
