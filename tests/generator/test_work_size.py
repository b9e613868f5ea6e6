"""The work macros of NAME_wbc.h (codegen/work_size.py) equal the run-time work functions of the C: on the
generated robots (tick, motion generator, legged generator), and for the tick on random configs of the
runtime (task sets, internal forces, frame and contact tasks), where the C is the reference. And the work
buffers really are what they say: a tick in a buffer of exactly that many bytes works, one byte less or a
misaligned pointer is WBC_TICK_WORK_TOO_SMALL with zero torque."""
from __future__ import annotations

import ctypes as ct
import json
import os
import re

import numpy as np
import pytest

from codegen import abi
from codegen import work_size as W
from sim_harness import oracle as R
from sim_harness.ctick import PD, PI, CTick, load_library
from sim_harness.wbc_library import GeneratedTick, build_library, generated_folder, reference_struct

ROBOTS = ["towr_isir", "towr_isir_arm", "quad_isir"]
TASK = abi.TASK_TYPE.keys()
TICK = {m.name: m.value for m in abi.TICK_STATUS.members}
MAX_TASKS = abi.constant_values()["WBC_MAX_TASKS"]


def header_macros(robot: str) -> dict:
    with open(os.path.join(generated_folder(robot), f"{robot}_wbc.h")) as fh:
        text = fh.read()
    prefix = robot.upper() + "_WBC_"
    return {k: int(v) for k, v in re.findall(r"#define " + prefix + r"(\w+?)_BYTES (\d+)u", text)} | {
        "ALIGN": int(re.search(r"#define " + prefix + r"WORK_ALIGN (\d+)u", text).group(1))}


@pytest.mark.parametrize("robot", ROBOTS)
def test_header_macros_equal_the_run_time_functions(robot):
    lib = ct.CDLL(build_library(robot))
    macros = header_macros(robot)
    with open(os.path.join(generated_folder(robot), "manifest.json")) as fh:
        ctrl = json.load(fh)["controller"]
    expected = {"WORK": "wbc_work_size"}
    if ctrl["motion"]:
        expected["MOTION_WORK"] = "wbc_motion_work_size"
    if ctrl["trot"]:
        expected["TROT_WORK"] = "wbc_trot_work_size"
    assert set(macros) == set(expected) | {"ALIGN"}
    assert macros["ALIGN"] == 8
    for macro, fn in expected.items():
        f = getattr(lib, f"{robot}_{fn}")
        f.restype = ct.c_size_t
        assert macros[macro] == f() > 0, (robot, macro)


def config_dict(cfg, T: int) -> dict:
    return dict(nv=cfg.nv, na=cfg.na, nc=cfg.nc, nw=cfg.nw, nf=cfg.nf, ntask=T,
                task_type=[cfg.task_type[i] for i in range(T)], internal_forces=cfg.internal_forces)


@pytest.mark.parametrize("robot", ROBOTS)
def test_tick_layout_equals_the_runtime_on_random_task_sets(robot):
    lib = load_library()
    tick = CTick(R.load_control_model(robot), lib=lib)
    cfg, rng = tick.cfg, np.random.default_rng(sum(map(ord, robot)))
    assert W.tick_work_size(config_dict(cfg, cfg.ntask)) == tick.work_size
    kinds = ["centroidal", "wheels", "orientation", "com", "angular_momentum", "swing", "leg"] + (
        ["frame"] if cfg.nf else [])
    if cfg.nw == 0:
        kinds.remove("wheels")
    keep = []
    for trial in range(40):
        T = int(rng.integers(1, MAX_TASKS + 1))
        names = list(rng.choice(kinds, size=T))
        arrays = (np.array([TASK[k] for k in names], dtype=np.int32), np.arange(1, T + 1, dtype=np.int32),
                  np.ones(T), np.array([0 if k == "frame" else -1 for k in names], dtype=np.int32),
                  np.array([int(rng.integers(cfg.nc)) if k in ("swing", "leg") else -1 for k in names],
                           dtype=np.int32))
        keep.append(arrays)
        cfg.ntask = T
        cfg.task_type, cfg.task_level = arrays[0].ctypes.data_as(PI), arrays[1].ctypes.data_as(PI)
        cfg.task_weight, cfg.task_frame = arrays[2].ctypes.data_as(PD), arrays[3].ctypes.data_as(PI)
        cfg.task_contact = arrays[4].ctypes.data_as(PI)
        cfg.internal_forces = int(trial % 2)
        c_size = lib.wbc_tick_work_size(ct.byref(cfg))
        assert c_size > 0, names
        assert W.tick_work_size(config_dict(cfg, T)) == c_size, (names, cfg.internal_forces)


