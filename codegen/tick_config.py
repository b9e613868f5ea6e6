"""The controller section of manifest.json: every number the generated control entry point
(``NAME_wbc_step.c``) and the ctypes loader need, from the model and robot.toml.

``controller_manifest(model, spec, control, tick_function, motion_rows)`` returns plain JSON data:

    config          one value per field of wbc_config (codegen/abi.py CONFIG), the default gains
    profiles        [{name, gains, tasks, frame_tasks, task_config}] of robot.toml [gain_profiles.*], one more
                    wbc_config each: its gains, its tasks (its own [[gain_profiles.NAME.tasks]], inherited
                    through extends, or [[tasks]]) and task_config, the task fields of its wbc_config
                    (null when it runs [[tasks]])
    actuated_joints the joints of tau, in order (their C identifiers in actuated_ids)
    wheel_joints, contacts, tasks (sorted by level, as the tick runs them), frame_tasks (kernel frame order)
    kernel_outputs  [name, number of values] of NAME_wbc_kernels, in the ABI order
    motion          the row counts of NAME_motion, or null
    minimal_q/_v    the tree's q and v entries the controller reads (codegen/mechanism.py: all but the
                    coupled joints'); config.nv, act_v and wheel_v are in those coordinates
    trot            the legged generator's robot constants (trot_constants), or null

Infinite limits (continuous joints) are the strings "inf" / "-inf" (JSON has no infinity).
"""
from __future__ import annotations

import math

import numpy as np

from . import abi
from . import dynamics as dyn
from .leg_com import contact_leg_coms, layout
from .mechanism import mechanism
from .model import RobotModel
from .errors import WbcgenError
from .names import unique_identifiers
from .spec import CONTACT_TASKS


def json_number(x: float):
    """A float for JSON: "inf" / "-inf" for the infinities."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def gain_values(gains: dict) -> dict:
    """robot.toml gains (numpy arrays) → JSON: a number for a scalar gain, a list otherwise."""
    sizes = abi.gain_sizes()
    return {k: (float(np.asarray(gains[k]).ravel()[0]) if sizes[k] == 1 else [float(x) for x in gains[k]])
            for k in sizes}


def nominal_wheel_rel(model: RobotModel, spec) -> list[float]:
    """(3 nc) the contact frames' origins at q_stand, world frame with the base at the origin (3.8)."""
    q = np.r_[np.zeros(6), 1.0, [float(spec.q_stand.get(b.name, 0.0)) for b in model.joints]]
    oMi = dyn.world_placements(model, list(q))
    rel = []
    for c in spec.contacts:
        rel += [float(x) for x in dyn.frame_placement_world(model, oMi, model.frame(c.frame))[1]]
    return rel


def nominal_leg_rest(model: RobotModel, spec, control, mech) -> list[float]:
    """(3 nc) P̃^d of (5.84): each contact's leg CoM in the base frame at q_stand (codegen/leg_com.py); zeros
    when no task is of type ``leg``."""
    if not any(t.type == "leg" for t in control.tasks):
        return [0.0] * (3 * len(spec.contacts))
    lay = layout(model, spec, mech)
    q = [0.0] * 6 + [1.0] + [float(spec.q_stand.get(b.name, 0.0)) for b in model.joints]
    return [float(x) for c in contact_leg_coms(model, lay, len(spec.contacts), dyn.placements(model, q)) for x in c]


def trot_constants(model: RobotModel, spec, control, mech):
    """The robot's constants of the legged generator (runtime_c/include/wbc_trot.h, thesis 5.3) when a task
    is of type ``leg``, else None: each leg's three minimal joints, the masses, the base's inertia, the hips
    B_sw (5.71) at q_stand; the leg-CoM kernel's output sizes."""
    if not any(t.type == "leg" for t in control.tasks):
        return None
    lay = layout(model, spec, mech)
    if len(spec.contacts) != 4 or len(lay.legs) != 4 or any(len(g.columns) != 3 for g in lay.legs):
        raise WbcgenError(spec.path, "tasks", "the legged generator of thesis 5.3 needs four legs of three "
                          "minimal joints, one point contact each")
    q = [0.0] * 6 + [1.0] + [float(spec.q_stand.get(b.name, 0.0)) for b in model.joints]
    local = dyn.placements(model, q)
    masses = [g.mass for g in lay.legs]
    if max(masses) - min(masses) > 1e-9 * max(masses):
        raise WbcgenError(spec.path, "tasks", f"the legged generator of thesis 5.3 needs four legs of one mass "
                          f"(5.15): {', '.join(f'{m:g}' for m in masses)} kg")
    return dict(leg_v=[list(g.columns) for g in lay.legs], m_leg=float(masses[0]), m_G=float(lay.total_mass),
                base_mass=float(lay.base_mass), base_com=[float(x) for x in lay.base_com],
                base_inertia=[float(x) for x in lay.base_inertia.ravel()],
                hips=[[float(x) for x in local[g.root][1]] for g in lay.legs],
                step_period=float(spec.raw.get("nominal", {}).get("step_period", 0.25)))


