"""codegen.spec: robot.toml errors are one line naming the file and the field."""
import numpy as np
import pytest

from codegen.errors import WbcgenError
from codegen.spec import load_control, load_spec
from conftest import REPO

GOOD = open(f"{REPO}/robots/towr_isir/robot.toml").read()


def write(tmp_path, text):
    p = tmp_path / "robot.toml"
    p.write_text(text.replace('urdf = "towr_isir.urdf"', f'urdf = "{REPO}/robots/towr_isir/towr_isir.urdf"'))
    return str(p)


@pytest.mark.parametrize("old,new,field,problem", [
    ('name = "towr_isir"', 'name = 3', "robot.name", "wrong type"),
    ('type = "wheel"', 'type = "hover"', "contacts[0].type", "not 'wheel' or 'point'"),
    ("radius = 0.075", "radius = -0.075", "contacts[0].radius", "must be > 0"),
    ('type = "centroidal"', 'type = "dance"', "tasks[0].type", "is not one of"),
    ("level = 1", "level = 0", "tasks[0].level", ">= 1"),
    ("com_kp = [9000.0, 9000.0, 9000.0]", "com_kp = [9000.0, 9000.0]", "gains.com_kp", "must be 3 numbers"),
    ("wheel_kd = 1.0", "wheel_kd = -1.0", "gains.wheel_kd", ">= 0"),
    ("wheel_kd = 1.0", "wheel_kd = 1.0\nwheel_kx = 2.0", "gains.wheel_kx", "unknown gain"),
    ("period = 0.002", "period = 0.0", "control.period", "> 0"),
    ("friction = 0.7", "friction = -0.7", "limits.friction", "> 0"),
])
def test_bad_field_is_one_line(tmp_path, old, new, field, problem):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(WbcgenError) as exc:
        load_control(load_spec(path))
    msg = str(exc.value)
    assert msg.startswith(path) and field in msg and problem in msg and "\n" not in msg


def test_not_toml(tmp_path):
    path = write(tmp_path, "[robot\nname=")
    with pytest.raises(WbcgenError, match="not valid TOML"):
        load_spec(path)


def test_good_spec_levels():
    c = load_control(load_spec(f"{REPO}/robots/towr_isir_arm/robot.toml"))
    assert [[t.name for t in lv] for lv in c.levels()] == [["centroidal"], ["wheels"], ["arm"]]
    assert c.tasks[0].exclude == ("arm_j1",)


# ---- gain profiles: extends and their own task lists --------------------------------------------

ARM = open(f"{REPO}/robots/towr_isir_arm/robot.toml").read()


def write_arm(tmp_path, text):
    p = tmp_path / "robot.toml"
    p.write_text(text.replace('urdf = "towr_isir_arm.urdf"', f'urdf = "{REPO}/robots/towr_isir_arm/towr_isir_arm.urdf"'))
    return str(p)


PROFILES = '''
[gain_profiles.a]
wheel_kp = 3.0
com_kd = [1.0, 2.0, 3.0]

[gain_profiles.b]
extends = "a"
wheel_kp = 4.0

[[gain_profiles.b.tasks]]
name = "t_com"
type = "com"
level = 1
exclude = ["arm_j1"]

[[gain_profiles.b.tasks]]
name = "t_ang"
type = "angular_momentum"
level = 1
weight = 0.5
exclude = ["arm_j1"]

[[gain_profiles.b.tasks]]
name = "t_arm"
type = "frame"
frame = "arm_ee"
level = 2

[gain_profiles.c]
extends = "b"
wheel_kd = 7.0
'''


def test_extends_starts_from_the_other_profile_and_tasks_are_inherited(tmp_path):
    """Each key: the profile's own value, else its parent's (recursively), else [gains]; the tasks: its own
    list, else its parent's, else [[tasks]] — checked against the tables as written, not the code's view."""
    spec = load_spec(write_arm(tmp_path, ARM + PROFILES))
    c = load_control(spec)
    base = c.gains
    a, b, cc = c.gains_of("a"), c.gains_of("b"), c.gains_of("c")
    assert a["wheel_kp"][0] == 3.0 and list(a["com_kd"]) == [1.0, 2.0, 3.0]
    assert b["wheel_kp"][0] == 4.0 and list(b["com_kd"]) == [1.0, 2.0, 3.0]       # b's own, a's
    assert cc["wheel_kp"][0] == 4.0 and cc["wheel_kd"][0] == 7.0 and list(cc["com_kd"]) == [1.0, 2.0, 3.0]
    for g in (a, b, cc):   # what no profile on the chain sets is [gains]'
        assert list(g["frame_kp"]) == list(base["frame_kp"]) and g["angmom_kd"].tolist() == base["angmom_kd"].tolist()
    assert c.tasks_of("a") == c.tasks_of(None) == c.tasks_of("default") == c.tasks
    assert [t.name for t in c.tasks_of("b")] == ["t_com", "t_ang", "t_arm"] == [t.name for t in c.tasks_of("c")]
    t_ang = c.tasks_of("b")[1]
    assert (t_ang.type, t_ang.level, t_ang.weight, t_ang.exclude) == ("angular_momentum", 1, 0.5, ("arm_j1",))
    assert [t.name for t in c.tasks] == ["centroidal", "wheels", "arm"]    # [[tasks]] untouched
    with pytest.raises(KeyError):
        c.tasks_of("zz")


