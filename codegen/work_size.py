"""The work memory of a generated controller, known when it is generated: the compile-time constants
``NAME_WBC_WORK_BYTES``, ``NAME_WBC_MOTION_WORK_BYTES``, ``NAME_WBC_TROT_WORK_BYTES`` of NAME_wbc.h, so
that a firmware can reserve its buffers statically.

This is the run-time layout written a second time: each function below states the C function it equals
(runtime_c/src/wbc_tick.c tick_layout, wbc_qp.c, wbc_motion.c, wbc_step.c and the generated step's
work functions), block for block in the same order. tests/generator/test_work_size.py checks it against
the C on the generated robots and on random configs, so a change of the C layout that is not made here
fails there. The C sizes assume 4-byte int, 8-byte double and 8-byte casadi_int (long long), true of
every target gcc builds the controller for (x86-64, aarch64, the 32-bit Cortex-M ABI).
"""
from __future__ import annotations

from . import abi

WORK_ALIGN = 8          # every work buffer: 8-byte aligned (the step checks; WBC_TICK_WORK_TOO_SMALL)
SIZEOF_DOUBLE, SIZEOF_INT, SIZEOF_CASADI_INT = 8, 4, 8
QP_HEADER_BYTES = 16 + SIZEOF_DOUBLE       # wbc_qp.c qp_header: four ints and a double
TASK_TYPES = {v: k for k, v in abi.TASK_TYPE.keys().items()}   # wbc_task_type value -> robot.toml name


def align8(x: int) -> int:
    return (x + 7) // 8 * 8


def qp_work_size(n: int, m: int) -> int:
    """wbc_qp.c wbc_qp_work_size."""
    return (8 + align8(QP_HEADER_BYTES) + SIZEOF_DOUBLE * (3 * n * n + 11 * n) + align8(SIZEOF_INT * 2 * n)
            + align8(m + n))


def qp_warm_size(n: int) -> int:
    """wbc_qp.c wbc_qp_warm_size."""
    return QP_HEADER_BYTES + (SIZEOF_DOUBLE + 2 * SIZEOF_INT) * n


def task_rows(cfg: dict, task_type: int) -> int:
    """wbc_tick.c task_rows."""
    name = TASK_TYPES[task_type]
    if name == "wheels":
        return cfg["nw"]
    return 3 if name in ("orientation", "swing", "leg", "com", "angular_momentum") else 6


def _doubles(counts) -> int:
    """Bytes of a run of carve() calls: each block holds at least one double."""
    return SIZEOF_DOUBLE * sum(max(c, 1) for c in counts)


def tick_work_size(cfg: dict) -> int:
    """wbc_tick.c wbc_tick_work_size for a config (manifest.json controller.config): tick_layout of the
    config itself — layout_persistent, layout_model, layout_dynamics, layout_controllers."""
    n, na, k, nf, T = cfg["nv"], cfg["na"], 3 * cfg["nc"], cfg["nf"], cfg["ntask"]
    rows = [task_rows(cfg, t) for t in cfg["task_type"]]
    mt, lamtot, mmax = sum(rows), sum(m * m for m in rows), max([1, *rows])
    mcon = 2 * na + 6 + 5 * cfg["nc"]
    nqp = na + (k if cfg["internal_forces"] else 0)
    persistent = (SIZEOF_DOUBLE + align8(qp_warm_size(nqp)) * T + align8(qp_work_size(nqp, mcon))
                  + _doubles([k * n, k * n, k, 3 * k, k, k]))
    model = _doubles([n * n, (k + mt) * n, (k + mt) * n, n * k, k, n, 9, 6 * n, k * n, 6 * nf * n,
                      n * n, n * n, n * n, n, n, n])
    dynamics = _doubles([k * n, n * k, k * k, n * k, n * n, k, k, mt * n, mt, mt, T * n, n, n, n, mt * n,
                         lamtot, mt, mt, max(mt, 6) * (k + mt), n * (k + mt), T * n * n])
    controllers = [na * n, n * n, n * na, na * n, n * na, na * na, n * k, k, n * n, (n + k) * na,
                   na * (n + k), na * na, na, (n + k) * na, 2 * (n + k), mcon * na, mcon, mcon, mt * na,
                   mt * na, mt, mt, mt, na * na, na, na, na, n, n * na, mmax * (n + k), max(mt, na)]
    if cfg["internal_forces"]:
        nz = na + k
        controllers += [k * k, k * na, n * k, max(n, k), 5 * k, nz * nz, nz, mcon * nz, nz]
    return persistent + model + dynamics + _doubles(controllers + [na])


