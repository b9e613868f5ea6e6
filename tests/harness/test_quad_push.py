"""quad_push (thesis Fig. 5.24): the default push is "big" — the four-foot stance of the same controller
cannot resist it, while it resists a smaller one — and the push metrics on logs whose answer is known."""
import numpy as np
import pytest

from sim_harness import quad_trot as Q
from sim_harness import trot_metrics as TM


@pytest.mark.parametrize("force, stands", [(300.0, True), (Q.PUSH_N, False)])
def test_four_foot_stance_resists_300_N_but_not_the_default_push(force, stands):
    """Standing still on four feet (no stepping), the quad_push window (3 s from t = 9 s): 300 N moves the
    base a few cm, the default force tips the robot over within the window (the rigid-stance tipping bound
    is ~370 N: m g (w/2) / h)."""
    log, m = Q.run("quad_push", pushes=((9.0, 3.0, (0.0, force, 0.0)),), stepping=False, seconds=12.5)
    assert m["steps"] == 0 and np.all(np.asarray(log["s_control"]) == 1)
    if stands:
        assert not m["fell"] and m["qp_failures"] == 0
        assert 0.01 < m["push_peak_lateral_m"] < 0.1
    else:
        assert m["fell"] and 9.0 < m["fell_time_s"] < 12.0


def _log(y, ref_end=(6.0, 0.0), pushes=((1.0, 1.0, 0.0, 100.0, 0.0),)):
    K = len(y)
    t = np.arange(K) * 0.01
    ref = np.c_[np.linspace(0.0, ref_end[0], K), np.linspace(0.0, ref_end[1], K), np.zeros(K)]
    q = np.zeros((K, 7))
    q[:, 0:2] = ref[:, 0:2]
    q[:, 6] = 1.0
    return dict(t=t, q=q, base_ref=ref, base_ref_end=np.r_[ref_end, 0.0], pushes=np.array(pushes, float).reshape(-1, 5)), t


def test_lateral_deviation_is_across_the_path():
    y = np.r_[np.zeros(100), np.linspace(0, 0.4, 50), np.linspace(0.4, 0.1, 50)]
    log, t = _log(y)
    log["q"][:, 1] += y
    log["q"][:, 0] += 0.3                          # a forward lag is not lateral
    assert np.allclose(TM.lateral_deviation(log), y, atol=1e-12)
    m = TM.push_metrics(log, t)
    assert m["push_peak_lateral_m"] == pytest.approx(0.4) and m["recovered"] is True
    log["q"][-1, 1] += 0.2
    assert TM.push_metrics(log, t)["recovered"] is False
    # a path along +y: the lateral axis is -x
    log2, t2 = _log(np.zeros(200), ref_end=(0.0, 3.0))
    log2["q"][:, 0] -= 0.25
    assert np.allclose(TM.lateral_deviation(log2), 0.25, atol=1e-12)
    log2["pushes"] = np.zeros((0, 5))
    assert TM.push_metrics(log2, t2) == {"push_peak_lateral_m": None, "recovered": None}


def test_push_seeds_draw_within_the_documented_ranges():
    base = Q.SCENARIOS["quad_push"]
    assert Q.seeded(base, None) is base and Q.seeded(base, 0) is base
    sides = set()
    for seed in range(1, 25):
        (t0, dur, f), = Q.seeded(base, seed).pushes
        assert abs(t0 - 9.0) <= 1.0 and dur == 3.0 and f[0] == 0.0 and f[2] == 0.0
        assert 0.75 * Q.PUSH_N <= abs(f[1]) <= 1.25 * Q.PUSH_N
        sides.add(np.sign(f[1]))
    assert sides == {-1.0, 1.0}
    assert Q.seeded(base, 3) == Q.seeded(base, 3)
