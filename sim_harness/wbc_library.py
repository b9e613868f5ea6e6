"""The generated control tick of a robot, loaded through ctypes: ``lib<robot>_wbc.so`` built from
``generated_c/<robot>`` (kernels + ``<robot>_wbc_step.c``) and runtime_c (QP, linear algebra, the tick).

``GeneratedTick(robot, kind).step(q, v, ref, t) -> (tau, info)`` — the controller interface of
sim_harness/run.py. No Python runs inside the tick: q, v and the references go in, torques come out.
Everything the loader needs (sizes, joints, frame tasks, profiles) comes from the folder's manifest.json
and the struct layouts from codegen/abi.py: the C path runs without the Pinocchio oracle.

Precision: ``real="float"`` (or the environment variable WBCGEN_REAL=float when ``real`` is not given)
builds and loads ``lib<robot>_wbc_float.so`` (``make wbc REAL=float``); a ``library=`` path is read as
whatever it was built as (its ``wbc_real_size``). The float library's structs hold floats: the loader
converts at the boundary (q, v, references in; torques, forces out as float64 arrays).
"""
from __future__ import annotations

import ctypes as ct
import dataclasses
import functools
import json
import os
import subprocess
import time
from dataclasses import dataclass

import numpy as np

from codegen import abi
from codegen.build import runtime_dir
from codegen.spatial import rpy_rotation

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

D = ct.c_double
PD = ct.POINTER(ct.c_double)
PI = ct.POINTER(ct.c_int)
Config = abi.ctypes_struct("wbc_config")
Reference = abi.ctypes_struct("wbc_reference")
Settings = abi.ctypes_struct("wbc_tick_settings")
Info = abi.ctypes_struct("wbc_tick_info")
MotionReference = abi.ctypes_struct("wbc_motion_reference")
MotionOutput = abi.ctypes_struct("wbc_motion_output")
REALS = {"double": ct.c_double, "float": ct.c_float}


@dataclass(frozen=True)
class RealAbi:
    """The ctypes mirrors of one build's real type (wbc_real: double or float)."""
    real: type

    @property
    def dtype(self):
        return np.float32 if self.real is ct.c_float else np.float64

    @property
    def PR(self):
        return ct.POINTER(self.real)

    def struct(self, name: str) -> type:
        return abi.ctypes_struct(name, real=self.real)


DOUBLE = RealAbi(ct.c_double)


@functools.lru_cache(maxsize=None)
def real_abi(name: str) -> RealAbi:
    """RealAbi of "double" or "float" (a one-line ValueError otherwise)."""
    if name not in REALS:
        raise ValueError(f"unknown real type {name!r} (double or float)")
    return RealAbi(REALS[name])


def default_real() -> str:
    """WBCGEN_REAL of the environment, else double."""
    return os.environ.get("WBCGEN_REAL", "double") or "double"


def library_real(lib: ct.CDLL) -> RealAbi:
    """The RealAbi of a loaded library, by its wbc_real_size (a library without it is double)."""
    try:
        size = ct.c_int.in_dll(lib, "wbc_real_size").value
    except ValueError:
        return DOUBLE
    if size not in (4, 8):
        raise ValueError(f"{lib._name}: wbc_real_size is {size}, neither float (4) nor double (8)")
    return real_abi("float" if size == 4 else "double")
CONTROLLERS = abi.CONTROLLER.keys()
PROJECTORS = abi.PROJECTOR.keys()
GENERATORS = abi.MOTION_GENERATOR.keys()


