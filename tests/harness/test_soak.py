"""wbcgen soak (sim_harness/soak.py): per-minute statistics equal numpy's over the same ticks, the checks
catch each failure they name, and a short soak of towr_roll_flat loops its episodes to the requested time."""
import json

import numpy as np
import pytest

from sim_harness import soak as S


def test_minute_statistics_are_those_of_each_minute():
    rng = np.random.default_rng(1)
    t = np.arange(0, 150.0, 0.002)
    wall, cpu = rng.gamma(2.0, 30.0, t.size), rng.gamma(2.0, 20.0, t.size)
    st = S.MinuteStats()
    for a, b in ((0, 20000), (20000, 45001), (45001, t.size)):   # episodes that cut minutes anywhere
        st.add(t[a:b], wall[a:b], cpu[a:b])
        st.close(before=int(np.floor(t[b - 1] / 60.0)))
    st.close()
    assert [m["minute"] for m in st.minutes] == [1, 2, 3] and not st.open
    for m in st.minutes:
        sel = (t >= 60.0 * (m["minute"] - 1)) & (t < 60.0 * m["minute"])
        assert m["ticks"] == sel.sum()
        assert m["cpu_p99_us"] == np.percentile(cpu[sel], 99) and m["wall_max_us"] == wall[sel].max()


def _result(**kw):
    res = {"falls": 0, "first_fall_episode": None, "nonfinite_torques": 0, "qp_failures": 0,
           "minutes": [{"minute": 1, "cpu_p99_us": 100.0}, {"minute": 2, "cpu_p99_us": 110.0}],
           "rss": [{"rss_bytes": 100 << 20}, {"rss_bytes": 120 << 20}, {"rss_bytes": 122 << 20}]}
    res.update(kw)
    return res


def test_checks_name_each_failure():
    assert S.checks(_result()) == []
    assert "fell" in S.checks(_result(falls=2, first_fall_episode=3))[0]
    assert "NaN" in S.checks(_result(nonfinite_torques=1))[0]
    assert "QP failure" in S.checks(_result(qp_failures=5))[0]
    grown = _result(minutes=[{"minute": 1, "cpu_p99_us": 100.0}, {"minute": 9, "cpu_p99_us": 121.0}])
    assert "grew" in S.checks(grown)[0]
    ten = [{"minute": k + 1, "cpu_p99_us": p} for k, p in enumerate([240, 250, 292, 274, 271, 277, 267, 287, 266, 303])]
    assert S.trend_ends(ten) == (250.0, 287.0) and S.checks(_result(minutes=ten)) == []   # noise, no trend
    rising = [{"minute": k + 1, "cpu_p99_us": 250.0 + 12.0 * k} for k in range(10)]
    assert S.trend_ends(rising) == (262.0, 346.0) and "grew" in S.checks(_result(minutes=rising))[0]
    assert S.trend_ends(ten[:1]) == (None, None)
    leak = _result(rss=[{"rss_bytes": 100 << 20}, {"rss_bytes": 120 << 20}, {"rss_bytes": 127 << 20}])
    assert "resident memory" in S.checks(leak)[0]


@pytest.mark.slow
def test_short_soak_loops_the_scenario(tmp_path, capsys):
    out = tmp_path / "soak.json"
    rc = S.main(["towr_roll_flat", "--minutes", "0.3", "--out", str(out)])
    res = json.loads(out.read_text())
    assert rc == (0 if res["passed"] else 1)
    assert res["episodes"] == 3 and res["sim_seconds"] == pytest.approx(18.0)   # 8 + 8 + 2 s
    assert res["falls"] == 0 and res["nonfinite_torques"] == 0 and res["qp_failures"] == 0
    assert [m["ticks"] for m in res["minutes"]] == [9000]
    assert 0 < res["minutes"][0]["cpu_p50_us"] <= res["minutes"][0]["wall_max_us"]
    assert "episode 3:" in capsys.readouterr().out