def kernel_work_bytes(work: dict) -> int:
    """The generated step's kernel_work_bytes: the kernel's w then iw, each 8-byte aligned."""
    return align8(work["w"] * SIZEOF_DOUBLE) + align8(work["iw"] * SIZEOF_CASADI_INT)


def step_work_size(cfg: dict, out_sizes: list[int], kernel_work: dict) -> int:
    """wbc_step.c wbc_step_work_size: [kernel outputs | kernel work | tick work]."""
    return align8(sum(out_sizes) * SIZEOF_DOUBLE) + kernel_work_bytes(kernel_work) + tick_work_size(cfg)


def motion_solve_work_size(N: int, mC: int, mA: int) -> int:
    """wbc_motion.c wbc_motion_solve_work_size (system_size: N for a square exact system, else N + mC)."""
    D = N if (mA == 0 and mC == N) else N + mC
    return D * (D + 6) * SIZEOF_DOUBLE + D * SIZEOF_INT


def motion_work_size(nv: int, rows: dict, kernel_work: dict) -> int:
    """wbc_step.c wbc_step_motion_work_size: [kernel outputs | r_vel, r_acc | kernel work | solver work]."""
    N, no, mC, mA = rows["N"], rows["n_omega"], rows["m_C"], rows["m_A"]
    head = 2 * nv + no * N + 2 * no + mC * N + 2 * mC + mA * N + 2 * mA + 6
    solve = max(motion_solve_work_size(N, no, 0), motion_solve_work_size(N, mC, mA))
    return align8(head * SIZEOF_DOUBLE) + kernel_work_bytes(kernel_work) + solve


def trot_work_size(leg_out_sizes: list[int], kernel_work: dict) -> int:
    """The generated step's NAME_wbc_trot_work_size: the leg kernel's outputs, then its work."""
    return align8(sum(max(s, 1) for s in leg_out_sizes) * SIZEOF_DOUBLE) + kernel_work_bytes(kernel_work)


def work_sizes(manifest: dict) -> dict:
    """The work macros of NAME_wbc.h from manifest.json: {"WORK": bytes, "MOTION_WORK": …, "TROT_WORK": …}
    (the last two only for robots with that generator); WORK covers the default config and every gain
    profile's (NAME_wbc_work_size: the largest)."""
    name, ctrl, sigs = manifest["name"], manifest["controller"], manifest["signatures"]
    cfg = ctrl["config"]
    # every profile runs on the same kernels, its own tasks perhaps: the largest config's tick work
    configs = [cfg] + [{**cfg, **(p.get("task_config") or {})} for p in ctrl.get("profiles", [])]
    sizes = {"WORK": max(step_work_size(c, [n for _, n in ctrl["kernel_outputs"]], sigs[f"{name}_wbc_kernels"]["work"])
                         for c in configs)}
    if ctrl.get("motion"):
        sizes["MOTION_WORK"] = motion_work_size(cfg["nv"], ctrl["motion"], sigs[f"{name}_motion"]["work"])
    leg = sigs.get(f"{name}_leg_com")
    if ctrl.get("trot") and leg is not None:
        sizes["TROT_WORK"] = trot_work_size([r * c for _, r, c in leg["outputs"]], leg["work"])
    return sizes