@dataclass(frozen=True)
class StepManifest:
    """The controller section of a generated folder's manifest.json."""
    name: str
    nq: int
    nv: int
    actuated: tuple[str, ...]      # joints of tau, in order
    wheel_v: tuple[int, ...]       # v index of each wheel joint
    contacts: tuple[str, ...]
    frame_tasks: tuple[str, ...]   # kernel frame order
    tasks: tuple[tuple[str, int], ...]   # (name, contact of a swing task else -1), config order
    profiles: tuple[str, ...]      # robot.toml [gain_profiles.*]
    period: float
    has_motion: bool
    profile_tasks: tuple = ()      # per profile: (name, frame_tasks, tasks) of its config

    def for_profile(self, profile: str | None) -> "StepManifest":
        """The manifest as a profile's config runs it: its tasks and frame task names (a profile may have
        its own [[gain_profiles.NAME.tasks]]); None or "default": this one."""
        if profile in (None, "default"):
            return self
        for name, frames, tasks in self.profile_tasks:
            if name == profile:
                return dataclasses.replace(self, frame_tasks=frames, tasks=tasks)
        raise KeyError(f"unknown gain profile {profile!r} (known: {', '.join(self.profiles) or 'none'})")

    @property
    def na(self) -> int:
        return len(self.actuated)

    @staticmethod
    def load(folder: str) -> "StepManifest":
        with open(os.path.join(folder, "manifest.json")) as fh:
            m = json.load(fh)
        c = m.get("controller")
        if c is None:
            raise ValueError(f"{folder}/manifest.json: no controller (robot.toml has no [[tasks]])")
        return StepManifest(name=m["name"], nq=m["nq"], nv=m["nv"], actuated=tuple(c["actuated_joints"]),
                            wheel_v=tuple(c["config"]["wheel_v"]), contacts=tuple(c["contacts"]),
                            frame_tasks=tuple(c["frame_tasks"]), tasks=_task_pairs(c["tasks"]),
                            profiles=tuple(p["name"] for p in c["profiles"]),
                            period=float(c["config"]["period"]), has_motion=c["motion"] is not None,
                            profile_tasks=tuple((p["name"], tuple(p.get("frame_tasks", c["frame_tasks"])),
                                                 _task_pairs(p.get("tasks", c["tasks"]))) for p in c["profiles"]))


def _task_pairs(tasks) -> tuple[tuple[str, int], ...]:
    """manifest.json tasks -> (name, contact of a swing task else -1), config order."""
    return tuple((t["name"], t.get("contact", -1)) for t in tasks)


def generated_folder(robot: str) -> str:
    return os.path.join(REPO, "generated_c", robot)


def generate(spec_path: str, folder: str) -> None:
    """``wbcgen generate --spec spec_path --out folder`` (a WbcgenError when it fails)."""
    from codegen import cli as gen_cli
    from codegen.errors import WbcgenError
    rc = gen_cli.main(["generate", "--spec", spec_path, "--out", folder])
    if rc != 0:
        raise WbcgenError(spec_path, "generate", f"code generation failed (exit {rc})")


def build_library(robot: str, folder: str | None = None, real: str = "double") -> str:
    """lib<robot>_wbc.so of generated_c/<robot> (or of ``folder``), built with its Makefile;
    ``real="float"``: lib<robot>_wbc_float.so (make wbc REAL=float)."""
    folder = folder or generated_folder(robot)
    real_abi(real)
    subprocess.run(["make", "-s", "-C", folder, f"RUNTIME={runtime_dir()}", f"REAL={real}", "wbc"], check=True,
                   capture_output=True)
    return os.path.join(folder, "build", f"lib{robot}_wbc{'_float' if real == 'float' else ''}.so")


def _d(a, keep, ra: RealAbi = DOUBLE):
    a = np.ascontiguousarray(np.asarray(a, dtype=float).ravel(), dtype=ra.dtype)
    keep.append(a)
    return a.ctypes.data_as(ra.PR)


def task_switches(ref: dict, tasks) -> np.ndarray:
    """wbc_reference.task_active (config order) of ref["task_active"] ({task name: on}, the tasks it does
    not name by the default rule: on, but a swing task while its contact is in stance). ``tasks``:
    (name, contact index of a swing task else -1) in config order."""
    active = ref.get("contact_active")
    stance = [True] * (1 + max([c for _, c in tasks], default=0)) if active is None else [bool(a) for a in active]
    given = ref["task_active"]
    return np.array([int(bool(given[name])) if name in given else int(c < 0 or not stance[c])
                     for name, c in tasks], dtype=np.int32)