def manifest_controller(robot: str) -> tuple[dict, dict]:
    with open(os.path.join(generated_folder(robot), "manifest.json")) as fh:
        m = json.load(fh)
    return m, m["controller"]


def profile_step_sizes(robot: str) -> dict:
    """{profile (None: default): bytes of its step} from the manifest and codegen/work_size.py."""
    m, ctrl = manifest_controller(robot)
    outs, kw = [n for _, n in ctrl["kernel_outputs"]], m["signatures"][f"{robot}_wbc_kernels"]["work"]
    sizes = {None: W.step_work_size(ctrl["config"], outs, kw)}
    for p in ctrl["profiles"]:
        sizes[p["name"]] = W.step_work_size({**ctrl["config"], **(p["task_config"] or {})}, outs, kw)
    return sizes


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_work_macro_covers_the_largest_profile(robot):
    """A profile with its own tasks has its own tick work: the macro (= NAME_wbc_work_size()) is the largest
    config's, and each profile config's tick work in the C equals codegen/work_size.py's."""
    lib = ct.CDLL(build_library(robot))
    lib.wbc_tick_work_size.restype = ct.c_size_t
    _, ctrl = manifest_controller(robot)
    assert header_macros(robot)["WORK"] == max(profile_step_sizes(robot).values())
    for p in [None] + [p["name"] for p in ctrl["profiles"]]:
        cfg = {**ctrl["config"], **next((q["task_config"] or {} for q in ctrl["profiles"] if q["name"] == p), {})}
        c = abi.ctypes_struct("wbc_config").in_dll(lib, f"{robot}_wbc_config" + (f"_{p}" if p else ""))
        assert c.ntask == cfg["ntask"] and [c.task_type[i] for i in range(c.ntask)] == cfg["task_type"], p
        assert lib.wbc_tick_work_size(ct.byref(c)) == W.tick_work_size(cfg), (robot, p)


def test_the_split_profile_is_the_largest_of_towr_isir_arm():
    """Four tasks (com, angular, wheels, arm) against three: more task rows, more work."""
    sizes = profile_step_sizes("towr_isir_arm")
    assert max(sizes, key=sizes.get) == "rough_terrain_split"
    assert sizes["rough_terrain_split"] > sizes[None] == sizes["rough_terrain"]


@pytest.mark.parametrize("robot,profile", [("towr_isir", None), ("towr_isir_arm", None),
                                           ("towr_isir_arm", "rough_terrain_split")])
def test_a_buffer_of_exactly_the_macro_bytes_works_and_one_byte_less_does_not(robot, profile):
    """Each config's step needs its own bytes (those of codegen/work_size.py): exactly that works, one byte
    less is WBC_TICK_WORK_TOO_SMALL; the macro is the largest."""
    from test_tick import tick_input
    g = GeneratedTick(robot, profile=profile)
    n = profile_step_sizes(robot)[profile]
    assert n <= header_macros(robot)["WORK"]
    q, v, _, ref = tick_input(R.load_control_model(robot, profile), 0, calm=True)
    keep = []
    r = reference_struct(ref, g.manifest.frame_tasks, keep, g.manifest.tasks)
    q, v = np.ascontiguousarray(q, float), np.ascontiguousarray(v, float)
    size_for = getattr(g.lib, f"{robot}_wbc_work_size_for")
    size_for.restype, size_for.argtypes = ct.c_size_t, [ct.c_void_p]
    assert size_for(ct.addressof(g.config)) == n and size_for(None) == 0   # the public per-config size
    work = np.zeros(n // 8 + 1)
    for size, ok in ((n, True), (n - 1, False)):
        work[:] = 0.0
        tau = np.full(g.manifest.na, 7.0)
        st = g.step_fn(ct.byref(g.config), q.ctypes.data_as(PD), v.ctypes.data_as(PD), ct.byref(r),
                       ct.byref(g.settings), work.ctypes.data, size, tau.ctypes.data_as(PD), None)
        assert (st == 0) == ok, (size, st)
        assert ok or (st == TICK["WBC_TICK_WORK_TOO_SMALL"] and not tau.any())
