"""Large models build in bounded time: functions above the operation threshold are split into parts
and compiled at the cheaper level (codegen/large_model.py), and the result still equals Pinocchio."""
import json
import os
import re
import subprocess
import time

import numpy as np
import pytest

import codegen.large_model as large_model
from codegen.build import build
from codegen.check import TOLERANCE, compare_library
from codegen.emit import generate
from conftest import REPO
from urdf_factory import _inertial, _rpy, random_urdf

RUNTIME = os.path.join(REPO, "runtime_c")


def chain_urdf(n_links: int, seed: int = 0, name: str = "chain") -> str:
    """A serial chain of ``n_links`` links joined by revolute joints about x, y, z in turn."""
    rng = np.random.default_rng(seed)
    parts = [f'<robot name="{name}">', f'<link name="l0">{_inertial(rng)}</link>']
    for k in range(1, n_links):
        axis = " ".join("1" if i == k % 3 else "0" for i in range(3))
        xyz = " ".join(f"{x:.6f}" for x in rng.uniform(-0.2, 0.2, 3))
        parts.append(f'<link name="l{k}">{_inertial(rng)}</link>')
        parts.append(f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
                     f'<origin xyz="{xyz}" rpy="{_rpy(rng)}"/><axis xyz="{axis}"/>'
                     '<limit effort="50" velocity="10" lower="-1.5" upper="1.5"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def compile_flags(out_dir: str, *make_vars: str) -> dict[str, list[str]]:
    """The -O flags make would pass for each generated source file (``make -n``: nothing is run)."""
    proc = subprocess.run(["make", "-n", "-B", "-C", out_dir, "--no-print-directory", f"RUNTIME={RUNTIME}",
                           *make_vars, "all"], capture_output=True, text=True, check=True)
    flags = {}
    for line in proc.stdout.splitlines():
        m = re.search(r"-c (src/(\w+)\.c) ", line)
        if m:
            flags[m.group(2)] = re.findall(r"(?<!\S)-O\w*", line)
    return flags


def test_small_model_gets_the_default_level(write_urdf, tmp_path):
    text, links = random_urdf(5, 7, name="optbot")
    out = str(tmp_path / "gen")
    manifest = generate(write_urdf(text), out, frames=links[1:2])
    opt = manifest["optimization"]
    assert opt["large_functions"] == [] and opt["default"] == "-O2"
    assert opt["large_above_operations"] == large_model.LARGE_OPERATIONS
    assert max(s["operations"] for s in manifest["signatures"].values()) <= opt["large_above_operations"]
    flags = compile_flags(out)
    assert sorted(flags) == sorted(manifest["functions"])
    assert all(f == ["-O2"] for f in flags.values()), flags
    assert not any(re.search(r"f\d+_part", open(os.path.join(out, "src", f"{fn}.c")).read()) for fn in flags)


@pytest.mark.slow
def test_threshold_of_one_operation_splits_every_file_and_still_matches(write_urdf, tmp_path, monkeypatch):
    monkeypatch.setenv("WBCGEN_LARGE_OPERATIONS", "1")
    monkeypatch.setattr(large_model, "PART_STATEMENTS", 40)
    text, links = random_urdf(5, 7, name="optbot")
    out = str(tmp_path / "gen")
    manifest = generate(write_urdf(text), out, frames=links[1:2])
    opt = manifest["optimization"]
    assert opt["large_above_operations"] == 1
    assert sorted(opt["large_functions"]) == sorted(manifest["functions"])
    ops = [manifest["signatures"][fn]["operations"] for fn in opt["large_functions"]]
    assert ops == sorted(ops, reverse=True)
    with open(os.path.join(out, "manifest.json")) as fh:
        assert json.load(fh)["optimization"] == opt
    flags = compile_flags(out)
    assert sorted(flags) == sorted(manifest["functions"])
    assert all(f == [large_model.LARGE_OPT] for f in flags.values()), flags
    assert all(f == ["-O1"] for f in compile_flags(out, "OPT_LARGE=-O1").values())
    mm = open(os.path.join(out, "src", "optbot_mass_matrix.c")).read()
    assert len(re.findall(r"^static void CASADI_PREFIX\(f\d+_part\d+\)", mm, re.M)) >= 3
    build(out)
    subprocess.run(["make", "-B", "-C", out, "--no-print-directory", f"RUNTIME={RUNTIME}",
                    "CFLAGS=-std=c99 -Wall -Wextra -pedantic -Werror", "build/liboptbot.so"],
                   check=True, capture_output=True)
    worst = compare_library(out, manifest, samples=4)
    assert len(worst) == 13 and max(worst.values()) <= TOLERANCE, worst


def test_split_body_keeps_unrecognised_code():
    code = "static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n" \
           "  casadi_real a0;\n  for (;;) a0=1.;\n  return 0;\n}\n"
    assert large_model.split_body(code, 1) == code


@pytest.mark.slow
def test_150_link_chain_generates_builds_and_matches(tmp_path):
    urdf = tmp_path / "chain150.urdf"
    urdf.write_text(chain_urdf(150))
    out = str(tmp_path / "gen")
    t0 = time.monotonic()
    manifest = generate(str(urdf), out)
    t1 = time.monotonic()
    build(out)
    t2 = time.monotonic()
    worst = compare_library(out, manifest, samples=2)
    t3 = time.monotonic()
    print(f"\n150-link chain: generate {t1 - t0:.0f} s, build {t2 - t1:.0f} s, check {t3 - t2:.0f} s, "
          f"total {t3 - t0:.0f} s (budget 600 s); large: {manifest['optimization']['large_functions']}")
    assert manifest["nv"] == 155
    assert "chain_mass_matrix" in manifest["optimization"]["large_functions"]
    assert max(worst.values()) <= TOLERANCE, worst
    assert t3 - t0 < 600


def test_stack_split_puts_the_values_across_parts_in_the_work_and_still_matches(write_urdf, tmp_path, monkeypatch):
    """A function above STACK_OPERATIONS is split at the default level, the values live across its
    parts in the caller's work: NAME_work asks for exactly those, casadi.external (which allocates
    what NAME_work says) gets Pinocchio's values, and the generated C builds -pedantic -Werror."""
    monkeypatch.setattr(large_model, "STACK_OPERATIONS", 100)
    monkeypatch.setattr(large_model, "STACK_PART_STATEMENTS", 40)
    text, links = random_urdf(5, 7, name="stackbot")
    out = str(tmp_path / "gen")
    manifest = generate(write_urdf(text), out, frames=links[1:2])
    assert manifest["optimization"]["large_functions"] == []
    split = 0
    for fn in manifest["functions"]:
        code = open(os.path.join(out, "src", f"{fn}.c")).read()
        m = re.search(r"casadi_real\* a = w; /\* (\d+) values: WBCGEN_WORK_SLOTS \*/", code)
        ops = manifest["signatures"][fn]["operations"]
        if ops <= 100:
            assert m is None, fn
            continue
        assert m and len(re.findall(r"^static void CASADI_PREFIX\(f\d+_part\d+\)\(.*\{$", code, re.M)) >= 3, fn
        assert manifest["signatures"][fn]["work"]["w"] == int(m.group(1)) > 0, fn
        split += 1
    assert split >= 3
    assert all(f == ["-O2"] for f in compile_flags(out).values())
    subprocess.run(["make", "-B", "-C", out, "--no-print-directory", f"RUNTIME={RUNTIME}",
                    "CFLAGS=-std=c99 -Wall -Wextra -pedantic -Werror", "build/libstackbot.so"],
                   check=True, capture_output=True)
    worst = compare_library(out, manifest, samples=4)
    assert len(worst) == 13 and max(worst.values()) <= TOLERANCE, worst


def test_work_slots_are_shared_only_by_values_never_live_together():
    live_in = [set(), {1, 2}, {2, 3}, {4}, {1}, {5}]
    for by_part in (False, True):
        slot, n = large_model._slots(live_in, by_part=by_part)
        occupied = {}                                        # boundaries (parts: b - 1 and b) taken
        for b, live in enumerate(live_in[1:], start=1):
            for x in live:
                occupied.setdefault(x, set()).update((b - 1, b) if by_part else (b,))
        assert sorted(slot) == sorted(occupied) and n == len(set(slot.values()))
        for x in occupied:
            for y in occupied:
                if x != y and occupied[x] & occupied[y]:
                    assert slot[x] != slot[y], (by_part, x, y)
    assert large_model._slots([set(), {1}, {2}, {3}])[1] == 1          # one value at a time: one slot
