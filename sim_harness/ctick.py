"""ctypes wrapper of the C tick (runtime_c/src/wbc_tick.c).

:func:`make_config` builds the ``wbc_config`` from :func:`sim_harness.oracle.load_control_model`;
:func:`kernel_outputs_from_measurements` fills the 17 kernel outputs (column-major) from the
reference's :class:`~sim_harness.oracle.Measurements`, so the C can be checked before the generated
kernel exists; :class:`CTick` runs ``wbc_tick_from_kernels``.
"""
from __future__ import annotations

import ctypes as ct
import os
import subprocess

import numpy as np

from codegen import abi
from codegen.build import runtime_dir
from codegen.spec import CONTACT_TASKS
from sim_harness import oracle as R
from sim_harness.wbc_library import (CONTROLLERS, PD, PI, PROJECTORS, Config, D, Info, Reference,  # noqa: F401
                                      Settings, reference_struct)

RUNTIME = runtime_dir()
LIB = os.path.join(RUNTIME, "build", "libwbcrt.so")
TASK_TYPES = abi.TASK_TYPE.keys()

# the ctypes mirrors the generated step's loader uses, and the two only this tool needs
KERNEL_NAMES = abi.KERNEL_OUTPUT_NAMES
Kernels = abi.ctypes_struct("wbc_kernel_outputs")
Views = abi.ctypes_struct("wbc_tick_views")


def load_library(build: bool = True):
    if build:
        subprocess.run(["make", "-s", "-C", RUNTIME], check=True, capture_output=True)
    lib = ct.CDLL(LIB)
    lib.wbc_tick_work_size.restype = ct.c_size_t
    lib.wbc_tick_work_size.argtypes = [ct.POINTER(Config)]
    lib.wbc_tick_from_kernels.restype = ct.c_int
    lib.wbc_tick_from_kernels.argtypes = [ct.POINTER(Config), ct.POINTER(Kernels), PD, PD, ct.POINTER(Reference),
                                          ct.POINTER(Settings), ct.c_void_p, ct.c_size_t, PD, ct.POINTER(Info)]
    lib.wbc_tick_views_get.restype = ct.c_int
    lib.wbc_tick_views_get.argtypes = [ct.POINTER(Config), ct.c_void_p, ct.c_size_t, ct.POINTER(Views)]
    lib.wbc_tick_status_message.restype = ct.c_char_p
    lib.wbc_tick_status_message.argtypes = [ct.c_int]
    return lib


def _d(a):
    a = np.ascontiguousarray(np.asarray(a, dtype=float).ravel())
    return a, a.ctypes.data_as(PD)


def _i(a):
    a = np.ascontiguousarray(np.asarray(a, dtype=np.int32).ravel())
    return a, a.ctypes.data_as(PI)


def sorted_tasks(cm):
    """The spec tasks sorted by level (stable), as reference.build_tasks orders them."""
    return sorted(cm.control.tasks, key=lambda t: t.level)


def frame_tasks(cm):
    """Frame task specs in file order = kernel frame index."""
    return [t for t in cm.control.tasks if t.type == "frame"]


def make_config(cm):
    """(Config, keep-alive list) from a reference ControlModel."""
    keep = []

    def d(a):
        arr, p = _d(a)
        keep.append(arr)
        return p

    def i(a):
        arr, p = _i(a)
        keep.append(arr)
        return p

    g, c = cm.control.gains, cm.control
    ft = [t.name for t in frame_tasks(cm)]
    tasks = sorted_tasks(cm)
    cfg = Config()
    cfg.nv, cfg.na, cfg.nc, cfg.nw, cfg.nf, cfg.ntask = cm.n, cm.na, len(cm.contacts), len(cm.wheel_v), len(ft), len(tasks)
    cfg.act_v = i([int(np.argmax(row)) for row in cm.S])
    cfg.wheel_v = i(cm.wheel_v if cm.wheel_v else [0])
    cfg.task_type = i([TASK_TYPES[t.type] for t in tasks])
    cfg.task_level = i([t.level for t in tasks])
    cfg.task_weight = d([t.weight for t in tasks])
    cfg.task_frame = i([ft.index(t.name) if t.type == "frame" else -1 for t in tasks])
    names = [c.name for c in cm.contacts]
    cfg.task_contact = i([names.index(t.contact) if t.type in CONTACT_TASKS else -1 for t in tasks])
    cfg.q_lower, cfg.q_upper = d(cm.q_lower), d(cm.q_upper)
    cfg.v_max, cfg.tau_max = d(cm.v_max), d(cm.tau_max)
    cfg.wheel_rel_nominal = d(np.concatenate(cm.wheel_rel_nominal))
    cfg.leg_rest = d(np.asarray(cm.leg_rest, dtype=float).ravel())
    cfg.period, cfg.regularization, cfg.damping, cfg.friction = c.period, c.regularization, c.damping, c.friction
    cfg.internal_forces = int(c.internal_forces)
    for name in ("base_pos_min", "base_pos_max", "base_rpy_min", "base_rpy_max"):
        setattr(cfg, name, (D * 3)(*getattr(c, name)))
    for name, val in g.items():
        val = np.asarray(val, dtype=float)
        if val.size == 1:
            setattr(cfg, name, float(val.ravel()[0]))
        else:
            setattr(cfg, name, (D * val.size)(*val))
    return cfg, keep


