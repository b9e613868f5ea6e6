"""The ch. 4 control loop of a wheeled robot: motion generator, then the torque controller (Fig. 4.1/4.2).

Each tick: the scenario's references (CoM forward / lateral motion in the world, CoM height above the
base along z_b, zero base angular motion and zero leg motion) go through a motion generator — the
whole-body generator (4.23)–(4.29) or the wheel generator (4.1)–(4.14) — built on the actual state; its
output is the reference of the torque controller (P-HQP, pseudo-inverse PIC, ...) with the impedances
(4.30)–(4.35) of the robot's ``rough_terrain`` gain profile summed into Γ (4.36):

- centroidal task: feed-forward [p̈_G^d ; ω̇_G^d] from Υ̇; its impedance (4.30) on the CoM x, y of the
  scenario, and the altitude impedance (4.31) on p̃_G[z];
- wheel task: feed-forward q̈_w^d; impedance (4.32) to q̇_w^d and to q_w^d of (4.15);
- indirect impedances: base roll (4.33), wheel centres along x_b (4.34a), level along z_b (4.34b).

``impl="c"``: both halves are the generated C (``<robot>_wbc_motion`` then ``<robot>_wbc_step_with``);
``impl="python"``: the Pinocchio references (motion_oracle.py, oracle.py).
"""
from __future__ import annotations

import time

import numpy as np

from . import motion_oracle as MR

PROFILE = "rough_terrain"


class RollingController:
    def __init__(self, robot: str, kind: str = "phqp", generator: str = "wholebody", impl: str = "c",
                 profile: str = PROFILE, real: str | None = None):
        if generator not in ("wholebody", "wheel"):
            raise ValueError(f"unknown motion generator {generator!r} (wholebody or wheel)")
        self.generator, self.impl, self.kind = generator, impl, kind
        self.name = f"{kind}+{generator}"
        if impl == "c":
            from .wbc_library import GeneratedMotion, GeneratedTick
            self.tick = GeneratedTick(robot, kind, profile=profile, real=real)   # real: wbc_library.GeneratedTick
            self.motion = GeneratedMotion(robot, lib=self.tick.lib, manifest=self.tick.manifest)
            self.cm = None
        else:
            from .oracle import OracleController
            self.tick = OracleController(robot, kind, profile=profile)
            self.cm = self.tick.cm
            self.motion = None
        self.actuated_joints = list(self.tick.actuated_joints)

    def motion_reference(self, ref: dict) -> MR.MotionRef:
        return MR.MotionRef(com_vel=np.asarray(ref["com_vel"])[:2], com_acc=np.asarray(ref["com_acc"])[:2],
                            height_vel=float(ref["height_vel"]), height_acc=float(ref["height_acc"]),
                            base_omega=np.zeros(3), base_omega_dot=np.zeros(3))

    def generate(self, q, v, ref: dict) -> dict:
        mref = self.motion_reference(ref)
        if self.motion is not None:
            out = self.motion.generate(q, v, mref, self.generator)
            if out["status"] != 0:
                raise RuntimeError(f"motion generator failed: {out['message']}")
            return out
        Y, Yd = MR.generate(self.cm, q, v, mref, self.generator)
        wv = np.array(self.cm.wheel_v)
        dt = self.cm.control.period
        vel, acc = Y[6 + wv], Yd[6 + wv]
        return dict(status=0, upsilon=Y, upsilon_dot=Yd, wheel_vel=vel, wheel_acc=acc,
                    wheel_pos_next=q[wv + 1] + dt * vel + 0.5 * dt * dt * acc)      # (4.15)

    def tick_reference(self, ref: dict, gen: dict) -> dict:
        Y, Yd = gen["upsilon"], gen["upsilon_dot"]
        out = dict(ref)
        out.update(com_vel=np.array(Y[0:3]), com_acc=np.array(Yd[0:3]), com_ang_acc=np.array(Yd[3:6]),
                   wheel_pos=np.array(gen["wheel_pos_next"]), wheel_vel=np.array(gen["wheel_vel"]),
                   wheel_acc=np.array(gen["wheel_acc"]), base_omega=np.zeros(3))
        # com_pos, height, height_vel: the scenario's (4.30 holds x, y only: the profile's z gains are 0)
        return out

    def step(self, q, v, ref, t=0.0):
        t0, c0 = time.perf_counter(), time.thread_time()
        gen = self.generate(q, v, ref)
        t1, c1 = time.perf_counter(), time.thread_time()
        tref = self.tick_reference(ref, gen)
        tau, info = self.tick.step(q, v, tref, t)
        info = dict(info or {})
        info["motion_us"] = (t1 - t0) * 1e6
        info["wheel_vel_ref"] = np.asarray(gen["wheel_vel"], float)   # the wheel task's q̇_w^d (4.14)
        if info.get("tick_us") is not None:
            info["tick_us"] = float(info["tick_us"]) + info["motion_us"]
        if info.get("tick_cpu_us") is not None:
            info["tick_cpu_us"] = float(info["tick_cpu_us"]) + (c1 - c0) * 1e6
        return tau, info
