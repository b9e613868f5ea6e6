"""The generated control tick of a robot, loaded through ctypes: ``lib<robot>_wbc.so`` built from
``generated_c/<robot>`` (kernels + ``<robot>_wbc_step.c``) and runtime_c (QP, linear algebra, the tick).

``GeneratedTick(robot, kind).step(q, v, ref, t) -> (tau, info)`` — the controller interface of
sim_harness/run.py. No Python runs inside the tick: q, v and the references go in, torques come out.
"""
from __future__ import annotations

import ctypes as ct
import os
import subprocess
import time

import numpy as np

from . import oracle as R
from .ctick import (CONTROLLERS, GENERATORS, PD, PROJECTORS, Config, CTick, Info, MotionOutput,
                    MotionReference, Reference, Settings)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def build_library(robot: str) -> str:
    folder = os.path.join(REPO, "generated_c", robot)
    subprocess.run(["make", "-s", "-C", folder, f"RUNTIME={os.path.join(REPO, 'runtime_c')}", "wbc"],
                   check=True, capture_output=True)
    return os.path.join(folder, "build", f"lib{robot}_wbc.so")


class GeneratedTick:
    """``profile``: a robot.toml [gain_profiles.NAME], compiled as ``<robot>_wbc_config_NAME``."""

    def __init__(self, robot: str, kind: str = "phqp", projector: str = "qr", profile: str | None = None):
        self.robot = robot
        self.cm = R.load_control_model(robot, profile)
        self.lib = ct.CDLL(build_library(robot))
        cname = f"{robot}_wbc_config" + ("" if profile in (None, "default") else f"_{profile}")
        self.config = Config.in_dll(self.lib, cname)
        self.step_fn = getattr(self.lib, f"{robot}_wbc_step_with")
        self.step_fn.restype = ct.c_int
        self.step_fn.argtypes = [ct.POINTER(Config), PD, PD, ct.POINTER(Reference), ct.POINTER(Settings), ct.c_void_p,
                                 ct.c_size_t, PD, ct.POINTER(Info)]
        size_fn = getattr(self.lib, f"{robot}_wbc_work_size")
        size_fn.restype = ct.c_size_t
        self.work = np.zeros(size_fn() // 8 + 1)
        self.settings = Settings(CONTROLLERS[kind], PROJECTORS[projector], 0, 1)
        self.actuated_joints = self.cm.actuated
        self._refs = CTick.__new__(CTick)      # borrow its reference-struct builder
        self._refs.cm = self.cm
        self.tau = np.zeros(self.cm.na)
        self.lib.wbc_tick_status_message.restype = ct.c_char_p
        self.lib.wbc_tick_status_message.argtypes = [ct.c_int]

    def compute(self, q, v, ref):
        keep = []
        r = self._refs._reference(ref, keep)
        q = np.ascontiguousarray(q, dtype=float)
        v = np.ascontiguousarray(v, dtype=float)
        info = Info()
        t0 = time.perf_counter()
        st = self.step_fn(ct.byref(self.config), q.ctypes.data_as(PD), v.ctypes.data_as(PD), ct.byref(r),
                          ct.byref(self.settings),
                          self.work.ctypes.data, self.work.nbytes, self.tau.ctypes.data_as(PD), ct.byref(info))
        dt = time.perf_counter() - t0
        return dict(tau=self.tau.copy(), status=st, message=self.lib.wbc_tick_status_message(st).decode(),
                    qp_status=list(info.qp_status[:info.n_qp]), qp_iterations=list(info.qp_iterations[:info.n_qp]),
                    Fc=np.array(info.contact_forces[:3 * len(self.cm.contacts)]), tick_us=dt * 1e6)

    def step(self, q, v, ref, t=0.0):
        out = self.compute(q, v, ref)
        status = out["qp_status"] if out["status"] in (0, -6) else [out["status"]]
        return out["tau"], dict(qp_status=status, contact_forces=out["Fc"], tick_us=out["tick_us"])


class GeneratedMotion:
    """``<robot>_wbc_motion`` of lib<robot>_wbc.so: the ch. 4 motion generators in C.

    ``generate(q, v, ref, generator)`` with ref a sim_harness.motion_oracle.MotionRef returns a dict:
    upsilon, upsilon_dot (n + 6), wheel_vel, wheel_acc, wheel_pos_next (n_w), com_rel, com_rel_vel (3),
    residual_vel, residual_acc, status, message. ``lib``, ``cm``: an already loaded library and control
    model of the robot (a GeneratedTick's), else loaded here."""

    def __init__(self, robot: str, lib: ct.CDLL | None = None, cm: R.ControlModel | None = None):
        self.robot = robot
        self.cm = cm if cm is not None else R.load_control_model(robot)
        self.lib = lib if lib is not None else ct.CDLL(build_library(robot))
        self.fn = getattr(self.lib, f"{robot}_wbc_motion")
        self.fn.restype = ct.c_int
        self.fn.argtypes = [PD, PD, ct.POINTER(MotionReference), ct.c_int, ct.c_void_p, ct.c_size_t,
                            ct.POINTER(MotionOutput)]
        size_fn = getattr(self.lib, f"{robot}_wbc_motion_work_size")
        size_fn.restype = ct.c_size_t
        self.work = np.zeros(size_fn() // 8 + 1)
        self.lib.wbc_motion_status_message.restype = ct.c_char_p
        self.lib.wbc_motion_status_message.argtypes = [ct.c_int]
        self._Ref, self._Out = MotionReference, MotionOutput

    def generate(self, q, v, ref, generator: str = "wholebody") -> dict:
        n, nw = self.cm.n, len(self.cm.wheel_v)
        r = self._Ref()
        r.com_vel = (ct.c_double * 2)(*np.asarray(ref.com_vel, float)[:2])
        r.com_acc = (ct.c_double * 2)(*np.asarray(ref.com_acc, float)[:2])
        r.height_vel, r.height_acc = float(ref.height_vel), float(ref.height_acc)
        if ref.base_omega is not None:
            r.base_omega = (ct.c_double * 3)(*ref.base_omega)
        if ref.base_omega_dot is not None:
            r.base_omega_dot = (ct.c_double * 3)(*ref.base_omega_dot)
        keep = []
        for name in ("joint_vel", "joint_acc"):
            val = getattr(ref, name)
            if val is not None:
                a = np.ascontiguousarray(val, dtype=float)
                keep.append(a)
                setattr(r, name, a.ctypes.data_as(PD))
        q = np.ascontiguousarray(q, dtype=float)
        v = np.ascontiguousarray(v, dtype=float)
        out = self._Out()
        st = self.fn(q.ctypes.data_as(PD), v.ctypes.data_as(PD), ct.byref(r), GENERATORS[generator],
                     self.work.ctypes.data, self.work.nbytes, ct.byref(out))
        N = n + 6
        return dict(status=st, message=self.lib.wbc_motion_status_message(st).decode(),
                    upsilon=np.array(out.upsilon[:N]), upsilon_dot=np.array(out.upsilon_dot[:N]),
                    wheel_vel=np.array(out.wheel_vel[:nw]), wheel_acc=np.array(out.wheel_acc[:nw]),
                    wheel_pos_next=np.array(out.wheel_pos_next[:nw]), com_rel=np.array(out.com_rel),
                    com_rel_vel=np.array(out.com_rel_vel), residual_vel=out.residual_vel,
                    residual_acc=out.residual_acc)
