"""Symmetry-aware pruning: joint angles that provably cannot change a kernel's output leave it.

Thesis. Let joint j be revolute about the unit axis a (body-j coordinates, through the body origin)
and let its child subtree be the one body j (a leaf). Rotating the leaf by an angle θ about a changes
its spatial inertia to X(θ)* I X(θ)^-1; if the CoM c lies on the axis (c × a = 0) and the rotational
inertia about the CoM is axisymmetric (I_c = α a aᵀ + β (1 − a aᵀ)), that inertia is the same for every
θ. The Lagrangian of the whole tree then does not depend on q_j (kinetic energy: the leaf's inertia is
invariant; potential: its CoM does not move), so neither do M(q), C(q, v) + G(q), the CoM, the
centroidal quantities nor anything built from composite inertias; only q̇_j (the spin) stays.

A kernel that also reads a frame F of that leaf stays invariant only if it reads nothing of F but
quantities the rotation leaves alone: the origin when it lies on the axis, and directions parallel
to the axis. A wheel contact (codegen/contacts.py: p_c, R_c, J_c, J̇_c v from the wheel centre, the
wheel axis z_w and the frame Jacobian of the centre) is such a reader when its frame's origin is on
the joint axis and its ``axis`` is the joint axis; every other use of F (a frame function, a point
contact, a frame task) keeps q_j in that kernel.

The pruned kernel is the kernel with q_j := 0 substituted (CasADi folds cos 0 = 1, sin 0 = 0 and what
follows), and the generator checks the pruned kernel against the unpruned one on random states
(relative 1e-13) before writing it: a rule that were wrong for some model stops generation rather than
produce a wrong kernel. The pruned joints of each function are listed in manifest.json ("pruned").
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import WbcgenError
from .model import RobotModel

TOLERANCE = 1e-12          # relative, on the model's numbers (URDF values are given to ~1e-6 or exactly)
CHECK_STATES = 4
CHECK_RELATIVE = 1e-13


@dataclass(frozen=True)
class FrameRead:
    """What a kernel reads of a frame: ``"origin_axis"`` (its origin and directions along ``axis``,
    a 3-vector in the frame's coordinates) or ``"full"`` (anything)."""
    frame: str
    kind: str
    axis: tuple[float, float, float] | None = None


def _parallel(u, a) -> bool:
    u = np.asarray(u, dtype=float)
    return float(np.linalg.norm(np.cross(u, a))) <= TOLERANCE * max(1.0, float(np.linalg.norm(u)))


def symmetric_leaves(model: RobotModel) -> dict[int, str]:
    """Body index → joint name of each revolute/continuous leaf whose inertia is axisymmetric about
    its joint axis with the CoM on the axis (the thesis above)."""
    parents = {b.parent for b in model.bodies}
    out = {}
    for i, b in enumerate(model.bodies):
        if i == 0 or i in parents or b.jtype not in ("revolute", "continuous"):
            continue
        a = np.asarray(b.axis, dtype=float)
        a = a / np.linalg.norm(a)
        I = np.asarray(b.inertia.I_com, dtype=float)
        scale = max(1.0, float(np.max(np.abs(I))))
        alpha = float(a @ I @ a)
        beta = (float(np.trace(I)) - alpha) / 2.0
        sym = alpha * np.outer(a, a) + beta * (np.eye(3) - np.outer(a, a))
        if float(np.max(np.abs(I - sym))) <= TOLERANCE * scale and _parallel(b.inertia.com, a):
            out[i] = b.name
    return out


def _reads_invariantly(model: RobotModel, body: int, read: FrameRead) -> bool:
    fr = model.frame(read.frame)
    if fr.body != body:
        return True                          # a frame elsewhere: the leaf's angle cannot move it
    if read.kind != "origin_axis" or read.axis is None:
        return False
    a = np.asarray(model.bodies[body].axis, dtype=float)
    R, p = np.asarray(fr.placement.R, dtype=float), np.asarray(fr.placement.p, dtype=float)
    return _parallel(p, a) and _parallel(R @ np.asarray(read.axis, dtype=float), a)


def prunable(model: RobotModel, reads) -> list[str]:
    """The joints whose angle a kernel reading ``reads`` (FrameRead list; None = unknown) cannot
    depend on, in model order."""
    if reads is None:
        return []
    out = []
    for body, joint in symmetric_leaves(model).items():
        if all(_reads_invariantly(model, body, r) for r in reads):
            out.append(joint)
    return out


def read_entries(f: ca.Function) -> set[int]:
    """The entries of input 0 that ``f``'s algorithm reads."""
    out = set()
    for k in range(f.n_instructions()):
        if f.instruction_id(k) == ca.OP_INPUT:
            i, nz = f.instruction_input(k)
            if i == 0:
                out.add(nz)
    return out


def prune(f: ca.Function, q_index: dict[str, int], joints, model: RobotModel, source: str) -> ca.Function:
    """``f`` with input 0's entries of ``joints`` set to 0 (``q_index``: joint → entry), checked
    against ``f`` on random states."""
    idx = [q_index[j] for j in joints if j in q_index]
    if not idx:
        return f
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    outs = f.call(ins)
    q = ins[0]
    sym = ca.vertcat(*[q[k] for k in idx])
    outs = ca.substitute(outs, [sym], [ca.SX.zeros(len(idx))])
    g = ca.Function(f.name(), ins, [ca.densify(o) if f.sparsity_out(i).is_dense() else o for i, o in enumerate(outs)],
                    [f.name_in(i) for i in range(f.n_in())], [f.name_out(i) for i in range(f.n_out())])
    _check(f, g, model, idx, source)
    return g


def random_inputs(f: ca.Function, model: RobotModel, rng) -> list[np.ndarray]:
    """Random inputs: q with a unit quaternion at 3..6 when it has the tree's layout, others normal."""
    vals = []
    for i in range(f.n_in()):
        n = f.sparsity_in(i).nnz()
        x = rng.uniform(-3.0, 3.0, n)
        if i == 0 and n >= 7:
            x[3:7] /= np.linalg.norm(x[3:7])
        vals.append(x)
    return vals


def _check(f: ca.Function, g: ca.Function, model: RobotModel, idx, source: str) -> None:
    rng = np.random.default_rng(0)
    for _ in range(CHECK_STATES):
        x = random_inputs(f, model, rng)
        for a, b in zip(f.call([ca.DM(v) for v in x]), g.call([ca.DM(v) for v in x])):
            a, b = np.array(a.full()), np.array(b.full())
            scale = max(1.0, float(np.max(np.abs(a)))) if a.size else 1.0
            if a.size and float(np.max(np.abs(a - b))) > CHECK_RELATIVE * scale:
                raise WbcgenError(source, "pruning", f"{f.name()}: setting q{list(idx)} to 0 changes the "
                                  f"output by {float(np.max(np.abs(a - b))):.3g} — the symmetry rule does not hold")
