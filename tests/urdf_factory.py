"""Random floating-base URDFs: trees of revolute, continuous, prismatic and fixed joints with random
axes, placements and inertias — robots no one has seen, for the cross-checks."""
from __future__ import annotations

import numpy as np


def _rpy(rng):
    return " ".join(f"{x:.6f}" for x in rng.uniform(-np.pi, np.pi, 3))


def _inertial(rng, mass=None):
    m = rng.uniform(0.2, 5.0) if mass is None else mass
    # random SPD inertia satisfying the triangle inequality: principal moments of a box
    a, b, c = rng.uniform(0.05, 0.5, 3)
    d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12.0
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    I = Q @ np.diag(d) @ Q.T
    xyz = " ".join(f"{x:.6f}" for x in rng.uniform(-0.1, 0.1, 3))
    return (f'<inertial><origin xyz="{xyz}" rpy="{_rpy(rng)}"/><mass value="{m:.6f}"/>'
            f'<inertia ixx="{I[0,0]:.8f}" ixy="{I[0,1]:.8f}" ixz="{I[0,2]:.8f}" iyy="{I[1,1]:.8f}" '
            f'iyz="{I[1,2]:.8f}" izz="{I[2,2]:.8f}"/></inertial>')


def random_urdf(seed: int, n_links: int = 9, name: str = "randbot") -> tuple[str, list[str]]:
    """URDF text of a random tree and the names of its links."""
    rng = np.random.default_rng(seed)
    links = [f"l{k}" for k in range(n_links)]
    rng.shuffle(links)  # link/joint names not in topological order
    parts = [f'<robot name="{name}">', f'<link name="{links[0]}">{_inertial(rng)}'
             '<visual><geometry><mesh filename="package://missing_pkg/meshes/base.stl"/></geometry></visual></link>']
    types = ["revolute", "continuous", "prismatic", "fixed"]
    for k in range(1, n_links):
        parent = links[int(rng.integers(0, k))]
        jtype = types[int(rng.integers(0, 4))]
        axis = rng.normal(size=3)
        if rng.uniform() < 0.5:  # half the joints axis-aligned, some with a non-unit axis
            axis = np.eye(3)[int(rng.integers(0, 3))] * (2.0 if rng.uniform() < 0.3 else 1.0)
        jname = f"j{int(rng.integers(0, 10**6)):06d}_{k}"
        xyz = " ".join(f"{x:.6f}" for x in rng.uniform(-0.4, 0.4, 3))
        limit = ('<limit effort="50" velocity="10" lower="-1.5" upper="1.2"/>'
                 if jtype in ("revolute", "prismatic") else '<limit effort="50" velocity="10"/>')
        inertial = "" if rng.uniform() < 0.15 else _inertial(rng)
        parts.append(f'<link name="{links[k]}">{inertial}<collision><geometry><mesh filename="meshes/nowhere.dae"/>'
                     '</geometry></collision></link>')
        parts.append(f'<joint name="{jname}" type="{jtype}"><parent link="{parent}"/><child link="{links[k]}"/>'
                     f'<origin xyz="{xyz}" rpy="{_rpy(rng)}"/>'
                     + (f'<axis xyz="{axis[0]:.6f} {axis[1]:.6f} {axis[2]:.6f}"/>{limit}' if jtype != "fixed" else "")
                     + "</joint>")
    parts.append("</robot>")
    return "\n".join(parts), links
