"""codegen.spec: robot.toml errors are one line naming the file and the field."""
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
