"""The exported kernels: each a ``casadi.Function`` named ``<robot>_<quantity>`` over SX symbols.

| function                      | inputs      | output (size)                                   | thesis  |
|-------------------------------|-------------|-------------------------------------------------|---------|
| NAME_mass_matrix              | q           | M (nv×nv), CRBA                                 | (2.29a) |
| NAME_nonlinear_effects        | q, v        | C + G (nv), RNEA with a = 0                     | (2.29b,c) |
| NAME_gravity                  | q           | G (nv)                                          | (2.29c) |
| NAME_inverse_dynamics         | q, v, a     | τ = M a + C + G (nv)                            | (2.25)  |
| NAME_com                      | q           | p_G (3)                                         | (2.37)  |
| NAME_centroidal_map           | q           | A_G (6×nv)                                      | (2.34)  |
| NAME_centroidal_bias          | q, v        | Ȧ_G v (6)                                       | (2.41)  |
| NAME_centroidal_inertia       | q           | I_G (6×6)                                       | (2.44)  |
| NAME_centroidal_jacobian      | q           | J_G (6×nv)                                      | (2.44)  |
| NAME_<F>_position / _rotation | q           | frame origin (3) / rotation (3×3), world        |         |
| NAME_<F>_jacobian             | q           | J_F (6×nv), LOCAL_WORLD_ALIGNED                 | (2.4)   |
| NAME_<F>_jdot_v               | q, v        | J̇_F v (6), classical, LOCAL_WORLD_ALIGNED      | (2.11)  |

Matrices are column-major (CasADi's convention); rows are [linear; angular]. An output with structural
zeros (M of a kinematic tree, a frame Jacobian's columns of other branches) is sparse: only its
structural nonzeros are stored, compressed column, its pattern in NAME_sparsity_out and manifest.json
("sparsity"); the zeros are never written. Dense outputs are stored whole.

Each kernel also says which frames it reads (``Kernel.reads``, codegen/symmetry.py): the dynamics
and centroidal kernels none, a frame's kernels that frame wholly; the generator drops from a kernel
the joint angles the model's symmetry makes irrelevant to it (codegen/emit.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import centroidal as cen
from . import dynamics as dyn
from .model import RobotModel


BUILTIN_FUNCTIONS = ("mass_matrix", "nonlinear_effects", "gravity", "inverse_dynamics", "com", "centroidal_map",
                     "centroidal_bias", "centroidal_inertia", "centroidal_jacobian",
                     "contacts", "wbc_kernels", "motion")   # the last three: contacts.py, tick_kernels.py, motion.py
FRAME_QUANTITIES = ("position", "rotation", "jacobian", "jdot_v")


@dataclass(frozen=True)
class Kernel:
    """``reads``: the frames the kernel reads (codegen/symmetry.py FrameRead), None when unknown (then
    no angle is pruned); ``q_index``: joint → entry of input 0 when that is not the tree's q (idx_q)."""
    function: ca.Function
    doc: str
    reads: tuple | None = None
    q_index: dict | None = None


def to_sx(arr) -> ca.SX:
    arr = np.asarray(arr, dtype=object)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    return ca.vertcat(*[ca.horzcat(*[ca.SX(x) for x in row]) for row in arr])


def build_kernels(model: RobotModel, name: str, frames: dict[str, str]) -> list[Kernel]:
    """Kernels for ``model`` with C prefix ``name``; ``frames`` maps URDF frame name → identifier."""
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    a = ca.SX.sym("a", model.nv)
    qs, vs, as_ = ([x[i] for i in range(x.numel())] for x in (q, v, a))
    zero = np.zeros(model.nv)

    def fn(suffix, inputs, outputs, doc, reads=()):
        names_in = [{id(q): "q", id(v): "v", id(a): "a"}[id(x)] for x in inputs]
        names_out = [o for o, _ in outputs]
        # merge repeated sub-expressions; structural zeros leave the output's pattern (never written)
        exprs = [ca.sparsify(ca.densify(e)) for e in ca.cse([to_sx(e) for _, e in outputs])]
        f = ca.Function(f"{name}_{suffix}", list(inputs), exprs, names_in, names_out)
        return Kernel(f, doc, tuple(reads))

    M, _ = dyn.crba(model, qs)
    out = [
        fn("mass_matrix", [q], [("M", M)], "joint-space inertia M(q), CRBA (2.29a)"),
        fn("nonlinear_effects", [q, v], [("nle", dyn.rnea(model, qs, vs, zero))],
           "C(q, v) + G(q), RNEA with zero acceleration (2.29b,c)"),
        fn("gravity", [q], [("g", dyn.rnea(model, qs, zero, zero))], "G(q) (2.29c)"),
        fn("inverse_dynamics", [q, v, a], [("tau", dyn.rnea(model, qs, vs, as_))],
           "tau = M(q) a + C(q, v) + G(q), RNEA (2.25)"),
        fn("com", [q], [("com", cen.com(model, qs))], "centre of mass, world (2.37)"),
        fn("centroidal_map", [q], [("Ag", cen.centroidal_map(model, qs))],
           "centroidal momentum matrix A_G = 1X_G^T U M (2.34), rows [linear; angular]"),
        fn("centroidal_bias", [q, v], [("dAg_v", cen.centroidal_bias(model, qs, vs))],
           "centroidal momentum bias dA_G v = 1X_G^T U C (2.41)"),
        fn("centroidal_inertia", [q], [("Ig", cen.centroidal_inertia(model, qs))],
           "composite inertia at the CoM I_G, world axes (2.44)"),
        fn("centroidal_jacobian", [q], [("Jg", cen.centroidal_jacobian(model, qs))],
           "centroidal Jacobian J_G = I_G^-1 A_G (2.44)"),
    ]
    from .symmetry import FrameRead
    for urdf_name, ident in frames.items():
        frame = model.frame(urdf_name)
        whole = [FrameRead(urdf_name, "full")]
        oMf = dyn.frame_placement_world(model, dyn.world_placements(model, qs), frame)
        out += [
            fn(f"{ident}_position", [q], [("position", oMf[1])], f"frame {ident}: origin, world", whole),
            fn(f"{ident}_rotation", [q], [("rotation", oMf[0])], f"frame {ident}: rotation world<-frame", whole),
            fn(f"{ident}_jacobian", [q], [("J", dyn.frame_jacobian(model, qs, frame))],
               f"frame {ident}: Jacobian, LOCAL_WORLD_ALIGNED, rows [linear; angular]", whole),
            fn(f"{ident}_jdot_v", [q, v], [("jdot_v", dyn.frame_jdot_v(model, qs, vs, frame))],
               f"frame {ident}: classical acceleration at zero joint acceleration, LOCAL_WORLD_ALIGNED", whole),
        ]
    return out
