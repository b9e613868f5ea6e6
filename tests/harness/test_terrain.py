"""sim_harness.terrain: the ch. 4.5 courses load with the robot, height() = MuJoCo ray casts, the thesis
dimensions hold (stones, stairs, slopes, 0.8 m altitude, the asymmetric slope and platform)."""
import math

import mujoco
import numpy as np
import pytest

from sim_harness import terrain
from sim_harness.mujoco_robot import MujocoRobot

ROBOT = "towr_isir"
COURSES = ["towr_artificial", "towr_slopes3d", "towr_altitude", "towr_asymmetric"]
# track lines off the heightfields' grid lines (a ray exactly on a triangle edge may slip through)
TRACK_Y = (-0.613, -0.2517, -0.0071, 0.2477, 0.6117)


@pytest.fixture(scope="module")
def loaded():
    out = {}
    for name in ["flat"] + COURSES:
        for seed in (None, 7):
            t = terrain.build(name, seed)
            out[name, seed] = (t, MujocoRobot(ROBOT, t))
    return out


def _ray_heights(robot, xs, ys):
    m, d = robot.model, robot.data
    d.qpos[2] = -5.0           # the robot out of the way (under the floor)
    mujoco.mj_forward(m, d)
    ob = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "terrain_obstacles")
    gid = np.zeros(1, np.int32)
    out = np.empty((len(xs), len(ys)))
    for i, x in enumerate(xs):
        for k, y in enumerate(ys):
            dist = mujoco.mj_ray(m, d, np.array([x, y, 3.0]), np.array([0.0, 0.0, -1.0]), None, 1, ob, gid)
            out[i, k] = 3.0 - dist
    return out


@pytest.mark.parametrize("name", ["flat"] + COURSES)
@pytest.mark.parametrize("seed", [None, 7])
def test_loads_and_height_matches_ray_casts(loaded, name, seed):
    t, robot = loaded[name, seed]
    assert robot.terrain is t
    plain = MujocoRobot(ROBOT)
    assert robot.model.nq == plain.model.nq and robot.model.nu == plain.model.nu
    xs = np.arange(-0.987, t.length + 1.0, 0.0213)
    ray = _ray_heights(robot, xs, TRACK_Y)
    ours = np.array([[t.height(x, y) for y in TRACK_Y] for x in xs])
    err = np.abs(ray - ours)
    i, k = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 1e-6, f"{name}: height({xs[i]:.4f}, {TRACK_Y[k]}) = {ours[i, k]} vs ray {ray[i, k]}"


@pytest.mark.parametrize("name", COURSES)
def test_surfaces_like_the_floor_and_collide_with_wheels(loaded, name):
    t, robot = loaded[name, None]
    m = robot.model
    floor = m.geom("floor")
    wheel = next(iter(robot.contact_geoms[0]))
    n = 0
    for g in range(m.ngeom):
        if not m.geom(g).name.startswith("terrain_"):
            continue
        n += 1
        np.testing.assert_allclose(m.geom_friction[g], floor.friction)
        assert m.geom_condim[g] == 3
        assert (m.geom_contype[wheel] & m.geom_conaffinity[g]) or (m.geom_contype[g] & m.geom_conaffinity[wheel])
    assert n > 0


def test_wheels_touch_boxes_and_heightfields():
    """Lowered onto the course, the wheels touch the terrain geom (box platform, heightfield)."""
    for name, x, want in [("towr_artificial", 5.0, "terrain_art"), ("towr_slopes3d", 8.0, "terrain_slopes"),
                          ("towr_asymmetric", 4.5, "terrain_asym_slope")]:
        t = terrain.build(name)
        r = MujocoRobot(ROBOT, t)
        m, d = r.model, r.data
        hit = set()
        for dz in np.arange(0.4, -0.05, -0.002):
            d.qpos[0] = x
            d.qpos[2] = r.nominal_base_height + max(t.height(x + sx, sy) for sx in (-0.455, 0.455)
                                                    for sy in (-0.25, 0.25)) + dz
            mujoco.mj_forward(m, d)
            for k in range(d.ncon):
                g1, g2 = int(d.contact[k].geom1), int(d.contact[k].geom2)
                for a, b in ((g1, g2), (g2, g1)):
                    if a in r.geom_to_contact:
                        hit.add(m.geom(b).name)
            if hit:
                break
        assert hit and all(h.startswith(want) for h in hit), (name, hit)


def test_start_is_clear_and_flat():
    for name in ["flat"] + COURSES:
        t = terrain.build(name)
        assert t.flat(0.0), name
        for x in np.linspace(-1.5, 0.85, 30):
            for y in TRACK_Y:
                assert t.height(x, y) == 0.0, (name, x, y)
        for f in t.features:
            assert 0.85 < f["x_start"] < f["x_end"] <= t.length - terrain.FLAT_MARGIN, (name, f)
            assert not t.flat(0.5 * (f["x_start"] + f["x_end"]))
        assert t.flat(t.length)


