"""The generated legged motion generator of thesis §5.3 (``NAME_wbc_trot`` of lib<robot>_wbc.so, on
``NAME_leg_com`` and runtime_c/src/wbc_trot.c) through ctypes, and the plans it follows.

``GeneratedTrot(robot, plan, T_b=, sigma=, bump=)``: ``step(t, s_contact, q, v) -> (ref, out)`` with ``ref``
the desired-signals dict of the tick (sim_harness/wbc_library.reference_struct keys: com_*, base_rot,
base_omega, contact_active = S_control, leg_pos / leg_vel / leg_acc, com_ang_acc) and ``out`` the
generator's own outputs (a dict of arrays).

A ``Plan`` is the external reference (5.45)–(5.46): segments of (duration, target velocity) for the base
position x, y, z (world) and for the yaw, each a connected Bézier velocity profile.
"""
from __future__ import annotations

import ctypes as ct
from dataclasses import dataclass, field

import numpy as np

from .wbc_library import StepManifest, build_library, generated_folder

D, I = ct.c_double, ct.c_int
PD = ct.POINTER(D)
PI = ct.POINTER(I)


class Profile(ct.Structure):        # wbc_legged_profile (wbc_legged.h)
    _fields_ = [("dim", I), ("n_segments", I), ("t0", D), ("duration", PD), ("velocity", PD), ("v0", PD),
                ("p0", PD)]


class TrotParams(ct.Structure):     # wbc_legged_trot_params
    _fields_ = [("xi", D), ("r_sw", D * 2), ("B", (D * 3) * 4), ("walk_in_trot", I)]


class Params(ct.Structure):         # wbc_trot_params (wbc_trot.h)
    _fields_ = [("nv", I), ("leg_v", (I * 3) * 4), ("m_leg", D), ("m_G", D), ("base_mass", D),
                ("base_com", D * 3), ("base_inertia", D * 9), ("T_b", D), ("T_sw", D), ("sigma", D), ("bump", D),
                ("foothold_kp", D * 2), ("foothold_kv", D * 2), ("foothold_max", D * 2),
                ("trot", TrotParams)]


class PlanStruct(ct.Structure):     # wbc_trot_plan
    _fields_ = [("base", Profile), ("yaw", Profile)]


class GaitState(ct.Structure):      # wbc_gait_state (wbc_legged.h)
    _fields_ = [("step", I), ("t_o", D), ("h_start", D), ("s_control", I * 4)]


class State(ct.Structure):          # wbc_trot_state
    _fields_ = [("gait", GaitState), ("latched", I), ("H", D)]


OUTPUT_ARRAYS = (("base_pos", 3), ("base_vel", 3), ("base_acc", 3), ("yaw", 3), ("p_Gb_z", 3), ("com_pos", 3),
                 ("com_vel", 3), ("com_acc", 3), ("base_rot", 9), ("base_omega", 3), ("com_ang_vel", 3),
                 ("com_ang_acc", 3), ("leg_pos", 12), ("leg_vel", 12), ("leg_acc", 12), ("leg_now", 12))


class Output(ct.Structure):         # wbc_trot_output
    _fields_ = ([("s_control", I * 4), ("n_level", I), ("mode", I), ("step", I), ("switched", I)]
                + [(name, D * n) for name, n in OUTPUT_ARRAYS] + [("H", D)])


@dataclass
class Plan:
    """Base x, y, z and yaw as connected velocity Béziers (5.45): each a start position and a list of
    (duration [s], target velocity) segments from rest, starting at t0."""
    p0: np.ndarray                        # (3) base position at t0 (world)
    yaw0: float
    segments: list                        # [(duration, (vx, vy, vz))]
    yaw_segments: list = field(default_factory=list)   # [(duration, yaw rate)]
    t0: float = 0.0

    def end(self) -> tuple[np.ndarray, float]:
        """Where the plan rests at its end: the base position and yaw after every segment (the targets'
        velocities held constant after the last segment, so a plan should end at rest)."""
        p = np.asarray(self.p0, dtype=float).copy()
        v = np.zeros(3)
        for d, target in self.segments:        # each ramp is symmetric: the mean of its two ends
            target = np.asarray(target, dtype=float)
            p += d * 0.5 * (v + target)
            v = target
        yaw, w = float(self.yaw0), 0.0
        for d, target in self.yaw_segments:
            yaw += d * 0.5 * (w + target)
            w = float(target)
        return p, yaw


