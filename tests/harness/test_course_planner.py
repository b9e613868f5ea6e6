"""The planner of the ch. 4 scenarios (sim_harness/course_planner.py)."""
import numpy as np
import pinocchio as pin

from sim_harness import course_planner as P
from sim_harness import oracle as R
from sim_harness import terrain


def test_squat_table_is_kinematics():
    """dh(s) is the change of p~_G[z] when the wheel centres rise by s in the base frame: rebuild one
    posture by an independent route (scipy least squares on the leg angles) and compare."""
    from scipy.optimize import least_squares
    depths, dh = P.squat_height_table("towr_isir")
    assert dh[0] == 0.0 and np.all(np.diff(dh) > 0)          # monotone on the planner's range
    cm = R.load_control_model("towr_isir")
    pm, data = cm.pmodel, cm.pmodel.createData()
    s = depths[7]
    legs = [6 + 4 * k + j for k in range(4) for j in range(3)]

    def residual(x):
        q = np.r_[np.zeros(6), 1.0, cm.q_stand]
        q[[i + 1 for i in legs]] = x
        pin.framesForwardKinematics(pm, data, R.pinocchio_q(cm, q))
        return np.concatenate([data.oMf[f].translation - (p + [0, 0, s])
                               for f, p in zip(cm.contact_frames, cm.wheel_rel_nominal)])

    x = least_squares(residual, cm.q_stand[[i - 6 for i in legs]], xtol=1e-14, ftol=1e-14, gtol=1e-14).x
    assert np.max(np.abs(residual(x))) < 1e-9
    q = np.r_[np.zeros(6), 1.0, cm.q_stand]
    q[[i + 1 for i in legs]] = x
    q0 = np.r_[np.zeros(6), 1.0, cm.q_stand]
    com = lambda qq: pin.centerOfMass(cm.pquad, cm.pquad.createData(), R.pinocchio_q(cm, qq))[2]  # noqa: E731
    assert abs((com(q) - com(q0)) - dh[7]) < 1e-9


def test_squat_profile_is_c2_and_deep_enough():
    t = terrain.build("towr_altitude")
    prof = P.squat_profile("towr_isir", t, 0.541)
    xs = np.linspace(0.0, t.length, 4001)
    h = 1e-5
    for x in xs:
        a, m, b = prof(x - h), prof(x), prof(x + h)
        assert abs((b[0] - a[0]) / (2 * h) - m[1]) < 1e-6
        assert abs((b[1] - a[1]) / (2 * h) - m[2]) < 1e-3
    depths, _ = P.squat_height_table("towr_isir")
    for z in t.squat_info:   # under each obstacle: the full depth it needs (base top + margin under it)
        mid = 0.5 * (z["x_start"] + z["x_end"])
        assert prof(mid, squat=True)[0] >= z["required_squat_m"] - 0.02 and prof(mid, squat=True)[0] <= depths[-1]
    assert prof(0.0) == (0.0, 0.0, 0.0) and prof(t.length) == (0.0, 0.0, 0.0)


def test_slow_zones_cover_every_drop():
    for name in ("towr_artificial", "towr_altitude"):
        t = terrain.build(name)
        zones = P.slow_zones(t)
        for f in t.features:
            if "down" in f["name"] or "desk" in f["name"]:
                assert any(a <= f["x_start"] - P.WHEEL_X and f["x_end"] + P.WHEEL_X <= b for a, b in zones), f
            if "up" in f["name"] and "stair" in f["name"]:   # climbs at full speed
                assert not any(a < f["x_end"] + P.WHEEL_X and f["x_start"] - P.WHEEL_X < b for a, b in zones), f
