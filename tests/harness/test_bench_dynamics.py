"""Smoke test of ``wbcgen bench dynamics``: HyQ with one frame, few repetitions.

Runtime: ~40 s (the callgrind counts) once the Pinocchio driver is cached in ~/.cache/wbcgen; its first build takes ~65 s
(one-off). WBCGEN_BENCH_NO_PINOCCHIO=1 skips the C++ side (the generated column is still tested).
"""
from __future__ import annotations

import json
import os
import re

import pytest

from sim_harness.bench import dynamics

HYQ = os.path.join("hyq_description", "robots", "hyq_no_sensors.urdf")


def _hyq_urdf() -> str:
    prefix = dynamics.pinocchio_prefix()
    candidates = []
    if prefix:
        candidates.append(os.path.join(prefix, "share", "example-robot-data", "robots", HYQ))
    try:
        import example_robot_data

        candidates.append(os.path.join(example_robot_data.getModelPath(HYQ), HYQ))
    except Exception:  # noqa: BLE001 -- any failure just means "not available this way"
        pass
    for c in candidates:
        if os.path.isfile(c):
            return c
    pytest.skip("example-robot-data's HyQ URDF not found")


@pytest.fixture(scope="module")
def hyq_dir(tmp_path_factory):
    from codegen.emit import generate

    out = str(tmp_path_factory.mktemp("hyq"))
    generate(_hyq_urdf(), out, frames=["lf_foot"])
    return out


def test_bench_dynamics_smoke(hyq_dir, tmp_path, capsys):
    json_path = tmp_path / "bench.json"
    rc = dynamics.main([hyq_dir, "--rounds", "2", "--repeats", "2", "--target-us", "200",
                        "--json", str(json_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    with open(os.path.join(hyq_dir, "manifest.json")) as fh:
        manifest = json.load(fh)
    res = json.loads(json_path.read_text())
    with_pin = res["pinocchio"]
    if os.environ.get("WBCGEN_BENCH_NO_PINOCCHIO", "") in ("", "0"):
        assert with_pin, res["warnings"]

    number = r"\d+\.\d+"
    ratio = r"\d+\.\d+x" if with_pin else "—"
    pin_col = number if with_pin else "—"
    for fn in manifest["functions"] + [dynamics.PAIR_LABEL]:
        line = rf"^{re.escape(fn)}\s+{number}\s+{pin_col}\s+{ratio}(\s|$)"
        assert re.search(line, out, re.M), f"no ratio line for {fn}:\n{out}"

    rows = {r["function"]: r for r in res["rows"]}
    assert res["cpu"] and res["cpu"] in out.splitlines()[0]
    for fn in manifest["functions"]:
        assert rows[fn]["generated_us"] > 0
        assert rows[fn]["generated_samples"] == 4
        # the figure is the smaller of the two rounds' medians
        assert rows[fn]["generated_us"] == min(rows[fn]["generated_round_medians_us"])
        if res["instructions_counted"]:
            assert rows[fn]["generated_instructions"] > 0 and rows[fn]["fma_instructions"] > 0
            if with_pin:
                assert rows[fn]["pinocchio_instructions"] > 0
                assert rows[fn]["instruction_ratio"] == pytest.approx(
                    rows[fn]["pinocchio_instructions"] / rows[fn]["generated_instructions"])
    if res["instructions_counted"]:
        pair = rows[dynamics.PAIR_LABEL]     # the pair costs what its two calls cost
        two = rows[f"{manifest['name']}_mass_matrix"]["generated_instructions"] + \
            rows[f"{manifest['name']}_nonlinear_effects"]["generated_instructions"]
        assert abs(pair["generated_instructions"] - two) <= 0.02 * two
        if with_pin:
            assert rows[fn]["pinocchio_us"] > 0 and rows[fn]["ratio"] > 0
    if with_pin:
        # same state on both sides: the values agree (a mismatch would only be a warning)
        assert set(res["value_errors"]) == set(manifest["functions"])
        assert max(res["value_errors"].values()) < 1e-9, res["warnings"]
        assert not res["warnings"]


def test_bench_dynamics_unknown_target(capsys):
    assert dynamics.main(["no_such_robot_xyz"]) == 2      # bad input
    assert "no_such_robot_xyz" in capsys.readouterr().err


def test_bench_dynamics_resolves_committed_robot_name():
    root = os.path.join(dynamics.REPO_ROOT, "generated_c")
    names = sorted(n for n in os.listdir(root) if os.path.isfile(os.path.join(root, n, "manifest.json"))) \
        if os.path.isdir(root) else []
    if not names:
        pytest.skip("no committed generated_c/<name>/")
    assert dynamics.resolve_dir(names[0]) == os.path.join(root, names[0])


@pytest.mark.slow
def test_bench_dynamics_on_a_spec_robot_times_every_function(tmp_path, capsys):
    """A folder generated from a robot.toml also holds multi-output kernels (NAME_contacts,
    NAME_wbc_kernels): the C driver times them too."""
    import shutil
    src = os.path.join(dynamics.REPO_ROOT, "generated_c", "towr_isir")
    dst = str(tmp_path / "towr_isir")
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("build"))
    rc = dynamics.main([dst, "--rounds", "1", "--repeats", "1", "--target-us", "50", "--no-pinocchio"])
    out = capsys.readouterr().out
    assert rc == 0, out
    for fn in ("towr_isir_contacts", "towr_isir_wbc_kernels", "towr_isir_mass_matrix"):
        assert re.search(rf"^{fn}\s+\d+\.\d+", out, re.M), out