def _profile(keep, t0, p0, segments, dim):
    segs = segments or [(1.0, [0.0] * dim)]
    dur = np.ascontiguousarray([float(d) for d, _ in segs])
    vel = np.ascontiguousarray(np.array([np.atleast_1d(np.asarray(v, dtype=float)) for _, v in segs]).reshape(-1))
    v0 = np.zeros(dim)
    p0 = np.ascontiguousarray(np.atleast_1d(np.asarray(p0, dtype=float)))
    keep += [dur, vel, v0, p0]
    return Profile(dim, len(segs), float(t0), dur.ctypes.data_as(PD), vel.ctypes.data_as(PD), v0.ctypes.data_as(PD),
                   p0.ctypes.data_as(PD))


class GeneratedTrot:
    """``<robot>_wbc_trot``: the generator of thesis §5.3 on the robot's generated leg-CoM kernel."""

    def __init__(self, robot: str, plan: Plan, T_b: float, sigma: float = 1.2, bump: float | None = None,
                 T_sw: float | None = None, folder: str | None = None, library: str | None = None):
        self.manifest = StepManifest.load(folder or generated_folder(robot))
        self.lib = ct.CDLL(library or build_library(robot, folder))
        self.fn = getattr(self.lib, f"{robot}_wbc_trot")
        self.fn.restype = I
        self.fn.argtypes = [ct.POINTER(Params), ct.POINTER(PlanStruct), ct.POINTER(State), D, PI, PD, PD,
                            ct.c_void_p, ct.c_size_t, ct.POINTER(Output)]
        size = getattr(self.lib, f"{robot}_wbc_trot_work_size")
        size.restype = ct.c_size_t
        self.work = np.zeros(size() // 8 + 1)
        self.params = Params()
        getattr(self.lib, f"{robot}_wbc_trot_defaults")(ct.byref(self.params))
        self.params.T_b, self.params.sigma = float(T_b), float(sigma)
        if T_sw is not None:
            self.params.T_sw = float(T_sw)
        self.params.bump = float(bump if bump is not None else 0.0)
        self._keep: list = []
        self.plan = plan
        self.cplan = PlanStruct(_profile(self._keep, plan.t0, plan.p0, plan.segments, 3),
                                _profile(self._keep, plan.t0, [plan.yaw0], [(d, [w]) for d, w in plan.yaw_segments], 1))
        self.state = State()
        self.lib.wbc_trot_init.restype = I
        st = self.lib.wbc_trot_init(ct.byref(self.params), ct.byref(self.state))
        if st != 0:
            raise ValueError(f"wbc_trot_init: status {st}")
        self.out = Output()

    def step(self, t: float, s_contact, q, v):
        sc = np.ascontiguousarray(np.asarray(s_contact, dtype=np.int32))
        q = np.ascontiguousarray(q, dtype=float)
        v = np.ascontiguousarray(v, dtype=float)
        st = self.fn(ct.byref(self.params), ct.byref(self.cplan), ct.byref(self.state), float(t),
                     sc.ctypes.data_as(PI), q.ctypes.data_as(PD), v.ctypes.data_as(PD), self.work.ctypes.data,
                     self.work.nbytes, ct.byref(self.out))
        o = {name: np.array(getattr(self.out, name)[:]) for name, _ in OUTPUT_ARRAYS}
        o.update(status=st, s_control=np.array(self.out.s_control[:]), n_level=self.out.n_level, mode=self.out.mode,
                 step=self.out.step, switched=self.out.switched, H=self.out.H)
        ref = dict(com_pos=o["com_pos"], com_vel=o["com_vel"], com_acc=o["com_acc"], wheel_pos=np.zeros(0),
                   wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=o["base_rot"].reshape(3, 3),
                   base_omega=o["base_omega"], contact_active=o["s_control"], com_ang_acc=o["com_ang_acc"],
                   leg_pos=o["leg_pos"].reshape(4, 3), leg_vel=o["leg_vel"].reshape(4, 3),
                   leg_acc=o["leg_acc"].reshape(4, 3))
        return ref, o
