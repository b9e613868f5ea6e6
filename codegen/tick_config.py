"""The per-robot control entry point: ``NAME_wbc_step.c`` / ``NAME_wbc.h`` (issue 4).

It holds the robot's constant controller data as a ``const wbc_config`` (runtime_c/include/wbc_tick.h)
built from the model and robot.toml, and ``NAME_wbc_step()``: the generated kernel
``NAME_wbc_kernels(q, v)`` followed by ``wbc_tick_from_kernels()``. All memory is the caller's:
``NAME_wbc_work_size()`` bytes.
"""
from __future__ import annotations

import math

import numpy as np

from . import dynamics as dyn
from .model import RobotModel
from .names import unique_identifiers


def _c_double(x: float) -> str:
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(float(x))


def config_context(model: RobotModel, spec, control) -> dict:
    """Numbers of the wbc_config, in the order of the reference (sim_harness/oracle.py)."""
    joints = [b for b in model.joints]
    coupled = {c.joint for c in spec.couplings}
    actuated = [b for b in joints if b.name not in coupled]
    by_name = {b.name: b for b in joints}
    wheel_v = [by_name[c.wheel_joint].idx_v for c in spec.contacts if c.type == "wheel"]
    tasks = sorted(control.tasks, key=lambda t: t.level)
    frame_tasks = [t for t in control.tasks if t.type == "frame"]
    task_frame = [frame_tasks.index(t) if t.type == "frame" else -1 for t in tasks]
    q_stand_tbl = spec.raw.get("nominal", {}).get("q_stand", {})
    q = np.r_[np.zeros(6), 1.0, [float(q_stand_tbl.get(b.name, 0.0)) for b in joints]]
    oMi = dyn.world_placements(model, list(q))
    rel = []
    for c in spec.contacts:
        p = dyn.frame_placement_world(model, oMi, model.frame(c.frame))[1]
        rel += [float(x) for x in p]
    lower = [b.lower if b.jtype != "continuous" else -math.inf for b in actuated]
    upper = [b.upper if b.jtype != "continuous" else math.inf for b in actuated]
    g = control.gains
    joint_ids = unique_identifiers([b.name for b in joints])  # the header's identifiers, never raw names
    vec = lambda xs: ", ".join(_c_double(x) for x in xs)  # noqa: E731
    return dict(
        nv=model.nv, na=len(actuated), nc=len(spec.contacts), nw=len(wheel_v), nf=len(frame_tasks),
        ntask=len(tasks),
        act_v=", ".join(str(b.idx_v) for b in actuated), wheel_v=", ".join(str(i) for i in wheel_v) or "0",
        task_type=", ".join(str({"centroidal": 0, "wheels": 1, "frame": 2}[t.type]) for t in tasks),
        task_level=", ".join(str(t.level) for t in tasks), task_weight=vec([t.weight for t in tasks]),
        task_frame=", ".join(str(i) for i in task_frame),
        q_lower=vec(lower), q_upper=vec(upper), v_max=vec([b.velocity for b in actuated]),
        tau_max=vec([b.effort for b in actuated]), wheel_rel_nominal=vec(rel) or "0.0",
        period=_c_double(control.period), regularization=_c_double(control.regularization),
        damping=_c_double(control.damping), friction=_c_double(control.friction),
        base_pos_min=vec(control.base_pos_min), base_pos_max=vec(control.base_pos_max),
        base_rpy_min=vec(control.base_rpy_min), base_rpy_max=vec(control.base_rpy_max),
        gains={k: vec(v) for k, v in g.items()}, scalar_gains={k: _c_double(v[0]) for k, v in g.items()},
        profiles=[dict(name=p, gains={k: vec(v) for k, v in pg.items()},
                       scalar_gains={k: _c_double(v[0]) for k, v in pg.items()}) for p, pg in control.profiles],
        actuated_ids=[joint_ids[b.name] for b in actuated])