def task_config(spec, tasks) -> dict:
    """The task fields of a wbc_config (ntask, task_type, ...) for a task list: sorted by level (stable),
    the frame tasks by their kernel frame (file order)."""
    ordered = sorted(tasks, key=lambda t: t.level)
    frames = [t for t in tasks if t.type == "frame"]
    types, contacts = abi.TASK_TYPE.keys(), [c.name for c in spec.contacts]
    return dict(ntask=len(ordered), task_type=[types[t.type] for t in ordered],
                task_level=[t.level for t in ordered], task_weight=[float(t.weight) for t in ordered],
                task_frame=[frames.index(t) if t.type == "frame" else -1 for t in ordered],
                task_contact=[contacts.index(t.contact) if t.type in CONTACT_TASKS else -1 for t in ordered])


def task_entries(spec, tasks) -> tuple[list, list]:
    """The manifest's tasks (sorted by level, as the tick runs them) and frame_tasks (kernel frame order)."""
    contacts = [c.name for c in spec.contacts]
    return ([dict(name=t.name, type=t.type, level=t.level, weight=float(t.weight),
                  frame=t.frame if t.type == "frame" else None,
                  contact=contacts.index(t.contact) if t.type in CONTACT_TASKS else -1)
             for t in sorted(tasks, key=lambda t: t.level)],
            [t.name for t in tasks if t.type == "frame"])


def profile_entries(spec, control) -> list[dict]:
    """manifest.json controller.profiles."""
    out = []
    for (name, gains), (_, own) in zip(control.profiles, control.profile_tasks):
        tasks, frames = task_entries(spec, own if own is not None else control.tasks)
        out.append(dict(name=name, gains=gain_values(gains), tasks=tasks, frame_tasks=frames,
                        task_config=task_config(spec, own) if own is not None else None))
    return out


def controller_manifest(model: RobotModel, spec, control, tick_function, motion_rows) -> dict:
    joints = list(model.joints)
    mech = mechanism(model, spec.couplings)
    vmin = {i: k for k, i in enumerate(mech.kept_v)}       # tree v index -> controller (minimal) index
    coupled = {c.joint for c in spec.couplings}
    actuated = [b for b in joints if b.name not in coupled]
    by_name = {b.name: b for b in joints}
    wheels = [c.wheel_joint for c in spec.contacts if c.type == "wheel"]
    tasks, frame_tasks = task_entries(spec, control.tasks)
    tc = task_config(spec, control.tasks)
    config = dict(
        nv=mech.nv, na=len(actuated), nc=len(spec.contacts), nw=len(wheels), nf=len(frame_tasks),
        ntask=tc.pop("ntask"),
        act_v=[vmin[b.idx_v] for b in actuated], wheel_v=[vmin[by_name[w].idx_v] for w in wheels],
        **tc,
        q_lower=[json_number(b.lower if b.jtype != "continuous" else -math.inf) for b in actuated],
        q_upper=[json_number(b.upper if b.jtype != "continuous" else math.inf) for b in actuated],
        v_max=[float(b.velocity) for b in actuated], tau_max=[float(b.effort) for b in actuated],
        wheel_rel_nominal=nominal_wheel_rel(model, spec),
        leg_rest=nominal_leg_rest(model, spec, control, mech),
        period=float(control.period), regularization=float(control.regularization),
        damping=float(control.damping), friction=float(control.friction),
        internal_forces=int(control.internal_forces),
        base_pos_min=[float(x) for x in control.base_pos_min], base_pos_max=[float(x) for x in control.base_pos_max],
        base_rpy_min=[float(x) for x in control.base_rpy_min], base_rpy_max=[float(x) for x in control.base_rpy_max],
        **gain_values(control.gains))
    missing = [f.name for f in abi.CONFIG.fields if f.name not in config]
    assert not missing, f"wbc_config fields without a value: {missing}"
    joint_ids = unique_identifiers([b.name for b in joints])  # the header's identifiers, never raw names
    f = tick_function
    return dict(
        config=config,
        profiles=profile_entries(spec, control),
        actuated_joints=[b.name for b in actuated], actuated_ids=[joint_ids[b.name] for b in actuated],
        wheel_joints=wheels, contacts=[c.name for c in spec.contacts],
        tasks=tasks, frame_tasks=frame_tasks,
        minimal_q=list(mech.kept_q), minimal_v=list(mech.kept_v),
        trot=trot_constants(model, spec, control, mech),
        kernel_outputs=[[f.name_out(i), int(f.numel_out(i))] for i in range(f.n_out())],
        motion=motion_rows)
