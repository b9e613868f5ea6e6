"""wbcgen campaign (sim_harness/campaign.py): the Wilson interval against published values; a 20-run
campaign passes under the local engine and gives the same results under Ray; --resume runs only what
is missing; `wbcgen sim --perturb-seed K` reproduces run K exactly; the outputs (CSV worst first, plot)."""
import csv
import json
import os

import pytest

from sim_harness import campaign as C

SECONDS = "1.2"   # short runs: the test is about the engine, not the scenario's length


def test_wilson_interval_matches_published_values():
    # Newcombe (1998), Table I: 95 % Wilson score intervals
    for (k, n), (lo, hi) in {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605),
                             (0, 20): (0.0, 0.1611), (1, 29): (0.0061, 0.1718)}.items():
        a, b = C.wilson(k, n)
        assert a == pytest.approx(lo, abs=6e-5) and b == pytest.approx(hi, abs=6e-5)
    assert C.wilson(0, 0) == (0.0, 1.0)


def _runs(out):
    runs = {}
    for s, r in C.load_runs(str(out)).items():
        r = dict(r)
        r.pop("wall_s")
        runs[s] = r
    return runs


@pytest.mark.slow
def test_campaign_local_and_ray_agree_resume_and_reproduce(tmp_path, capsys):
    pytest.importorskip("ray", reason="the test extra installs Ray")
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    common = ["towr_roll_flat", "--runs", "20", "--first", "3", "--seconds", SECONDS, "--jobs", "2"]
    assert C.main([*common, "--out", str(local)]) == 0
    summary = json.loads((local / "campaign.json").read_text())
    assert summary["runs"] == 20 and summary["passed"] == 20 and summary["target_met"]
    runs = _runs(local)
    assert sorted(runs) == list(range(3, 23))
    assert len({json.dumps(r["perturbation"], sort_keys=True) for r in runs.values()}) == 20
    assert C.main([*common, "--out", str(ray_out), "--engine", "ray"]) == 0
    assert _runs(ray_out) == runs
    # resume: three runs lost, the rest kept; only those three run again, with the same results
    for s in (4, 9, 20):
        os.remove(C.run_file(str(local), s))
    capsys.readouterr()
    assert C.main([*common, "--out", str(local), "--resume"]) == 0
    out = capsys.readouterr().out
    assert "17 of 20 runs already" in out and out.count("| seed") == 3
    assert _runs(local) == runs
    # a resume with other ranges is refused
    assert C.main([*common, "--out", str(local), "--resume", "--payload-frac", "0.1"]) == 2
    # run 9, alone, by wbcgen sim --perturb-seed 9
    from sim_harness import run
    sim_out = tmp_path / "sim9"
    run.main(["towr_roll_flat", "--out", str(sim_out), "--seconds", SECONDS, "--perturb-seed", "9", "--no-plots"])
    m = json.loads((sim_out / "metrics.json").read_text())
    assert m["perturbation"] == runs[9]["perturbation"]
    for k, v in runs[9]["metrics"].items():
        assert m[k] == v, k
    # the CSV has every run and the plot exists
    with open(local / "runs.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(int(r["seed"]) for r in rows) == list(range(3, 23)) and "payload_kg" in rows[0]
    assert (local / "success_vs_perturbation.png").stat().st_size > 10_000


def test_worst_runs_come_first():
    rs = [{"seed": 1, "passed": True}, {"seed": 2, "passed": False, "failed_checks": ["a"]},
          {"seed": 3, "passed": False, "fell": True, "fell_time_s": 4.0},
          {"seed": 4, "passed": False, "error": "boom"}, {"seed": 5, "passed": False, "fell": True, "fell_time_s": 1.0},
          {"seed": 6, "passed": False, "failed_checks": ["a", "b"]}]
    assert [r["seed"] for r in sorted(rs, key=C.severity)] == [4, 5, 3, 6, 2, 1]


def test_bad_options_are_one_line_errors(capsys):
    assert C.main(["towr_roll_flat", "--runs", "0"]) == 2
    assert C.main(["towr_roll_flat", "--runs", "2", "--friction", "0.9,0.5"]) == 2
    err = capsys.readouterr().err
    assert "LO 0.9 is above HI 0.5" in err and "Traceback" not in err
