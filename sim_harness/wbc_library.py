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

from . import reference as R
from .ctick import CONTROLLERS, PD, PROJECTORS, Info, Reference, Settings, CTick

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def build_library(robot: str) -> str:
    folder = os.path.join(REPO, "generated_c", robot)
    subprocess.run(["make", "-s", "-C", folder, f"RUNTIME={os.path.join(REPO, 'runtime_c')}", "wbc"],
                   check=True, capture_output=True)
    return os.path.join(folder, "build", f"lib{robot}_wbc.so")


class GeneratedTick:
    def __init__(self, robot: str, kind: str = "phqp", projector: str = "qr"):
        self.robot = robot
        self.cm = R.load_control_model(robot)
        self.lib = ct.CDLL(build_library(robot))
        self.step_fn = getattr(self.lib, f"{robot}_wbc_step")
        self.step_fn.restype = ct.c_int
        self.step_fn.argtypes = [PD, PD, ct.POINTER(Reference), ct.POINTER(Settings), ct.c_void_p, ct.c_size_t,
                                 PD, ct.POINTER(Info)]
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
        st = self.step_fn(q.ctypes.data_as(PD), v.ctypes.data_as(PD), ct.byref(r), ct.byref(self.settings),
                          self.work.ctypes.data, self.work.nbytes, self.tau.ctypes.data_as(PD), ct.byref(info))
        dt = time.perf_counter() - t0
        return dict(tau=self.tau.copy(), status=st, message=self.lib.wbc_tick_status_message(st).decode(),
                    qp_status=list(info.qp_status[:info.n_qp]), qp_iterations=list(info.qp_iterations[:info.n_qp]),
                    Fc=np.array(info.contact_forces[:3 * len(self.cm.contacts)]), tick_us=dt * 1e6)

    def step(self, q, v, ref, t=0.0):
        out = self.compute(q, v, ref)
        status = out["qp_status"] if out["status"] in (0, -6) else [out["status"]]
        return out["tau"], dict(qp_status=status, contact_forces=out["Fc"], tick_us=out["tick_us"])
