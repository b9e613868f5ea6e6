"""sim_harness/trot_metrics.py and trot_plots.py on synthetic trotting logs whose metrics are known by
construction: a diagonal trot of 0.25 s steps on a 5 cm platform, then single defects (a late leg, a low
swing, a yaw offset, a QP failure, ...). Euler angles are cross-checked against scipy's ZYX."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim_harness import trot_metrics as TM
from sim_harness import trot_plots as TP

DT = 0.002
PRE, POST, STEP = 250, 250, 125          # ticks: 0.5 s stance, 0.25 s steps, 0.5 s stance
N_STEPS = 8
PAIRS = ((0, 3), (1, 2))                 # fl+hr swing on odd steps, fr+hl on even ones
GROUND, LIFT, SPEED, BASE_Z = 0.05, 0.06, 0.8, 0.4
TOUCHDOWN_LAG = 5                        # s_contact reports touchdown 5 ticks after s_control
LIMITS = ("fell", "qp_failures", "final_base_err_m", "final_yaw_err_rad", "roll_pitch_max_rad",
          "diagonal_fraction", "swing_clearance_min_m")


def set_attitude(log, roll, pitch, yaw):
    log["q"][:, 3:7] = Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll]).as_quat()   # x y z w


def trot_log(step_ticks=None, lift=None, late=0, step_before=0, final_switch=True):
    """A trot of len(step_ticks) steps; lift[(step, leg)] overrides a swing's peak height; `late` ticks:
    the second leg of each pair (hr, hl) leaves stance that late in s_control (a three-legged phase)."""
    step_ticks = [STEP] * N_STEPS if step_ticks is None else step_ticks
    lift = lift or {}
    K = PRE + sum(step_ticks) + POST
    t = np.arange(K) * DT
    T_b = float(t[PRE])
    step = np.full(K, step_before)
    s = np.ones((K, 4), int)
    contact = np.ones((K, 4), int)
    gz = np.full((K, 4), GROUND)
    foot = np.zeros((K, 4, 3))
    foot[:, :, 2] = GROUND
    a = PRE
    for i, n in enumerate(step_ticks, 1):
        step[a:a + n] = i
        for j, leg in enumerate(PAIRS[(i - 1) % 2]):
            lag = late if j == 1 else 0
            s[a + lag:a + n, leg] = 0
            contact[a + lag:a + n + TOUCHDOWN_LAG, leg] = 0
            foot[a:a + n, leg, 2] += lift.get((i, leg), LIFT) * np.sin(np.pi * np.arange(n) / (n - 1))
        a += n
    step[a:] = len(step_ticks) + 1 if final_switch else len(step_ticks)
    trot_s = sum(step_ticks) * DT
    x = SPEED * np.clip(t - T_b, 0.0, trot_s)
    base_ref = np.c_[x, np.zeros(K), np.full(K, BASE_Z)]
    q = np.zeros((K, 23))
    q[:, 0:3] = base_ref
    k = np.arange(K) - PRE
    ph = 2 * np.pi * k / 100
    log = dict(
        t=t, period=DT, q=q, base_ref=base_ref, yaw_ref=np.zeros(K),
        base_ref_end=np.array([SPEED * trot_s, 0.0, BASE_Z]), yaw_ref_end=0.0,
        s_control=s, s_contact=contact, step=step, foot=foot, ground_z=gz,
        leg_p=np.stack([np.c_[0.2 + 0.03 * np.cos(ph + i), np.zeros(K), -0.1 + 0.01 * np.sin(ph + i)]
                        for i in range(4)], axis=1),
        foot_b=np.stack([np.c_[0.2 + 0.08 * np.cos(ph + i), np.zeros(K), -0.4 + 0.03 * np.sin(ph + i)]
                         for i in range(4)], axis=1),
        com=base_ref + [0.01, 0.0, -0.05], com_ref=base_ref + [0.0, 0.0, -0.05],
        p_Gb_z=np.full(K, -0.05), p_Gb_z_ref=np.full(K, -0.05),
        tau=np.sin(np.outer(t, np.arange(1, 13))), status=np.zeros(K, int),
        tick_us=40.0 + 20.0 * (np.arange(K) % 3),          # 40, 60, 80 equally often: median 60
        wall_s=K * DT / 2, fell=False, fell_time=None, T_sw=STEP * DT, T_b=T_b,
    )
    set_attitude(log, np.where(k >= 0, 0.05 * np.sin(ph), 0.0), np.where(k >= 0, 0.03 * np.cos(ph), 0.0),
                 np.zeros(K))
    return log


def test_rpy_is_zyx_euler_of_the_quaternion():
    rng = np.random.default_rng(3)
    eul = np.c_[rng.uniform(-np.pi, np.pi, 200), rng.uniform(-1.4, 1.4, 200), rng.uniform(-np.pi, np.pi, 200)]
    quat = Rotation.from_euler("ZYX", eul).as_quat() * rng.uniform(0.5, 2.0, (200, 1))   # not unit
    got = TM.rpy(quat)
    assert np.allclose(got[:, ::-1], eul, atol=1e-9)
    assert np.allclose(TM.wrap([3 * np.pi / 2, -3 * np.pi / 2, 0.1]), [-np.pi / 2, np.pi / 2, 0.1])


def test_perfect_trot():
    log = trot_log()
    m = TM.metrics(log)
    K = len(log["t"])
    assert m["fell"] is False and m["fell_time_s"] is None
    assert m["qp_failures"] == 0
    assert m["steps"] == N_STEPS
    assert m["step_period_s"] == pytest.approx([0.25, 0.25], abs=1e-9)
    assert m["step_period_ref_s"] == pytest.approx(0.25)
    assert m["final_base_err_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["final_yaw_err_rad"] == pytest.approx(0.0, abs=1e-12)
    assert m["base_xy_rms_err_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["yaw_rms_err_rad"] == pytest.approx(0.0, abs=1e-12)
    assert m["roll_pitch_max_rad"] == pytest.approx(0.05, abs=1e-12)
    assert m["diagonal_fraction"] == 1.0          # s_contact's late touchdowns do not count
    assert m["swing_clearance_min_m"] == pytest.approx(LIFT, abs=1e-12)   # above the platform, not z = 0
    assert m["swing_phases"] == 2 * N_STEPS
    assert m["contact_agreement_fraction"] == pytest.approx(1 - N_STEPS * TOUCHDOWN_LAG / (K - PRE))
    assert m["tick_us_median"] == 60.0
    assert m["realtime_factor"] == pytest.approx(2.0)
    assert m["passed"] is True and m["failed_checks"] == []
    assert TM.check(m) == (True, [])


def test_step_index_one_through_the_initial_stance_counts_the_same_steps():
    m0, m1 = TM.metrics(trot_log(step_before=0)), TM.metrics(trot_log(step_before=1))
    assert m1["steps"] == m0["steps"] == N_STEPS
    assert m1["step_period_s"] == pytest.approx(m0["step_period_s"], abs=1e-12)


def test_step_periods_median_and_max():
    ticks = [STEP] * N_STEPS
    ticks[4] = 150                                                          # one 0.3 s step
    m = TM.metrics(trot_log(step_ticks=ticks))
    assert m["steps"] == N_STEPS
    assert m["step_period_s"] == pytest.approx([0.25, 0.30], abs=1e-9)
    m = TM.metrics(trot_log(final_switch=False))                           # the last step never closes
    assert m["steps"] == N_STEPS - 1 and m["step_period_s"] == pytest.approx([0.25, 0.25], abs=1e-9)


def test_yaw_errors_are_wrapped():
    log = trot_log()
    K = len(log["t"])
    log["yaw_ref"][:] = 3.1
    log["yaw_ref_end"] = 3.1
    set_attitude(log, np.zeros(K), np.zeros(K), np.full(K, 3.2))   # 3.2 rad comes out of the quaternion as 3.2 - 2π
    m = TM.metrics(log)
    assert m["final_yaw_err_rad"] == pytest.approx(0.1, abs=1e-9)
    assert m["yaw_rms_err_rad"] == pytest.approx(0.1, abs=1e-9)
    assert m["passed"]
    set_attitude(log, np.zeros(K), np.zeros(K), np.full(K, 2.9))
    m = TM.metrics(log)
    assert m["final_yaw_err_rad"] == pytest.approx(-0.2, abs=1e-9)   # signed, checked as |err|
    assert m["failed_checks"] == ["final_yaw_err_rad"]


def test_base_position_errors():
    log = trot_log()
    log["q"][:, 0:2] += [0.06, 0.08]
    m = TM.metrics(log)
    assert m["base_xy_rms_err_m"] == pytest.approx(0.1) and m["final_base_err_m"] == pytest.approx(0.1)
    assert m["passed"]
    log["q"][-1, 0:2] += [0.18, 0.24]                                   # ends 0.4 m off the plan's end
    m = TM.metrics(log)
    assert m["final_base_err_m"] == pytest.approx(0.4)
    assert m["base_xy_rms_err_m"] == pytest.approx(np.sqrt((0.01 * (len(log["t"]) - 1) + 0.16) / len(log["t"])))
    assert m["failed_checks"] == ["final_base_err_m"]


def test_roll_pitch_only_after_T_b():
    log = trot_log()
    K = len(log["t"])
    pitch = np.zeros(K)
    pitch[100] = 0.3                                                    # during the initial stance: ignored
    set_attitude(log, np.zeros(K), pitch, np.zeros(K))
    assert TM.metrics(log)["roll_pitch_max_rad"] == pytest.approx(0.0, abs=1e-12)
    pitch[PRE + 400] = -0.2
    set_attitude(log, np.zeros(K), pitch, np.zeros(K))
    m = TM.metrics(log)
    assert m["roll_pitch_max_rad"] == pytest.approx(0.2, abs=1e-12)
    assert m["failed_checks"] == ["roll_pitch_max_rad"]


def test_three_legged_phases_lower_the_diagonal_fraction():
    m = TM.metrics(trot_log(late=10))                                   # 10 of 125 swing ticks with one leg
    assert m["diagonal_fraction"] == pytest.approx(115 / 125)
    assert m["swing_clearance_min_m"] == pytest.approx(LIFT)            # the late legs still peak mid-step
    assert m["passed"]
    m = TM.metrics(trot_log(late=40))
    assert m["diagonal_fraction"] == pytest.approx(85 / 125)
    assert m["failed_checks"] == ["diagonal_fraction"]


def test_swing_clearance_is_the_lowest_peak_and_ignores_short_phases():
    m = TM.metrics(trot_log(lift={(4, 2): 0.02}))                       # hl's swing of step 4 stays low
    assert m["swing_clearance_min_m"] == pytest.approx(0.02, abs=1e-12)
    assert m["failed_checks"] == ["swing_clearance_min_m"]
    for ticks, counted in ((24, False), (25, True)):                    # 0.048 s: ignored, 0.05 s: counted
        log = trot_log()
        log["s_control"][50:50 + ticks, 1] = 0                          # fr flickers to swing, foot down
        m = TM.metrics(log)
        assert m["swing_phases"] == 2 * N_STEPS + counted
        assert m["swing_clearance_min_m"] == pytest.approx(0.0 if counted else LIFT, abs=1e-12)
        assert m["diagonal_fraction"] == pytest.approx(N_STEPS * STEP / (N_STEPS * STEP + ticks))


def test_a_swing_cut_by_the_end_of_the_log_is_not_judged():
    log = trot_log()
    K = len(log["t"])
    log["s_control"][K - 40:, 0] = 0                                    # fl lifts in the last 0.08 s
    m = TM.metrics(log)
    assert m["swing_phases"] == 2 * N_STEPS and m["swing_clearance_min_m"] == pytest.approx(LIFT)


def test_qp_failure_fall_and_a_robot_that_never_steps():
    log = trot_log()
    log["status"][700] = 5
    m = TM.metrics(log)
    assert m["qp_failures"] == 1 and m["failed_checks"] == ["qp_failures"]
    log.update(fell=True, fell_time=2.0)
    m = TM.metrics(log)
    assert m["fell"] and m["fell_time_s"] == 2.0
    assert set(m["failed_checks"]) == {"qp_failures", "fell"}
    log = trot_log(step_ticks=[])                                        # stands still: nothing to judge
    m = TM.metrics(log)
    assert m["steps"] == 0 and m["step_period_s"] is None
    assert m["diagonal_fraction"] is None and m["swing_clearance_min_m"] is None
    assert set(m["failed_checks"]) == {"diagonal_fraction", "swing_clearance_min_m"}


def test_check_fails_exactly_the_missed_thresholds():
    log = trot_log(late=40, lift={(3, 0): 0.01})
    log["status"][900] = 2
    log["q"][:, 0] += 0.5
    m = TM.metrics(log)
    assert set(m["failed_checks"]) == {"diagonal_fraction", "swing_clearance_min_m", "qp_failures",
                                       "final_base_err_m"}
    assert not m["passed"]
    assert set(TM.THRESHOLDS) == set(LIMITS)
    good = TM.metrics(trot_log())
    for key in LIMITS:                                                   # each threshold alone, at its limit
        mm = dict(good)
        lim = TM.THRESHOLDS[key]
        if key == "fell":
            mm[key] = True
        elif key in ("diagonal_fraction", "swing_clearance_min_m"):
            assert TM.check({**mm, key: lim})[0]
            mm[key] = lim - 1e-6
        else:
            assert TM.check({**mm, key: lim})[0]
            mm[key] = lim + 1e-6 if key != "qp_failures" else 1
        assert TM.check(mm) == (False, [key])


def test_npz_round_trip_gives_the_same_metrics(tmp_path):
    log = trot_log(late=10)
    path = tmp_path / "log.npz"
    np.savez(path, **{k: v for k, v in log.items() if v is not None})
    with np.load(path) as z:
        assert TM.metrics(z) == TM.metrics(log)


def test_plot_writes_every_panel(tmp_path):
    log = trot_log(late=10)
    log["status"][700] = 1
    log.update(fell=True, fell_time=2.5)
    paths = TP.plot(log, str(tmp_path / "plots"), "quad_trot")
    names = sorted(p.rsplit("/", 1)[-1] for p in paths)
    assert names == sorted(f"quad_trot_{p}.png" for p in
                           ("path", "position", "loops", "step_periods", "attitude", "torques", "gait", "errors"))
    for p in paths:
        with open(p, "rb") as fh:
            data = fh.read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert len(TP.plot(trot_log(step_ticks=[]), str(tmp_path), "stand")) == len(names)   # no steps to draw


def test_late_landings_and_windows_for_the_errors_panel():
    """The shaded spans of trot_errors.png: the part of each step beyond T_sw, each push window, and each
    terrain feature while the base reference is near it."""
    import json
    n = STEP
    log = trot_log(step_ticks=[n, n + 30, n, n])
    log["T_sw"] = np.array(n * DT)
    t = np.asarray(log["t"], float)
    (a, b), = TP.late_landings(log)                    # the second step is 30 ticks longer than T_sw
    assert a == pytest.approx(t[PRE + n] + n * DT) and b == pytest.approx(t[PRE + 2 * n + 30])
    log["pushes"] = np.array([[1.0, 0.5, 0.0, 100.0, 0.0]])
    ref = np.zeros((t.size, 3))
    ref[:, 0] = np.linspace(0.0, 4.0, t.size)
    log["base_ref"] = ref
    log["features"] = np.array(json.dumps([{"name": "stairs", "x_start": 2.0, "x_end": 2.5}]))
    w = TP.windows(log)
    assert w[0] == ("push", 1.0, 1.5)
    name, a, b = w[1]
    near = t[(ref[:, 0] > 1.4) & (ref[:, 0] < 3.1)]
    assert name == "stairs" and (a, b) == (near[0], near[-1])
