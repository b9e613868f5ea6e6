"""The ch. 3 comparisons (sim_harness/arm_compare.py): the compared quantities on hand-made logs, the
claims' verdicts, and the Fig. 3.9 pair at full length in closed loop (P-HQP, wheel gains x10 apart)."""
import json

import numpy as np
import pytest

from sim_harness import arm_compare as C


def _log(t, fwd_err, lat_err, wheel_vel_err):
    K = t.size
    com_ref = np.c_[t, np.zeros(K), np.full(K, 0.47)]
    com = com_ref + np.c_[fwd_err, lat_err, np.zeros(K)]
    ref = np.full((K, 4), 13.0)
    return {"t": t, "com": com, "com_ref": com_ref, "heading": np.tile([1.0, 0.0, 0.0], (K, 1)),
            "wheel_vel_ref": ref, "wheel_rate": ref - wheel_vel_err[:, None], "period": 0.002,
            "wheel": np.cumsum(ref - wheel_vel_err[:, None], axis=0) * 0.002}


def test_ratios_and_claims():
    t = np.arange(0.0, 4.0, 0.002)
    s = np.sin(2 * np.pi * t)
    logs = {"pwqp": _log(t, 0.02 * s, 0.01 * s, s), "phqp": _log(t, 0.01 * s, 0.004 * s, s)}
    r = C.ratios("arm_compare", logs)
    assert abs(r["com_fwd_rms_ratio_hqp_over_wqp"] - 0.5) < 1e-9
    assert abs(r["com_lat_p2p_ratio_hqp_over_wqp"] - 0.4) < 1e-3
    assert C.failed_claims("arm_compare", r) == []
    logs = {"wheel_gains_high": _log(t, 0.010 * s, 0 * s, 0.5 * s), "wheel_gains_low": _log(t, 0.0125 * s, 0 * s, s)}
    r = C.ratios("hierarchy", logs)
    assert abs(r["wheel_err_rms_ratio_low_over_high"] - 2.0) < 1e-9
    assert abs(r["com_fwd_rms_rel_diff"] - 0.25) < 1e-9
    assert C.failed_claims("hierarchy", r) == ["com_fwd_rms_rel_diff 0.25 not <= 0.2"]


@pytest.mark.slow
def test_hierarchy_reproduces_fig_3_9(tmp_path):
    """The thesis' Fig. 3.9 claims in closed loop: the wheels' error clearly larger with the low gains,
    the CoM (higher priority) nearly the same; both runs pass their own checks."""
    out = C.run_comparison("hierarchy", str(tmp_path), plots=False)
    assert out["passed"], out["failed_checks"]
    assert out["wheel_err_rms_ratio_low_over_high"] >= 1.5 and out["com_fwd_rms_rel_diff"] <= 0.2
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["passed"] and set(saved["runs"]) == {"wheel_gains_high", "wheel_gains_low"}
    assert (tmp_path / "wheel_gains_low" / "log.npz").exists()
