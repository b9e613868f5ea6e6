"""sim_harness.sweep / `wbcgen sweep`: seeds in parallel processes, one line per seed, "k/N passed"."""
import inspect
import json
import os

import pytest

from sim_harness import scenarios, sweep

SCENARIO = "towr_stand"
SECONDS = 0.2


def _need_seeded_scenarios():
    if "seed" not in inspect.signature(scenarios.get).parameters:
        pytest.skip("scenarios.get(name, seed=...) does not exist yet (the sweep is written against it)")


def test_sweep_two_seeds_in_two_processes(tmp_path):
    _need_seeded_scenarios()
    lines = []
    res = sweep.sweep(SCENARIO, [0, 1], seconds=SECONDS, out=str(tmp_path), jobs=2, echo=lines.append)
    assert [r["seed"] for r in res] == [0, 1]
    for r in res:
        assert r["error"] is None, r.get("traceback")
        with open(os.path.join(tmp_path, f"seed_{r['seed']}", "metrics.json")) as fh:
            m = json.load(fh)
        assert r["passed"] == bool(m["passed"]) and r["failed_checks"] == m.get("failed_checks", []), (r, m)
        assert m["seed"] == r["seed"], (r, m)
        assert os.path.isfile(os.path.join(tmp_path, f"seed_{r['seed']}", "log.npz"))
    k = sum(r["passed"] for r in res)
    assert sum(line.startswith("seed ") for line in lines) == 2, lines
    assert lines[-1] == f"{SCENARIO}: {k}/2 passed", lines
    with open(tmp_path / "sweep.json") as fh:
        summary = json.load(fh)
    assert summary["passed"] == k and summary["total"] == 2


def test_sweep_command(tmp_path, capsys):
    _need_seeded_scenarios()
    from sim_harness.cli import main
    rc = main(["sweep", SCENARIO, "--seeds", "1", "--first", "5", "--jobs", "1", "--seconds", str(SECONDS),
               "--out", str(tmp_path), "--controller", "pd"])
    out = capsys.readouterr().out
    assert "seed   5: " in out and f"{SCENARIO}: " in out and "/1 passed" in out
    assert rc == (0 if f"{SCENARIO}: 1/1 passed" in out else 1)


def test_a_crashing_seed_is_a_failed_seed():
    r = sweep.run_seed("no_such_scenario", 0, None, 0.1, None)
    assert r["passed"] is False and r["error"]
    assert sweep.line(r).startswith("seed   0: ERROR")
    assert main_rc_bad_args() == 2


def main_rc_bad_args():
    from sim_harness.cli import main
    return main(["sweep", SCENARIO, "--seeds", "0"])