def reference_struct(ref: dict, frame_task_names, keep: list, tasks=(), ra: RealAbi = DOUBLE):
    """The wbc_reference of a desired-signals dict (the oracle's keys; frame task NAME: NAME_pos, NAME_rot,
    NAME_vel, NAME_acc; contact_active (nc, 0/1), task_active {task name: on} (see task_switches; ``tasks``
    its (name, swing contact) list), swing_pos / swing_vel / swing_acc, leg_pos / leg_vel / leg_acc (nc × 3,
    LEG tasks: leg CoMs relative to the base, base axes)). Arrays it points to are
    appended to keep (they must outlive the call). ``ra``: the library's real type (DOUBLE by default)."""
    r = ra.struct("wbc_reference")()
    D = ra.real
    r.com_pos, r.com_vel, r.com_acc = [(D * 3)(*ref[k]) for k in ("com_pos", "com_vel", "com_acc")]
    r.wheel_pos, r.wheel_vel, r.wheel_acc = [_d(ref[k], keep, ra) for k in ("wheel_pos", "wheel_vel", "wheel_acc")]
    Rd = ref["base_rot"] if "base_rot" in ref else rpy_rotation(ref.get("base_rpy", np.zeros(3)))
    r.base_rot = (D * 9)(*np.asarray(Rd, dtype=float).ravel())
    r.base_omega = (D * 3)(*ref.get("base_omega", np.zeros(3)))
    if "base_pos" in ref:
        r.has_base_pos = 1
        r.base_pos = (D * 3)(*ref["base_pos"])
        r.base_vel = (D * 3)(*ref.get("base_vel", np.zeros(3)))
    if "wheel_rel" in ref:
        r.wheel_rel = _d(np.concatenate([np.asarray(x, dtype=float) for x in ref["wheel_rel"]]), keep, ra)
    ft = list(frame_task_names)
    if ft:
        hp = np.array([f"{t}_pos" in ref for t in ft], dtype=np.int32)
        hr = np.array([f"{t}_rot" in ref for t in ft], dtype=np.int32)
        keep += [hp, hr]
        r.frame_has_pos, r.frame_has_rot = hp.ctypes.data_as(PI), hr.ctypes.data_as(PI)
        r.frame_pos = _d(np.concatenate([ref.get(f"{t}_pos", np.zeros(3)) for t in ft]), keep, ra)
        r.frame_rot = _d(np.concatenate([np.asarray(ref.get(f"{t}_rot", np.eye(3))).ravel() for t in ft]), keep, ra)
        r.frame_vel = _d(np.concatenate([ref.get(f"{t}_vel", np.zeros(6)) for t in ft]), keep, ra)
        r.frame_acc = _d(np.concatenate([ref.get(f"{t}_acc", np.zeros(6)) for t in ft]), keep, ra)
    r.com_ang_acc = (D * 3)(*ref.get("com_ang_acc", np.zeros(3)))
    if ref.get("contact_active") is not None:
        a = np.ascontiguousarray(np.asarray(ref["contact_active"]).astype(np.int32))
        keep.append(a)
        r.contact_active = a.ctypes.data_as(PI)
    if ref.get("task_active") is not None:
        a = task_switches(ref, tasks)
        keep.append(a)
        r.task_active = a.ctypes.data_as(PI)
    for key in ("swing_pos", "swing_vel", "swing_acc", "leg_pos", "leg_vel", "leg_acc"):
        if key in ref:
            setattr(r, key, _d(ref[key], keep, ra))
    if "height" in ref:
        r.has_height = 1
        r.height = float(np.asarray(ref["height"]).reshape(-1)[0])
        r.height_vel = float(np.asarray(ref.get("height_vel", 0.0)).reshape(-1)[0])
    return r


