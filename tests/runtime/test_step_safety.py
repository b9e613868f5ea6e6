"""The generated step on hostile inputs (tests/data/hostile/tick/cases.toml): every failure writes zero
torque and a filled info before returning, a QP failure never hands out a torque beyond the actuator
limits, a base quaternion is normalized within WBC_QUAT_NORM_TOL and rejected beyond it."""
import ctypes as ct
import math
import os
import re
import tomllib

import numpy as np
import pytest

from conftest import REPO
from codegen import abi
from sim_harness.oracle import load_control_model
from sim_harness.wbc_library import PD, Config, GeneratedTick, Info, Settings, reference_struct
from test_tick import controller, tick_input

CASES = tomllib.load(open(os.path.join(REPO, "tests", "data", "hostile", "tick", "cases.toml"), "rb"))
HEADER = open(os.path.join(REPO, "runtime_c", "include", "wbc_tick.h")).read()
STATUS = {m.name: m.value for m in abi.TICK_STATUS.members}
# a header constant's double value: NAME 1e-6, WBC_R(1e-6) or WBC_PICK(1e-6, <float value>) (wbc_real.h)
_DOUBLE = r"(?:WBC_R\(|WBC_PICK\()?([-+0-9.eE]+)"
RELAX = float(re.search(r"#define WBC_TICK_RELAX " + _DOUBLE, HEADER).group(1))
SENTINEL = 12345.678
_TICKS: dict = {}
_MODELS: dict = {}


def oracle_model(robot):
    """The oracle's control model of the robot (limits, nominal posture, wheel indices)."""
    if robot not in _MODELS:
        _MODELS[robot] = load_control_model(robot)
    return _MODELS[robot]


def tick(robot, kind):
    if (robot, kind) not in _TICKS:
        _TICKS[robot, kind] = GeneratedTick(robot, kind)
    return _TICKS[robot, kind]


def tau_bound(cm):
    """The documented bound: tau_max + WBC_TICK_TAU_SLACK(tau_max) = 1e-6 tau_max + 2 RELAX."""
    return np.array(cm.tau_max) * (1 + 1e-6) + 2 * RELAX


def call(g, q, v, ref, case):
    """One step as the case describes; returns (status, tau, info)."""
    keep = []
    r = reference_struct(ref, g.manifest.frame_tasks, keep)
    for key, val in case.get("ref", {}).items():
        setattr(r, key, (ct.c_double * len(val))(*val))
    config = Config.from_buffer_copy(g.config)
    for key, val in case.get("config", {}).items():
        setattr(config, key, (ct.c_double * len(val))(*val) if isinstance(val, list) else val)
    settings = Settings.from_buffer_copy(g.settings)
    for key, val in case.get("settings", {}).items():
        setattr(settings, key, val)
    work = np.zeros(g.work.size + 2)
    size = g.work.nbytes - 8 + case.get("work_bytes", 0)
    ptr = work.ctypes.data + case.get("work_offset", 0)
    tau = np.full(oracle_model(g.robot).na, SENTINEL)
    info = Info()
    ct.memset(ct.byref(info), 0x5A, ct.sizeof(info))
    q, v = np.ascontiguousarray(q, float), np.ascontiguousarray(v, float)
    null = case.get("null")
    args = [None if null == "config" else ct.byref(config),
            None if null == "q" else q.ctypes.data_as(PD), None if null == "v" else v.ctypes.data_as(PD),
            None if null == "ref" else ct.byref(r), ct.byref(settings), None if null == "work" else ptr,
            size, tau.ctypes.data_as(PD), ct.byref(info)]
    st = g.step_fn(*args)
    return st, tau, info


def state(case, cm):
    q, v, _, ref = tick_input(cm, case.get("seed", 0), calm=not case.get("wild", False))
    if "quat" in case:
        q[3:7] = case["quat"]
    if "q_at" in case:
        q[int(case["q_at"][0])] = case["q_at"][1]
    if "v_at" in case:
        v[int(case["v_at"][0])] = case["v_at"][1]
    if "v_all" in case:
        v[:] = case["v_all"]
    return q, v, ref


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_step_input(name):
    case = CASES[name]
    robot, kind = case.get("robot", "towr_isir"), case.get("controller", "phqp")
    g = tick(robot, kind)
    q, v, ref = state(case, oracle_model(g.robot))
    st, tau, info = call(g, q, v, ref, case)
    assert st == STATUS[case["status"]], (name, st, g.lib.wbc_tick_status_message(st))
    assert info.status == st
    assert np.all(np.isfinite(tau)) and not np.any(tau == SENTINEL)
    if case["tau"] == "zero":
        assert np.all(tau == 0.0), tau
        if st != STATUS["WBC_TICK_QP_FAILED"]:   # a QP failure reports the forces of the torque it gives
            assert all(f == 0.0 for f in info.contact_forces)
    elif case["tau"] == "limits":
        assert np.all(np.abs(tau) <= tau_bound(oracle_model(g.robot))), tau
    else:                                    # "unit": the same state with the quaternion normalized
        qn = q.copy()
        qn[3:7] /= np.linalg.norm(qn[3:7])
        st_n, tau_n, _ = call(g, qn, v, ref, {})
        assert st_n == 0
        assert np.max(np.abs(tau - tau_n)) <= 1e-12 * max(1.0, np.max(np.abs(tau_n)))