def _stone_tops(t):
    """Vertical rise of every stone above its base surface, from height() at the stone's middle."""
    out = []
    for s in t.stones:
        xm, ym = 0.5 * (s["x0"] + s["x1"]), 0.5 * (s["y0"] + s["y1"])
        base = s["base_z0"] + s["base_slope"] * (xm - s["field_x0"])
        out.append(t.height(xm, ym) - base)
    return np.array(out)


@pytest.mark.parametrize("name,limit", [("towr_artificial", 0.02), ("towr_altitude", 0.01)])
@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_stone_heights_within_thesis_limits(name, limit, seed):
    t = terrain.build(name, seed)
    rise = _stone_tops(t)
    assert len(rise) > 20
    assert np.all(rise > 0) and np.all(rise <= limit + 1e-12)
    assert rise.max() - rise.min() <= limit          # "the max difference is 0.02 m" (0.01 m on slopes)


def test_artificial_layout():
    t = terrain.build("towr_artificial")
    p = t.params
    assert p["platform_height"] == 0.15
    assert p["platform_x"][1] - p["platform_x"][0] == pytest.approx(15.2)
    x0, x1 = p["stones_x"]
    from sim_harness import scenarios
    x_push = scenarios.get("towr_artificial").trip(9.0)[0]
    assert x0 + 0.5 <= x_push <= x1 - 0.5              # the CoM is on the stones at t = 9 s (the push)
    bar = t.squat_info[0]
    assert bar["x_start"] > p["bump"][0] and bar["x_end"] < p["bump"][0] + p["bump"][1]
    assert 0.02 <= bar["required_squat_m"] <= 0.05    # legs reach ~0.065 m (with the planner's margin)
    assert bar["base_lift_level"] == pytest.approx(p["bump"][2] / 2, abs=2e-3)
    assert p["bump"][2] / 2 < bar["base_lift_rigid"] < p["bump"][2]
    assert t.squat_zones == [(bar["x_start"], bar["x_end"], bar["clearance_z_rel"])]
    hollow = p["hollow"]
    assert t.height(hollow[0] + hollow[1] / 2, 0.25) == pytest.approx(0.15 - hollow[2])
    assert 0.05 <= hollow[2] <= 0.08


@pytest.mark.parametrize("name", COURSES)
@pytest.mark.parametrize("seed", [None, 3])
def test_steps_and_slopes_rollable(name, seed):
    """Vertical steps <= 4 cm (wheel radius 7.5 cm), slopes <= 12 deg, along both wheel tracks."""
    t = terrain.build(name, seed)
    dx = 0.004
    xs = np.arange(0.0, t.length, dx)
    for y in (-0.2517, 0.2477):
        z = np.array([t.height(x, y) for x in xs])
        dz = np.abs(np.diff(z))
        steps = dz[dz > math.tan(math.radians(12.5)) * dx]
        assert np.all(steps <= 0.04 + 1e-9), (name, y, steps.max())
    stone_base = {st["name"]: math.degrees(math.atan(st["base_slope"])) for st in t.stones}
    for b in t.boxes:
        if b.kind == "stone":   # a stone's faces: <= 12 deg against the surface it lies on
            base = stone_base[b.name.rsplit("_", 1)[0]]
            assert abs(math.degrees(b.pitch) - base) <= 12.0 + 1e-9, b.name
        elif b.kind != "obstacle":
            assert abs(math.degrees(b.pitch)) <= 12.0 + 1e-9, b.name
    for hf in t.hfields:
        assert hf.max_slope_deg(-0.6, 0.6) <= 12.0


def test_altitude_layout():
    t = terrain.build("towr_altitude")
    xs = np.arange(0.0, t.length, 0.01)
    z = np.array([t.height(x, 0.2477) for x in xs])
    assert z.max() == pytest.approx(0.8 + t.params["bump"][2], abs=1e-3)   # 0.8 m top (+ the bump under the desk)
    assert z[-1] == 0.0
    desk = [s for s in t.squat_info if s["name"] == "terrain_desk"][0]
    bar = [s for s in t.squat_info if s["name"] == "terrain_door"][0]
    assert desk["ground_z"] == pytest.approx(0.8)
    assert 0.02 <= bar["required_squat_m"] < desk["required_squat_m"] <= 0.05
    assert desk["x_end"] - desk["x_start"] > 0.76                 # longer than the base box
    assert len(t.squat_zones) == 2