def _status_messages(lib):
    lib.wbc_tick_status_message.restype = ct.c_char_p
    lib.wbc_tick_status_message.argtypes = [ct.c_int]
    lib.wbc_motion_status_message.restype = ct.c_char_p
    lib.wbc_motion_status_message.argtypes = [ct.c_int]


class GeneratedTick:
    """``profile``: a robot.toml [gain_profiles.NAME], compiled as ``<robot>_wbc_config_NAME``;
    ``library``: a lib<robot>_wbc.so built elsewhere (CMake, other flags), else built here with make;
    ``folder``: the generated folder (default generated_c/<robot>); ``real``: "double" or "float" (the
    library built here; default WBCGEN_REAL of the environment, else double). ``self.ra``: the real type
    the library was built with."""

    def __init__(self, robot: str, kind: str = "phqp", projector: str = "qr", profile: str | None = None,
                 library: str | None = None, folder: str | None = None, real: str | None = None):
        self.robot = robot
        self.manifest = StepManifest.load(folder or generated_folder(robot)).for_profile(profile)
        self.lib = ct.CDLL(library or build_library(robot, folder, real or default_real()))
        self.ra = ra = library_real(self.lib)
        cname = f"{robot}_wbc_config" + ("" if profile in (None, "default") else f"_{profile}")
        self.Info = ra.struct("wbc_tick_info")
        self.config = ra.struct("wbc_config").in_dll(self.lib, cname)
        self.step_fn = getattr(self.lib, f"{robot}_wbc_step_with")
        self.step_fn.restype = ct.c_int
        self.step_fn.argtypes = [ct.POINTER(ra.struct("wbc_config")), ra.PR, ra.PR, ct.POINTER(ra.struct("wbc_reference")),
                                 ct.POINTER(Settings), ct.c_void_p, ct.c_size_t, ra.PR, ct.POINTER(self.Info)]
        size_fn = getattr(self.lib, f"{robot}_wbc_work_size")
        size_fn.restype = ct.c_size_t
        self.work = np.zeros(size_fn() // 8 + 1)
        self.settings = Settings(CONTROLLERS[kind], PROJECTORS[projector], 0, 1)
        self.actuated_joints = list(self.manifest.actuated)
        self.tau = np.zeros(self.manifest.na, dtype=ra.dtype)
        _status_messages(self.lib)

    def compute(self, q, v, ref):
        keep = []
        r = reference_struct(ref, self.manifest.frame_tasks, keep, self.manifest.tasks, self.ra)
        q = np.ascontiguousarray(q, dtype=self.ra.dtype)
        v = np.ascontiguousarray(v, dtype=self.ra.dtype)
        info = self.Info()
        t0, c0 = time.perf_counter(), time.thread_time()
        PR = self.ra.PR
        st = self.step_fn(ct.byref(self.config), q.ctypes.data_as(PR), v.ctypes.data_as(PR), ct.byref(r),
                          ct.byref(self.settings),
                          self.work.ctypes.data, self.work.nbytes, self.tau.ctypes.data_as(PR), ct.byref(info))
        dt, dc = time.perf_counter() - t0, time.thread_time() - c0
        return dict(tau=self.tau.astype(float), status=st, message=self.lib.wbc_tick_status_message(st).decode(),
                    qp_status=list(info.qp_status[:info.n_qp]), qp_iterations=list(info.qp_iterations[:info.n_qp]),
                    Fc=np.array(info.contact_forces[:3 * len(self.manifest.contacts)]), tick_us=dt * 1e6,
                    tick_cpu_us=dc * 1e6)

    def step(self, q, v, ref, t=0.0):
        out = self.compute(q, v, ref)
        status = out["qp_status"] if out["status"] in (0, -6) else [out["status"]]
        return out["tau"], dict(qp_status=status, contact_forces=out["Fc"], tick_us=out["tick_us"],
                                tick_cpu_us=out["tick_cpu_us"])


class GeneratedMotion:
    """``<robot>_wbc_motion`` of lib<robot>_wbc.so: the ch. 4 motion generators in C.

    ``generate(q, v, ref, generator)`` with ref a sim_harness.motion_oracle.MotionRef returns a dict:
    upsilon, upsilon_dot (n + 6), wheel_vel, wheel_acc, wheel_pos_next (n_w), com_rel, com_rel_vel (3),
    residual_vel, residual_acc, status, message. ``lib``, ``manifest``: an already loaded library and
    manifest of the robot (a GeneratedTick's), else loaded here; ``real``: as GeneratedTick's (when ``lib``
    is None)."""

    def __init__(self, robot: str, lib: ct.CDLL | None = None, manifest: StepManifest | None = None,
                 real: str | None = None):
        self.robot = robot
        self.manifest = manifest if manifest is not None else StepManifest.load(generated_folder(robot))
        if not self.manifest.has_motion:
            raise ValueError(f"{robot}: no motion generator (it has no wheel contact)")
        self.lib = lib if lib is not None else ct.CDLL(build_library(robot, real=real or default_real()))
        self.ra = ra = library_real(self.lib)
        self.Reference, self.Output = ra.struct("wbc_motion_reference"), ra.struct("wbc_motion_output")
        self.fn = getattr(self.lib, f"{robot}_wbc_motion")
        self.fn.restype = ct.c_int
        self.fn.argtypes = [ra.PR, ra.PR, ct.POINTER(self.Reference), ct.c_int, ct.c_void_p, ct.c_size_t,
                            ct.POINTER(self.Output)]
        size_fn = getattr(self.lib, f"{robot}_wbc_motion_work_size")
        size_fn.restype = ct.c_size_t
        self.work = np.zeros(size_fn() // 8 + 1)
        _status_messages(self.lib)

    def generate(self, q, v, ref, generator: str = "wholebody") -> dict:
        n, nw = self.manifest.nv, len(self.manifest.wheel_v)
        R = self.ra.real
        r = self.Reference()
        r.com_vel = (R * 2)(*np.asarray(ref.com_vel, float)[:2])
        r.com_acc = (R * 2)(*np.asarray(ref.com_acc, float)[:2])
        r.height_vel, r.height_acc = float(ref.height_vel), float(ref.height_acc)
        if ref.base_omega is not None:
            r.base_omega = (R * 3)(*ref.base_omega)
        if ref.base_omega_dot is not None:
            r.base_omega_dot = (R * 3)(*ref.base_omega_dot)
        keep = []
        for name in ("joint_vel", "joint_acc"):
            val = getattr(ref, name)
            if val is not None:
                setattr(r, name, _d(val, keep, self.ra))
        q = np.ascontiguousarray(q, dtype=self.ra.dtype)
        v = np.ascontiguousarray(v, dtype=self.ra.dtype)
        out = self.Output()
        st = self.fn(q.ctypes.data_as(self.ra.PR), v.ctypes.data_as(self.ra.PR), ct.byref(r), GENERATORS[generator],
                     self.work.ctypes.data, self.work.nbytes, ct.byref(out))
        N = n + 6
        return dict(status=st, message=self.lib.wbc_motion_status_message(st).decode(),
                    upsilon=np.array(out.upsilon[:N]), upsilon_dot=np.array(out.upsilon_dot[:N]),
                    wheel_vel=np.array(out.wheel_vel[:nw]), wheel_acc=np.array(out.wheel_acc[:nw]),
                    wheel_pos_next=np.array(out.wheel_pos_next[:nw]), com_rel=np.array(out.com_rel),
                    com_rel_vel=np.array(out.com_rel_vel), residual_vel=out.residual_vel,
                    residual_acc=out.residual_acc)
