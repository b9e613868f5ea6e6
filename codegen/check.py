"""``wbcgen check``: generate, build, and compare every generated function with numeric Pinocchio.

The generated library is loaded through CasADi's standard entry points (``casadi.external``) — the
same way a user would — and evaluated on random states; Pinocchio (the oracle) loads the same URDF
with a free-flyer. The error reported per function is the worst over the samples of
``max|generated − pinocchio| / max(max|pinocchio|, 1)``, i.e. relative to the size of the quantity
(absolute for quantities smaller than one in SI units).
"""
from __future__ import annotations

import os
import tempfile

import casadi as ca
import numpy as np

from .build import build
from .errors import WbcgenError
from .emit import generate
from .model import load_urdf

TOLERANCE = 1e-9


def random_state(model, rng):
    """(q, v, a): joints uniform within their limits (±π when unbounded), a random unit quaternion."""
    q = np.zeros(model.nq)
    q[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for b in model.joints:
        lo, hi = max(b.lower, -np.pi), min(b.upper, np.pi)
        q[b.idx_q] = rng.uniform(lo, hi) if hi > lo else lo
    return q, rng.normal(size=model.nv), rng.normal(size=model.nv)


def pinocchio_q(model, q):
    """Our q → Pinocchio's q: a continuous joint's angle becomes (cos, sin)."""
    out = list(q[:7])
    for b in model.joints:
        out += [np.cos(q[b.idx_q]), np.sin(q[b.idx_q])] if b.jtype == "continuous" else [q[b.idx_q]]
    return np.array(out)


def pinocchio_reference(pmodel, pdata, model, manifest, q, v, a):
    """The value of every function of ``manifest`` computed by Pinocchio at (q, v, a)."""
    import pinocchio as pin

    name = manifest["name"]
    qp = pinocchio_q(model, q)
    M = pin.crba(pmodel, pdata, qp)
    M = np.triu(M) + np.triu(M, 1).T
    ref = {
        f"{name}_mass_matrix": M,
        f"{name}_nonlinear_effects": pin.nonLinearEffects(pmodel, pdata, qp, v).copy(),
        f"{name}_gravity": pin.computeGeneralizedGravity(pmodel, pdata, qp).copy(),
        f"{name}_inverse_dynamics": pin.rnea(pmodel, pdata, qp, v, a).copy(),
        f"{name}_com": pin.centerOfMass(pmodel, pdata, qp).copy(),
        f"{name}_centroidal_map": pin.computeCentroidalMap(pmodel, pdata, qp).copy(),
    }
    pin.computeCentroidalMomentumTimeVariation(pmodel, pdata, qp, v, np.zeros(model.nv))
    ref[f"{name}_centroidal_bias"] = pdata.dhg.vector.copy()
    pin.ccrba(pmodel, pdata, qp, v)
    Ig = pdata.Ig.matrix().copy()
    ref[f"{name}_centroidal_inertia"] = Ig
    ref[f"{name}_centroidal_jacobian"] = np.linalg.solve(Ig, ref[f"{name}_centroidal_map"])
    pin.forwardKinematics(pmodel, pdata, qp, v, np.zeros(model.nv))
    pin.updateFramePlacements(pmodel, pdata)
    pin.computeJointJacobians(pmodel, pdata, qp)
    for urdf_name, ident in manifest["frames"].items():
        for qty in ("position", "rotation", "jacobian", "jdot_v"):
            if f"{name}_{ident}_{qty}" in ref:   # a frame function may never stand in for another one
                raise WbcgenError(manifest["urdf"], f"frame '{urdf_name}'",
                                  f"its function {name}_{ident}_{qty} has the name of another function")
        frame = model.frame(urdf_name)
        ftype = pin.BODY if frame.kind == "link" else (pin.JOINT if pmodel.existJointName(urdf_name)
                                                       else pin.FIXED_JOINT)
        fid = pmodel.getFrameId(urdf_name, ftype)
        ref[f"{name}_{ident}_position"] = pdata.oMf[fid].translation.copy()
        ref[f"{name}_{ident}_rotation"] = pdata.oMf[fid].rotation.copy()
        ref[f"{name}_{ident}_jacobian"] = pin.getFrameJacobian(pmodel, pdata, fid, pin.LOCAL_WORLD_ALIGNED).copy()
        ref[f"{name}_{ident}_jdot_v"] = pin.getFrameClassicalAcceleration(
            pmodel, pdata, fid, pin.LOCAL_WORLD_ALIGNED).vector.copy()
    return ref


def compare_library(out_dir: str, manifest: dict, samples: int = 20, seed: int = 0) -> dict[str, float]:
    """Worst error per function of the built library in ``out_dir`` against Pinocchio."""
    import pinocchio as pin

    urdf = os.path.join(out_dir, manifest["urdf"])
    model = load_urdf(urdf, couplings=(manifest.get("spec") or {}).get("couplings") or ())
    pmodel = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    pdata = pmodel.createData()
    lib = os.path.join(out_dir, "build", f"lib{manifest['name']}.so")
    # the contact, control-tick, motion-generator and leg-CoM kernels have their own Pinocchio cross-checks
    # (tests/generator/test_tick_kernels.py, tests/runtime/test_motion.py, tests/generator/test_leg_com.py)
    if len(set(manifest["functions"])) != len(manifest["functions"]):
        raise WbcgenError(os.path.join(out_dir, "manifest.json"), "functions", "a function name appears twice")
    funcs = {fn: ca.external(fn, lib) for fn in manifest["functions"]
             if not fn.endswith(("_wbc_kernels", "_contacts", "_motion", "_leg_com"))}
    rng = np.random.default_rng(seed)
    worst = {fn: 0.0 for fn in funcs}
    for _ in range(samples):
        q, v, a = random_state(model, rng)
        ref = pinocchio_reference(pmodel, pdata, model, manifest, q, v, a)
        args = {"q": q, "v": v, "a": a}
        for fn, f in funcs.items():
            out = np.array(f(*[args[f.name_in(i)] for i in range(f.n_in())])).reshape(np.shape(ref[fn]) or (1,))
            r = np.asarray(ref[fn]).reshape(out.shape)
            err = float(np.max(np.abs(out - r)) / max(float(np.max(np.abs(r))), 1.0))
            worst[fn] = max(worst[fn], err if np.all(np.isfinite(out)) else np.inf)
    return worst


def check(urdf: str, frames: list[str] | None = None, out_dir: str | None = None, name: str | None = None,
          spec=None, samples: int = 20) -> dict[str, float]:
    """Generate + build + compare; return the worst error per function."""
    with tempfile.TemporaryDirectory(prefix="wbcgen-check-") as tmp:
        target = out_dir or tmp
        manifest = generate(urdf, target, name=name, frames=frames, spec=spec)
        build(target)
        return compare_library(target, manifest, samples=samples)