@pytest.mark.parametrize("seed", [None, 4])
def test_asymmetric_slope_and_half_platform(seed):
    t = terrain.build("towr_asymmetric", seed)
    p = t.params
    a, b = p["slope_mid"]
    for x in np.linspace(a + 0.01, b - 0.01, 7):
        assert t.height(x, 1.0) - t.height(x, -1.0) == pytest.approx(0.3, abs=1e-6)   # left edge 0.3 higher
        assert t.height(x, 0.0) > t.height(x, -0.25)                                  # rising sideways
    x0 = p["slope_x"][0]
    assert t.height(x0 + 1.0, 0.0) > t.height(x0 + 0.5, 0.0) > 0.0                     # rising forward
    px0, ramp, plen, ph = p["platform"]
    assert ph == 0.2
    for x in np.linspace(px0 + ramp + 0.01, px0 + ramp + plen - 0.01, 7):
        for y in (-0.275, -0.25, -0.225):
            assert t.height(x, y) == pytest.approx(0.2)          # right wheels on the platform
        for y in (0.225, 0.25, 0.275):
            assert t.height(x, y) == 0.0                         # left wheels on the floor


def test_seeds():
    for name in COURSES:
        a, b = terrain.build(name), terrain.build(name)
        assert a.worldbody_xml == b.worldbody_xml and a.assets_xml == b.assets_xml     # None: canonical
        s1, s1b, s2 = terrain.build(name, 1), terrain.build(name, 1), terrain.build(name, 2)
        assert s1.worldbody_xml + s1.assets_xml == s1b.worldbody_xml + s1b.assets_xml
        assert s1.worldbody_xml + s1.assets_xml != s2.worldbody_xml + s2.assets_xml, name
    r1 = _stone_tops(terrain.build("towr_artificial", 1))
    r2 = _stone_tops(terrain.build("towr_artificial", 2))
    assert r1.shape != r2.shape or not np.allclose(r1, r2)
    with pytest.raises(ValueError, match="unknown terrain"):
        terrain.build("moon")


def test_no_terrain_is_the_plain_model():
    r = MujocoRobot(ROBOT)
    assert r.terrain is None
    r2 = MujocoRobot(ROBOT, terrain.build("flat"))
    assert r2.model.ngeom == r.model.ngeom
    np.testing.assert_array_equal(r.model.qpos0, r2.model.qpos0)


def test_plots_with_terrain_keys(tmp_path, monkeypatch):
    """plots.make_all: the ch. 4 panels appear with com_rel_z / features (as run.py stores them: JSON)."""
    import json

    import matplotlib.figure

    from sim_harness import plots
    # draw every panel, skip the rasterisation (the slow part; the PNG writer is matplotlib's)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, path, **kw: open(path, "wb").close())
    t = terrain.build("towr_artificial")
    K = 400
    tt = np.arange(K) * 0.05
    x = np.clip(tt - 1.0, 0.0, None)
    g = np.array([t.height(a, 0.0) for a in x])
    com = np.stack([x, 0.01 * np.sin(tt), 0.47 + g], 1)
    log = dict(t=tt, com=com, com_ref=com + 1e-3, wheel=np.zeros((K, 4)), wheel_ref=np.zeros((K, 4)),
               contact_names=np.array(["fl", "fr", "hl", "hr"]), tau=np.zeros((K, 4)),
               tau_joints=np.array(["fl_haa", "fl_hfe", "fl_kfe", "fl_wfb"]), fn=np.full((K, 4), 245.0),
               tick_us=np.ones(K), qp_fail=np.zeros(K, bool), com_rel_z=np.full(K, 0.03),
               com_rel_z_ref=np.full(K, 0.031), ground_z=g, features=np.array(json.dumps(t.features)))
    assert [s[0] for s in plots.feature_spans(log)] == [f["name"] for f in t.features]
    names = {p.rsplit("/", 1)[-1] for p in plots.make_all(log, str(tmp_path), "t")}
    assert {"com_rel_height.png", "com_lateral_position.png", "course_profile.png", "overview.png"} <= names
    for k in ("features", "com_rel_z", "com_rel_z_ref"):
        del log[k]
    log["ground_z"] = np.zeros(K)
    names = {f for f, _, _ in plots._panels(log)}
    assert names == {"com_forward.png", "com_lateral_height.png", "wheel_angle.png", "leg_torques.png",
                     "normal_forces.png"}


def test_mjcf_insertion_keeps_includes_and_asset_paths(tmp_path):
    """mjcf_with_terrain: <include>s are inlined and relative asset dirs stay relative to the MJCF."""
    from sim_harness.mujoco_robot import mjcf_with_terrain
    (tmp_path / "meshes").mkdir()
    (tmp_path / "part.xml").write_text('<mujoco><worldbody><body name="b" pos="0 0 1"><freejoint/>'
                                       '<geom type="sphere" size="0.1"/></body></worldbody></mujoco>')
    (tmp_path / "m.xml").write_text('<mujoco><compiler meshdir="meshes"/><include file="part.xml"/>'
                                    '<worldbody><geom name="floor" type="plane" size="0 0 1"/></worldbody></mujoco>')
    t = terrain.build("towr_asymmetric")
    xml = mjcf_with_terrain(str(tmp_path / "m.xml"), t)
    assert str(tmp_path / "meshes") in xml and "<include" not in xml
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.body("b").id > 0 and m.nhfield == 1
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "terrain_asym_slope") >= 0
