"""wbcgen bench sim (sim_harness/bench/sim.py): the phases add up to the loop's wall time, the C tick is
inside the controller call, and the physics-only replay steps the same model with the logged torques
(it ends where the closed loop ended)."""
import numpy as np

from sim_harness import run, scenarios
from sim_harness.bench import sim as B


def test_phases_account_for_the_loop_and_the_replay_is_the_same_physics():
    r = B.measure("towr_stand", seconds=0.6)
    assert r["ticks"] == 300 and r["passed"]
    total = sum(r["per_tick_us"].values()) * r["ticks"] * 1e-6
    assert 0.9 * r["wall_seconds"] <= total <= r["wall_seconds"]    # the phases cover the loop, glue aside
    assert 0 < r["c_tick_us"] <= r["per_tick_us"]["controller"] and r["wrapper_us"] >= 0
    assert r["physics_only_realtime_factor"] > 0 and r["ratio"] == r["realtime_factor"] / r["physics_only_realtime_factor"]
    lines = B.table(r)
    assert lines[-1].startswith("loop / physics-only") and lines[-1].endswith(("MET", "MISSED"))
    assert lines[0].endswith(r["cpu"]) and r["cpu"]


def test_replay_reaches_the_closed_loop_state():
    """Replaying the logged torques for K - 1 ticks reaches the state the loop logged at tick K, with a push
    inside the window (towr_artificial: terrain, and its own push moved to t = 0.1 s)."""
    for push_at in (0.1, None):
        scn = scenarios.get("towr_artificial")
        if push_at is not None:
            scn.pushes = [(push_at, 0.2, [0.0, 150.0, 0.0])]
        ctrl = run.make_controller(scn.controller, scn.robot, scn.period, scn.generator)
        log: dict = {}
        run.run(scn, ctrl, 0.5, None, plots=False, log=log)
        log["tau_joints"] = np.array(list(ctrl.actuated_joints))
        K = len(log["t"])
        _, robot = B.replay_physics(scn, log, ticks=K - 1)
        q, v = robot.state()
        assert np.allclose(q, log["q"][K - 1], rtol=0, atol=1e-9) and np.allclose(v, log["v"][K - 1], rtol=0, atol=1e-7)
        assert np.abs(log["q"][K - 1] - log["q"][0]).max() > 1e-3     # the robot moved: the check is not trivial
