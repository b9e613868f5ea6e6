"""The ch. 3 arm scenarios' objects (sim_harness/arm_world.py) in MuJoCo: the door's hinge spring and
stops, the keyframe still valid with the door's joint, the objects where the scenarios' references
expect them (by ray casts), and the robot clear of them at its stand posture."""
import mujoco
import numpy as np

from sim_harness import arm_world as W
from sim_harness.mujoco_robot import MujocoRobot


def test_door_spring_and_stops():
    r = MujocoRobot("towr_isir_arm", terrain=W.door_course())
    m, d = r.model, r.data
    j = m.joint("door_hinge")
    assert d.qpos[j.qposadr[0]] == 0.0                  # the keyframe gets the door's qpos0
    for angle in (0.3, 1.0):
        d.qpos[j.qposadr[0]] = angle
        mujoco.mj_forward(m, d)
        assert abs(d.qfrc_passive[j.dofadr[0]] + W.DOOR["stiffness"] * angle) < 1e-9
    assert np.allclose(m.jnt_range[j.id], W.DOOR["range"])
    # opening turns the leaf's free end toward +x (away from the robot coming along +x)
    leaf = m.geom("door_leaf").id
    mujoco.mj_forward(m, d)
    assert d.geom_xpos[leaf][0] > W.DOOR["hinge_x"] + 0.1


def _ray(m, d, start, direction):
    geom = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(m, d, np.asarray(start, float), np.asarray(direction, float), None, 1, -1, geom)
    return dist, m.geom(int(geom[0])).name if geom[0] >= 0 else None


def test_objects_are_where_the_references_expect_them():
    r = MujocoRobot("towr_isir_arm", terrain=W.wall_course())
    x = 0.5 * sum(W.WALL["x"])
    dist, name = _ray(r.model, r.data, (x, 0.0, 0.7), (0.0, 1.0, 0.0))
    assert name == "wall" and abs(dist - W.WALL["face_y"]) < 1e-9
    r = MujocoRobot("towr_isir_arm", terrain=W.handrail_course())
    x = 0.5 * sum(W.RAIL["x"])
    dist, name = _ray(r.model, r.data, (x, W.RAIL["y"], 1.5), (0.0, 0.0, -1.0))
    assert name == "rail" and abs(1.5 - dist - (W.RAIL["z"] + W.RAIL["radius"])) < 1e-9
    x = 0.5 * sum(W.DESK["x"])
    dist, name = _ray(r.model, r.data, (x, 0.0, 0.1 + W.DESK["bump"][2]), (0.0, 0.0, 1.0))
    assert name == "desk_top" and abs(0.1 + W.DESK["bump"][2] + dist - W.DESK["clearance"]) < 1e-9


def test_robot_touches_nothing_but_the_ground_at_its_start():
    for build in W.BUILDERS.values():
        r = MujocoRobot("towr_isir_arm", terrain=build())
        r.step(1)
        for k in range(r.data.ncon):
            c = r.data.contact[k]
            assert c.geom1 in r.geom_to_contact or c.geom2 in r.geom_to_contact


def test_a_run_logs_the_door_angle_for_its_replay():
    """run.py logs the world's own joints (world_qpos) that `wbcgen video` replays with q."""
    from sim_harness import run, scenarios
    scn = scenarios.get("arm_door")
    log = {}
    run.run(scn, run.make_controller("pd", scn.robot, scn.period), 0.02, plots=False, log=log)
    r = MujocoRobot("towr_isir_arm", terrain=W.door_course())
    assert log["world_qpos"].shape == (10, 1) and r.world_qadr.tolist() == [r.model.joint("door_hinge").qposadr[0]]