def test_the_committed_split_and_low_wheel_profiles(tmp_path):
    """robots/towr_isir_arm: rough_terrain_split = rough_terrain's gains on the split hierarchy of thesis
    Fig. 3.6; rough_terrain_wheels_low = rough_terrain with K_w, D_w ten times lower (Fig. 3.9)."""
    import tomllib
    raw = tomllib.loads(ARM)
    c = load_control(load_spec(f"{REPO}/robots/towr_isir_arm/robot.toml"))
    rt, split, low = (c.gains_of(p) for p in ("rough_terrain", "rough_terrain_split", "rough_terrain_wheels_low"))
    assert all(np.array_equal(rt[k], split[k]) for k in rt)
    assert [k for k in rt if not np.array_equal(rt[k], low[k])] == ["wheel_kp", "wheel_kd"]
    assert low["wheel_kp"][0] == raw["gains"]["wheel_kp"] / 10 and low["wheel_kd"][0] == raw["gains"]["wheel_kd"] / 10
    assert "wheel_kp" not in raw["gain_profiles"]["rough_terrain"]       # it does inherit [gains]' 10, 1
    levels = sorted({t.level for t in c.tasks_of("rough_terrain_split")})
    by_level = [[(t.type, t.exclude) for t in c.tasks_of("rough_terrain_split") if t.level == lv] for lv in levels]
    assert by_level == [[("com", ("arm_j1",)), ("angular_momentum", ("arm_j1",))], [("wheels", ())], [("frame", ())]]
    assert c.tasks_of("rough_terrain_wheels_low") == c.tasks


@pytest.mark.parametrize("old,new,field,problem", [
    ('extends = "a"', 'extends = "b"', "gain_profiles.b.extends", "extends itself"),
    ('extends = "a"', 'extends = "c"', "gain_profiles.c.extends", "a cycle: 'b' -> 'c' -> 'b'"),
    ('extends = "a"', 'extends = "nope"', "gain_profiles.b.extends", "no profile 'nope' (known: rough_terrain, rough_terrain_split, rough_terrain_wheels_low, rough_terrain_arm_heavy, a, c)"),
    ('extends = "a"', 'extends = ["a"]', "gain_profiles.b.extends", "not a list"),
    ('name = "t_ang"', 'name = "t_com"', "gain_profiles.b.tasks[1].name", "also the name of gain_profiles.b.tasks[0]"),
    ('level = 2\n', 'level = 0\n', "gain_profiles.b.tasks[2].level", ">= 1"),
    ('weight = 0.5', 'weight = 1e9', "gain_profiles.b.tasks[1].weight", "between"),
    ('type = "angular_momentum"', 'type = "angmom"', "gain_profiles.b.tasks[1].type", "is not one of"),
    ('wheel_kd = 7.0', 'wheel_kd = -7.0', "gain_profiles.c.wheel_kd", ">= 0"),
])
def test_bad_profile_is_one_line(tmp_path, old, new, field, problem):
    assert old in PROFILES
    path = write_arm(tmp_path, ARM + PROFILES.replace(old, new, 1))
    with pytest.raises(WbcgenError) as exc:
        load_control(load_spec(path))
    msg = str(exc.value)
    assert msg.startswith(path + ": " + field + ": ") and problem in msg and "\n" not in msg, msg


@pytest.mark.parametrize("old,new,field,problem", [
    ('level = 1\nexclude = ["arm_j1"]', 'level = 1\nexclude = []', "gain_profiles.b.tasks[0].exclude",
     "must be [arm_j1]"),
    ('frame = "arm_ee"', 'frame = "base_link"', "gain_profiles.b.tasks[2].frame", "is not frame task 1"),
])
def test_profile_tasks_must_run_on_the_kernels_of_tasks(tmp_path, old, new, field, problem):
    """The kernels are generated once, for [[tasks]]: a profile's J_G exclude set and frames are theirs."""
    from codegen.model import load_urdf
    from codegen.spec import check_against_model
    assert old in PROFILES
    path = write_arm(tmp_path, ARM + PROFILES.replace(old, new, 1))
    spec = load_spec(path)
    with pytest.raises(WbcgenError) as exc:
        check_against_model(spec, load_urdf(spec.urdf))
    msg = str(exc.value)
    assert msg.startswith(path + ": " + field + ": ") and problem in msg and "\n" not in msg, msg
    # the same file with the profile's list as written is accepted
    spec = load_spec(write_arm(tmp_path, ARM + PROFILES))
    check_against_model(spec, load_urdf(spec.urdf))
