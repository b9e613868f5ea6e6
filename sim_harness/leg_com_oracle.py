"""The numeric half of thesis §5.2.2–5.2.4 in NumPy, on the outputs of ``NAME_leg_com``
(codegen/leg_com.py: rows [linear; angular], leg quantities in base axes, centroidal ones in world axes
about the CoM, minimal coordinates q̲, v̲).

- (5.28)–(5.29): the leg's "virtual joint" base → leg CoM. With J_i^a the columns of the leg's minimal
  joints (3 per leg), S_c J_i^a its CoM rows and S_u J_i^a its angular rows:
  L_i = (S_u J_i^a)(S_c J_i^a)⁻¹ and Q_i = L_i S_c J̇_i^a q̇_ai − S_u J̇_i^a q̇_ai, so that
  ω̃_i = L_i p̃̇_i and ω̃̇_i = L_i p̃̈_i − Q_i. The derivatives are those of the base-axes coordinates
  (ṽ̇_i = p̃̈_i), so (5.29d)'s ω̃_i × ṽ_i is absent (codegen/leg_com.py).
- (5.30): a stance foot's velocity J_ci^b v_b + J_ci^a q̇_ai = 0 and acceleration
  J_ci^b v̇_b + J_ci^a q̈_ai + J̇_ci q̇ = 0 give the leg's q̇_ai, q̈_ai from the base's v_b, v̇_b; (5.28)
  then gives p̃̇_i, ω̃_i, p̃̈_i, ω̃̇_i.
- (5.35)–(5.43): h_G = h_b + Σ h_i and ḣ_G = ḣ_b + Σ ḣ_i from the base motion and each leg's CoM
  motion, generalised to a base CoM c_b off the base origin:

      l̇_G = R_b [m_b (v̇_b + ω̇_b × c_b) + b + Σ m_i (ω̇_b × p̃_i + v̇_b + p̃̈_i)]                 (5.42b)
      b = m_b ω_b × (v_b + ω_b × c_b) + Σ m_i (ω_b × p̃̇_i + ω_b × v_i)                         (5.43b)
      k̇_G = R_b [Ī_b ω̇_b + e − m_b ᵇp_G × (ω̇_b × c_b) + Σ (Ī_i ω̇_i − ⁱp_G × m_i (ω̇_b × p̃_i + p̃̈_i))] (5.42a)
      e = ω_b × Ī_b ω_b − m_b ᵇp_G × (ω_b × (ω_b × c_b))
          + Σ (ω_b × Ī_i ω_i + Ī̇_i ω_i − ⁱp_G × (ω_b × m_i (ω_b × p̃_i + 2 p̃̇_i)))                 (5.43a)

  with ⁱp_G = p̃_G − p̃_i (5.38), ᵇp_G = p̃_G − c_b, v_i the leg CoM's absolute velocity and ω̇_i the
  coordinate derivative of ω_i (base axes). The thesis' ω_i × Ī_i ω_i is ω_b × Ī_i ω_i + Ī̇_i ω_i for
  a rigid leg; the second form holds for any leg. It follows from k̇_G = Σ_parts (k̇_p + (r_p − r_G) ×
  m_p r̈_p) in world axes (the Σ (r_p − r_G) m_p ṙ_G terms vanish).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def evaluate(function, q, v) -> dict[str, np.ndarray]:
    """The kernel's outputs at (q̲, v̲) by name (vectors flattened)."""
    out = {}
    for name, x in zip(function.name_out(), function(q, v)):
        a = np.array(x)
        out[name] = a.ravel() if a.shape[1] == 1 else a
    return out


@dataclass
class LegView:
    """Leg i's slice of the kernel outputs: m, p̃ (3), J (6×n), J̇ q̇ (6), J̇^a q̇_a (6), Ī (3×3),
    Ī̇ ω (3), and its minimal joint columns."""

    m: float
    p: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    Jdot_v_rel: np.ndarray
    I: np.ndarray
    Idot_w: np.ndarray
    columns: tuple


def leg(out, lay, i) -> LegView:
    s = slice(6 * i, 6 * i + 6)
    return LegView(m=float(out["m_leg"][i]), p=out["p_leg"][:, i], J=out["J_leg"][s, :],
                   Jdot_v=out["Jdot_v_leg"][s], Jdot_v_rel=out["Jdot_v_rel"][s],
                   I=out["I_leg"][:, 3 * i:3 * i + 3], Idot_w=out["Idot_w_leg"][3 * i:3 * i + 3],
                   columns=lay.legs[i].columns)


def virtual_joint(out, lay, i) -> tuple[np.ndarray, np.ndarray]:
    """(L_i (3×3), Q_i (3)) of (5.29c,d) at the kernel's (q̲, v̲)."""
    g = leg(out, lay, i)
    Ja = g.J[:, list(g.columns)]
    if Ja.shape[1] != 3:
        raise ValueError(f"leg {lay.legs[i].name} has {Ja.shape[1]} minimal joints: (5.28) needs 3")
    Sc, Su = Ja[0:3, :], Ja[3:6, :]
    L = np.linalg.solve(Sc.T, Su.T).T
    Q = L @ g.Jdot_v_rel[0:3] - g.Jdot_v_rel[3:6]
    return L, Q


