"""The rough course of thesis S5-5 (sim_harness/quad_course.py): heights equal MuJoCo's ray casts, the
seeds draw within the documented ranges, and the plan turns the path and the yaw with the roads."""
import math

import mujoco
import numpy as np
import pytest

from sim_harness import quad_course as C
from sim_harness.legged_generator import BaseProfile
from sim_harness.mujoco_robot import MujocoRobot


def _ray(robot, x, y):
    m, d = robot.model, robot.data
    d.qpos[2] = -5.0           # the robot under the floor, out of the rays
    mujoco.mj_forward(m, d)
    gid = np.zeros(1, np.int32)
    return 3.0 - mujoco.mj_ray(m, d, np.array([x, y, 3.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)


@pytest.mark.parametrize("seed", [None, 5])
def test_heights_match_ray_casts(seed):
    t = C.build(seed)
    robot = MujocoRobot("quad_isir", terrain=t)
    rng = np.random.default_rng(1)
    pts = [(x, y) for x in np.linspace(0.8, 3.2, 25) for y in (-0.3, 0.2)]          # stairs
    for f in t.features[1:]:                                                          # around every bump
        c, u = np.asarray(f["centre"]), np.asarray(f["direction"])
        pts += [tuple(c + rng.uniform(-0.5, 0.5) * u + rng.uniform(-0.7, 0.7) * np.array([-u[1], u[0]]))
                for _ in range(12)]
    worst = max(abs(t.height(x, y) - _ray(robot, x, y)) for x, y in pts)
    assert worst < 1e-6
    assert max(t.height(x, y) for x, y in pts) > 0.02                                # the rays hit features


def test_canonical_course_and_seeds():
    base = C.build(None)
    assert [f["name"] for f in base.features] == ["stairs"] + ["bump2"] * 2 + ["bump3_left"] * 3 + ["bump3_right"] * 2
    assert np.allclose(base.features[0]["rises_m"], [0.03, 0.03, 0.03, -0.045, -0.045])
    assert C.build(0).features == base.features                                       # seed 0 is canonical
    for seed in (1, 2, 3):
        t = C.build(seed)
        rises = np.array(t.features[0]["rises_m"])
        assert np.all((rises[:3] >= 0.7 * C.STAIR_RISE) & (rises[:3] <= 1.3 * C.STAIR_RISE))
        assert abs(rises.sum()) < 1e-12 and np.allclose(rises[3], rises[4])          # back to the floor
        for f, f0 in zip(t.features[1:], base.features[1:]):
            assert 0.7 <= f["height_m"] / f0["height_m"] <= 1.3
            assert abs(f["t_centre"] - f0["t_centre"]) <= C.SHIFT_S
        assert t.features != base.features


def test_plan_turns_with_the_roads():
    segs, yaw = C.plan_segments()
    prof = BaseProfile(0.0, np.zeros(1), np.zeros(1), [d for d, _ in yaw], [np.array([w]) for _, w in yaw])
    end = sum(d for d, _ in yaw)
    assert prof.eval(end + 1.0)[0][0] == pytest.approx(math.pi / 2, abs=1e-12)       # +y at the end
    path = C.planned_path()
    for tc, heading in [(C.BUMP2_T[0], 45.0), (C.BUMP3_LEFT_T[0], 90.0)]:
        _, v = path(tc)
        assert math.degrees(math.atan2(v[1], v[0])) == pytest.approx(heading, abs=1e-9)
        assert np.linalg.norm(v) == pytest.approx(C.SPEED, abs=1e-12)