def test_every_status_is_exercised():
    """The corpus covers every failure status the step can return before the QP."""
    used = {CASES[c]["status"] for c in CASES}
    for s in ("WBC_TICK_NULL_INPUT", "WBC_TICK_INVALID_CONFIG", "WBC_TICK_WORK_TOO_SMALL",
              "WBC_TICK_NONFINITE_INPUT", "WBC_TICK_QP_FAILED", "WBC_TICK_INVALID_SETTINGS",
              "WBC_TICK_OUT_OF_RANGE", "WBC_TICK_BAD_QUATERNION"):
        assert s in used, s


def test_failure_after_a_good_tick_leaves_no_stale_torque():
    """A good tick, then a bad one into the same buffers: zero torque, not the previous one."""
    g = GeneratedTick("towr_isir", "phqp")
    q, v, _, ref = tick_input(oracle_model(g.robot), 1, calm=True)
    good = g.compute(q, v, ref)
    assert good["status"] == 0 and np.max(np.abs(good["tau"])) > 1.0
    q[3:7] = 0.0
    bad = g.compute(q, v, ref)
    assert bad["status"] == STATUS["WBC_TICK_BAD_QUATERNION"] and np.all(bad["tau"] == 0.0)


def test_quaternion_tolerance_is_the_documented_one():
    """Norms 1 +- 0.99 WBC_QUAT_NORM_TOL run (normalized), 1 +- 1.01 WBC_QUAT_NORM_TOL are rejected."""
    tol = float(re.search(r"#define WBC_QUAT_NORM_TOL " + _DOUBLE, HEADER).group(1))
    g = tick("towr_isir", "phqp")
    q, v, ref = state({}, oracle_model(g.robot))
    unit = q[3:7] / np.linalg.norm(q[3:7])
    for scale, ok in ((1 + 0.99 * tol, True), (1 - 0.99 * tol, True), (1 + 1.01 * tol, False),
                      (1 - 1.01 * tol, False)):
        qq = q.copy()
        qq[3:7] = unit * scale
        st, tau, _ = call(g, qq, v, ref, {})
        assert (st == 0) == ok, (scale, st)


def test_motion_generator_checks_the_quaternion():
    from sim_harness.motion_oracle import MotionRef
    from sim_harness.wbc_library import GeneratedMotion
    g = tick("towr_isir", "phqp")
    m = GeneratedMotion("towr_isir", lib=g.lib, manifest=g.manifest)
    q, v, _ = state({}, oracle_model(g.robot))
    ref = MotionRef(com_vel=np.zeros(2), com_acc=np.zeros(2))
    good = m.generate(q, v, ref)
    assert good["status"] == 0
    for quat, status in (([0, 0, 0, 0], -8), ([0, 0, 0, 2.0], -8), ([0, 0, 0, math.nan], -4)):
        qq = q.copy()
        qq[3:7] = quat
        out = m.generate(qq, v, ref)
        assert out["status"] == status and np.all(out["upsilon"] == 0.0)
    vv = v.copy()
    vv[7] = 1e150
    assert m.generate(q, vv, ref)["status"] == -9


def test_whole_wheel_turns_change_nothing():
    """A continuous wheel 20 000 turns further (its reference too) gives the same torque: large angles
    below WBC_MAX_ABS_JOINT are states, not faults (to the precision of an angle of 1.3e5 rad)."""
    g = tick("towr_isir", "phqp")
    q, v, ref = state({}, oracle_model(g.robot))
    st0, tau0, _ = call(g, q, v, ref, {})
    turns = 2 * np.pi * 20000
    q2 = q.copy()
    q2[np.array(oracle_model(g.robot).wheel_v) + 1] += turns
    ref2 = dict(ref, wheel_pos=np.asarray(ref["wheel_pos"]) + turns)
    st2, tau2, _ = call(g, q2, v, ref2, {})
    assert st0 == st2 == 0
    assert np.max(np.abs(tau2 - tau0)) <= 1e-6 * np.max(np.abs(tau0))


@pytest.mark.parametrize("gain", list(abi.gain_sizes()))
def test_every_gain_of_the_abi_is_checked(gain):
    """A NaN or negative value in any gain of the ABI (codegen/abi.py) is WBC_TICK_INVALID_CONFIG with zero
    torque: the runtime checks the gains through the generated WBC_CONFIG_GAINS list, so a gain added to
    the ABI is checked without another edit."""
    g = tick("towr_isir", "phqp")
    q, v, ref = state({}, oracle_model(g.robot))
    size = abi.gain_sizes()[gain]
    for bad in (math.nan, -1.0):
        value = [0.0] * (size - 1) + [bad] if size > 1 else bad
        st, tau, info = call(g, q, v, ref, {"config": {gain: value}})
        assert st == STATUS["WBC_TICK_INVALID_CONFIG"] and np.all(tau == 0.0), (gain, bad, st)
