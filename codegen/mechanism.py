"""Closed kinematic chains as linear joint couplings, and the minimal coordinates they leave (thesis
§5.2.1.1, (5.7)–(5.10), (5.19)–(5.21)).

robot.toml ``[[couplings]]`` says q[joint] = ratio · q[master] (QuadISIR's parallelogram: q_ankle =
−q_kfe). The tree model (URDF) keeps every joint; the mechanism constraint is

    J_m q̇ = 0,  J_m q̈ + J̇_m q̇ = 0                                            (5.7)
    J_m row of a coupling: +1 on the coupled joint, −ratio on its master     (5.8), constant: J̇_m = 0

The minimal coordinates are the base and the uncoupled joints (n − n_m of them, q̲ of (5.9); the
coupled joints are the unactuated ankles of (5.5), so q̲ = J_a q with J_a = [J_bᵀ Sᵀ]ᵀ). With the
constant T (n × (n − n_m)), v = T v̲ spans null(J_m) and J_a T = 1:

    T column of an uncoupled joint k: e_k, plus ratio · e_j for every joint j coupled to k.

**Why the controller runs in these coordinates.** The thesis writes the constrained model with the
dynamically consistent projector N_m = 1 − J̄_m J_m, J̄_m = M⁻¹J_mᵀ(J_m M⁻¹ J_mᵀ)⁻¹, and
J_{a|m} = J_a N_m (5.9). Because N_m M⁻¹ = T (TᵀMT)⁻¹ Tᵀ (the constrained mobility; T spans null(J_m))
and J_a T = 1, its quantities are exactly those of the chain-rule reduced model:

    M̲ = (J_{a|m} M⁻¹ J_{a|m}ᵀ)⁻¹ = Tᵀ M T                                  (5.10a)
    J̄_{a|m}ᵀ = M̲ J_{a|m} M⁻¹ = Tᵀ                                           (5.10b)
    C̲ = Tᵀ C,  G̲ = Tᵀ G                                                   (5.10c,d)
    J_{c|m} = J_c N_m, acting on q̇ = T q̲̇: J_c N_m T = J_c T  (N_m T = T)    (5.20)
    Λ_{c|m} = (J_{c|m} M⁻¹ J_{c|m}ᵀ)⁻¹ = (J_c T M̲⁻¹ Tᵀ J_cᵀ)⁻¹                (5.21a)
    μ_{c|m}, ρ_{c|m} those of the reduced model with J̇_c q̇ unchanged         (5.21c,d)

so every function of (q, v) — M̲, C̲ + G̲, J_c T, J̇_c q̇, the task Jacobians times T — is generated
(a constant right product), and the inverses (Λ_{c|m}, J̄, the projectors) are the runtime's numeric
ones on the reduced model (runtime_c/README.md). The tests check each identity above against the
thesis' full-coordinate formulas computed from Pinocchio's tree model.

Without couplings T = 1 and nothing changes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import RobotModel


@dataclass(frozen=True)
class Mechanism:
    """The couplings of a model: J_m (n_m × n), T (n × n̲), the minimal joints and their indices."""

    T: np.ndarray                  # v = T v̲ (n × n̲)
    J_m: np.ndarray                # (n_m × n), J_m T = 0
    kept_v: tuple[int, ...]        # full v index of each minimal velocity coordinate (base 0..5 first)
    kept_q: tuple[int, ...]        # full q index of each minimal configuration coordinate (base 0..6 first)
    joints: tuple[str, ...]        # the minimal joints in order (the uncoupled joints of the model)
    coupled: tuple[tuple[int, int, float], ...]   # (full q index of joint, full q index of master, ratio)

    @property
    def nv(self) -> int:
        return self.T.shape[1]

    @property
    def nq(self) -> int:
        return len(self.kept_q)

    @property
    def trivial(self) -> bool:
        return self.J_m.shape[0] == 0

    def q_full(self, q_min):
        """The tree configuration (list) of a minimal one (list or array, SX or float entries)."""
        out = [None] * (len(self.kept_q) + len(self.coupled))
        for k, i in enumerate(self.kept_q):
            out[i] = q_min[k]
        for j, m, r in self.coupled:
            out[j] = r * out[m]
        return out

    def v_full(self, v_min):
        """T v̲ as a list (SX or float entries)."""
        n = self.T.shape[0]
        out = [None] * n
        for k, i in enumerate(self.kept_v):
            out[i] = v_min[k]
        for j, m, r in self.coupled:        # q indices of joints are v indices + 1
            out[j - 1] = r * out[m - 1]
        return out

    def q_min(self, q_full) -> np.ndarray:
        return np.asarray(q_full, dtype=float)[list(self.kept_q)]

    def v_min(self, v_full) -> np.ndarray:
        return np.asarray(v_full, dtype=float)[list(self.kept_v)]


def mechanism(model: RobotModel, couplings) -> Mechanism:
    """The Mechanism of ``couplings`` (robot.toml [[couplings]], checked by codegen/spec.py: no joint
    coupled twice, no chain) on ``model``."""
    by_name = {b.name: b for b in model.joints}
    coupled_names = {c.joint for c in couplings}
    kept = [b for b in model.joints if b.name not in coupled_names]
    kept_v = tuple(range(6)) + tuple(b.idx_v for b in kept)
    kept_q = tuple(range(7)) + tuple(b.idx_q for b in kept)
    n = model.nv
    T = np.zeros((n, len(kept_v)))
    col = {i: k for k, i in enumerate(kept_v)}
    for i, k in col.items():
        T[i, k] = 1.0
    J_m = np.zeros((len(couplings), n))
    coupled = []
    for r, c in enumerate(couplings):
        j, m = by_name[c.joint], by_name[c.master]
        T[j.idx_v, col[m.idx_v]] = float(c.ratio)
        J_m[r, j.idx_v] = 1.0
        J_m[r, m.idx_v] = -float(c.ratio)
        coupled.append((j.idx_q, m.idx_q, float(c.ratio)))
    return Mechanism(T=T, J_m=J_m, kept_v=kept_v, kept_q=kept_q, joints=tuple(b.name for b in kept),
                     coupled=tuple(coupled))