def relative_motion(out, lay, i, v) -> tuple[np.ndarray, np.ndarray]:
    """(p̃̇_i, ω̃_i) (5.28a): the leg CoM's velocity and angular velocity relative to the base."""
    g = leg(out, lay, i)
    Ja = g.J[:, list(g.columns)]
    rel = Ja @ np.asarray(v)[list(g.columns)]
    return rel[0:3], rel[3:6]


def _foot_rows(out, lay, i):
    """The leg's first contact: (J_c (3×n), J̇_c q̇ (3)), base axes."""
    k = lay.legs[i].contacts[0]
    return out["J_foot"][3 * k:3 * k + 3, :], out["Jdot_v_foot"][3 * k:3 * k + 3]


def stance_rates(out, lay, i, v_b, a_b) -> tuple[np.ndarray, np.ndarray]:
    """(q̇_ai, q̈_ai) of a stance leg from the base's v_b, v̇_b (6 each, base frame) by (5.30a,b); J̇_c q̇
    is the kernel's at its v̲."""
    Jc, Jdv = _foot_rows(out, lay, i)
    cols = list(lay.legs[i].columns)
    Ja, Jb = Jc[:, cols], Jc[:, 0:6]
    qd = -np.linalg.solve(Ja, Jb @ np.asarray(v_b))
    qdd = -np.linalg.solve(Ja, Jb @ np.asarray(a_b) + Jdv)
    return qd, qdd


def stance_motion(out, lay, i, qd, qdd) -> dict[str, np.ndarray]:
    """p̃̇_i, ω̃_i, p̃̈_i, ω̃̇_i of a leg moving its minimal joints at q̇_ai, q̈_ai (5.28), (5.29); J̇^a q̇_a
    is the kernel's at its v̲ (which must carry these q̇_ai)."""
    g = leg(out, lay, i)
    Ja = g.J[:, list(g.columns)]
    rel = Ja @ qd
    acc = Ja @ qdd + g.Jdot_v_rel
    return {"p_dot": rel[0:3], "w": rel[3:6], "p_ddot": acc[0:3], "w_dot": acc[3:6]}


def momentum(out, lay, v) -> np.ndarray:
    """h_G = [l_G; k_G] (6, world axes, about the CoM) by (5.35)–(5.39), generalised to c_b ≠ 0."""
    v = np.asarray(v)
    v_b, w_b = v[0:3], v[3:6]
    R, pG = out["R_b"], out["p_G_base"]
    m_b, c_b, I_b = lay.base_mass, lay.base_com, lay.base_inertia
    v_cb = v_b + np.cross(w_b, c_b)
    l = m_b * v_cb
    k = I_b @ w_b - np.cross(pG - c_b, m_b * v_cb)
    for i in range(len(lay.legs)):
        g = leg(out, lay, i)
        p_dot, _ = relative_motion(out, lay, i, v)
        w_i = g.J[3:6, :] @ v
        l = l + g.m * (np.cross(w_b, g.p) + v_b + p_dot)
        k = k + g.I @ w_i - np.cross(pG - g.p, g.m * (np.cross(w_b, g.p) + v_b + p_dot))
    return np.r_[R @ l, R @ k]


def momentum_rate(out, lay, v, a) -> np.ndarray:
    """ḣ_G = [l̇_G; k̇_G] (6, world axes) by (5.40)–(5.43), generalised to c_b ≠ 0; ``a`` = v̲̇."""
    v, a = np.asarray(v), np.asarray(a)
    v_b, w_b, dv_b, dw_b = v[0:3], v[3:6], a[0:3], a[3:6]
    R, pG = out["R_b"], out["p_G_base"]
    m_b, c_b, I_b = lay.base_mass, lay.base_com, lay.base_inertia
    bpG = pG - c_b
    b = m_b * np.cross(w_b, v_b + np.cross(w_b, c_b))
    e = np.cross(w_b, I_b @ w_b) - np.cross(bpG, m_b * np.cross(w_b, np.cross(w_b, c_b)))
    dl = m_b * (dv_b + np.cross(dw_b, c_b))
    dk = I_b @ dw_b - np.cross(bpG, m_b * np.cross(dw_b, c_b))
    for i in range(len(lay.legs)):
        g = leg(out, lay, i)
        cols = list(g.columns)
        Ja = g.J[:, cols]
        p_dot = Ja[0:3, :] @ v[cols]
        p_ddot = Ja[0:3, :] @ a[cols] + g.Jdot_v_rel[0:3]
        v_i = g.J[0:3, :] @ v
        w_i = g.J[3:6, :] @ v
        dw_i = g.J[3:6, :] @ a + g.Jdot_v[3:6]
        ipG = pG - g.p
        b = b + g.m * (np.cross(w_b, p_dot) + np.cross(w_b, v_i))
        e = (e + np.cross(w_b, g.I @ w_i) + g.Idot_w
             - np.cross(ipG, np.cross(w_b, g.m * (np.cross(w_b, g.p) + 2 * p_dot))))
        dl = dl + g.m * (np.cross(dw_b, g.p) + dv_b + p_ddot)
        dk = dk + g.I @ dw_i - np.cross(ipG, g.m * (np.cross(dw_b, g.p) + p_ddot))
    return np.r_[R @ (dl + b), R @ (dk + e)]