def kernel_outputs_from_measurements(cm, meas):
    """The kernel outputs as column-major arrays, from oracle.measure (every contact)."""
    ft = frame_tasks(cm)
    fr = [meas.frames[t.frame] for t in ft]
    outs = dict(
        M=meas.M, h=meas.h, Jc=meas.Jc, Jc_dot_v=meas.Jc_dot_v, Rc=np.hstack(meas.Rc), J_G=meas.J_G,
        JG_dot_v=meas.JG_dot_v, com=meas.com, com_vel_k=np.r_[meas.com_vel, meas.k_G], R_b=meas.R_b,
        p_b=meas.p_b, wheel_rel=np.column_stack([p for p, _ in meas.wheel_rel]),
        J_rel=np.vstack([J for _, J in meas.wheel_rel]),
        frame_p=np.column_stack([f[0] for f in fr]) if fr else np.zeros(1),
        frame_R=np.hstack([f[1] for f in fr]) if fr else np.zeros(1),
        frame_J=np.vstack([f[2] for f in fr]) if fr else np.zeros(1),
        frame_Jdot_v=np.concatenate([f[3] for f in fr]) if fr else np.zeros(1),
        p_c=np.asarray(meas.pc).T,
        leg_p=np.column_stack([p for p, _, _ in meas.legs]) if meas.legs else np.zeros(1),
        leg_J=np.vstack([J for _, J, _ in meas.legs]) if meas.legs else np.zeros(1),
        leg_Jdot_v=np.concatenate([a for _, _, a in meas.legs]) if meas.legs else np.zeros(1))
    return {k: np.asarray(v, dtype=float).flatten(order="F") for k, v in outs.items()}


class CTick:
    """The C tick for one robot; ``compute_from_measurements(meas, q, v, ref)``."""

    def __init__(self, robot_or_cm, kind="phqp", projector="qr", lib=None):
        self.cm = R.load_control_model(robot_or_cm) if isinstance(robot_or_cm, str) else robot_or_cm
        self.lib = lib or load_library()
        self.kind, self.projector = kind, projector
        self.cfg, self._keep = make_config(self.cm)
        self.work_size = self.lib.wbc_tick_work_size(ct.byref(self.cfg))
        if self.work_size == 0:
            raise ValueError("wbc_config_check failed")
        self.work = np.zeros(self.work_size // 8 + 1)
        self.settings = Settings(CONTROLLERS[kind], PROJECTORS[projector], 0, 1)

    def _reference(self, ref, keep):
        names = [c.name for c in self.cm.contacts]
        return reference_struct(ref, [t.name for t in frame_tasks(self.cm)], keep,
                                [(t.name, names.index(t.contact) if t.type in CONTACT_TASKS else -1)
                                 for t in sorted_tasks(self.cm)])

    def compute_from_measurements(self, meas, q, v, ref):
        """dict(tau, status, info, views) for one tick fed with the reference's measurements."""
        keep = []
        q, v = self.cm.minimal(q, v)                       # the runtime's coordinates (codegen/mechanism.py)
        kern = kernel_outputs_from_measurements(self.cm, meas)
        K = Kernels()
        for name in KERNEL_NAMES:
            arr, p = _d(kern[name])
            keep.append(arr)
            setattr(K, name, p)
        qa, qp = _d(q)
        va, vp = _d(v)
        keep += [qa, va]
        r = self._reference(ref, keep)
        tau = np.zeros(self.cm.na)
        info = Info()
        st = self.lib.wbc_tick_from_kernels(ct.byref(self.cfg), ct.byref(K), qp, vp, ct.byref(r),
                                            ct.byref(self.settings), self.work.ctypes.data, self.work.nbytes,
                                            tau.ctypes.data_as(PD), ct.byref(info))
        return dict(tau=tau, status=st, info=info, Fc=np.array(info.contact_forces[:3 * self.cfg.nc]),
                    qp_status=list(info.qp_status[:info.n_qp]), qp_iterations=list(info.qp_iterations[:info.n_qp]),
                    message=self.lib.wbc_tick_status_message(st).decode())

    def views(self):
        """Copies of the intermediates of the last tick (numpy, row-major)."""
        vw = Views()
        st = self.lib.wbc_tick_views_get(ct.byref(self.cfg), self.work.ctypes.data, self.work.nbytes, ct.byref(vw))
        if st != 0:
            raise RuntimeError(st)
        n, na, k, T = self.cfg.nv, self.cfg.na, 3 * self.cfg.nc, self.cfg.ntask

        def arr(p, *shape):
            return np.ctypeslib.as_array(p, shape=(int(np.prod(shape)),)).reshape(shape).copy()

        row0, lam0 = list(vw.row0[:T + 1]), list(vw.lam0[:T])
        mt = vw.mtot
        J, Jp, JbT = arr(vw.J, mt, n), arr(vw.J_pre, mt, n), arr(vw.JbarT, mt, n)
        hpre, xdd = arr(vw.h_pre, mt), arr(vw.xdd, mt)
        lam_all = arr(vw.Lam, sum((row0[t + 1] - row0[t]) ** 2 for t in range(T)))
        Npre = arr(vw.N_pre, T, n, n)
        tasks = []
        for t in range(T):
            a, b = row0[t], row0[t + 1]
            m = b - a
            tasks.append(dict(J=J[a:b], J_pre=Jp[a:b], JbarT=JbT[a:b], h_pre=hpre[a:b], xdd=xdd[a:b],
                              Lambda=lam_all[lam0[t]:lam0[t] + m * m].reshape(m, m), N_pre=Npre[t]))
        return dict(Minv=arr(vw.Minv, n, n), Lc=arr(vw.Lc, k, k), Jbar_c=arr(vw.Jbar_c, n, k), N_c=arr(vw.N_c, n, n),
                    h_c=arr(vw.h_c, k), tau_im=arr(vw.tau_im, T, n), tau_ind=arr(vw.tau_ind, n),
                    Gamma=arr(vw.Gamma, n), W=arr(vw.W, na, n), tasks=tasks)
