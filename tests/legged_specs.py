"""Short robot.toml files (the keys of a user's first spec only) for public quadrupeds of the
example-robot-data package: solo12 (2.5 kg), Go1 and A1 (12 kg), HyQ (90 kg), ANYmal C (50 kg; its URDF has a
non-physical camera inertia, which wbcgen's loader rejects). The standing posture is the SRDF's
"standing" group_state, read here with ElementTree (independent of wbcgen's own reader)."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from conftest import example_robot

# name: (urdf, srdf, foot frames, foot radius of the URDF's collision sphere[, its centre in the foot frame])
ROBOTS = {
    "solo12": ("solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf",
               ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"), 0.016),
    "go1": ("go1_description/urdf/go1.urdf", "go1_description/srdf/go1.srdf",
            ("FL_foot", "FR_foot", "RL_foot", "RR_foot"), 0.02),
    "anymal_c": ("anymal_c_simple_description/urdf/anymal.urdf", "anymal_c_simple_description/srdf/anymal.srdf",
                 ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"), 0.03, (0.0, 0.0, 0.0225)),
    "a1": ("a1_description/urdf/a1.urdf", "a1_description/srdf/a1.srdf",
           ("FL_foot", "FR_foot", "RL_foot", "RR_foot"), 0.02),
    "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", "hyq_description/srdf/hyq.srdf",
            ("lf_foot", "rf_foot", "lh_foot", "rh_foot"), 0.02175),
}


def standing(srdf: str) -> dict[str, float]:
    root = ET.parse(srdf).getroot()
    state = next(s for s in root.iter("group_state") if s.get("name") == "standing")
    return {j.get("name"): float(j.get("value")) for j in state.iter("joint") if j.get("name") != "root_joint"}


def short_spec(name: str, folder: str, couplings=()) -> str:
    """Writes folder/<name>.toml and returns its path; ``couplings``: (joint, master, ratio) entries of
    [[couplings]] (the coupled joint then passive)."""
    urdf, srdf, feet, radius, *offset = ROBOTS[name]
    lines = ["[robot]", f'name = "{name}"', f'urdf = "{example_robot(urdf)}"']
    for foot in feet:
        lines += ["[[contacts]]", f'name = "{foot.lower()}"', 'type = "point"', f'frame = "{foot}"',
                  f"radius = {radius}"] + ([f"offset = {list(offset[0])}"] if offset else [])
    for joint, master, ratio in couplings:
        lines += ["[[couplings]]", f'joint = "{joint}"', f'master = "{master}"', f"ratio = {ratio!r}"]
    lines.append("[nominal.q_stand]")
    lines += [f"{j} = {x!r}" for j, x in standing(example_robot(srdf)).items()]
    path = os.path.join(folder, f"{name}.toml")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return path
