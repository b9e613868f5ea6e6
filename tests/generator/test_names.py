"""codegen.names: no text of a robot description reaches generated C unsanitized, and no frame function
can take the name of a built-in one."""
import os
import re
import subprocess

import pytest

from codegen.check import TOLERANCE, check
from codegen.emit import generate
from codegen.kernels import BUILTIN_FUNCTIONS, FRAME_QUANTITIES
from codegen.names import c_identifier, frame_identifiers, unique_identifiers
from codegen.spec import load_spec
from conftest import REPO
from urdf_factory import random_urdf

HOSTILE = "fl_haa*/\n#undef INFINITY\n#define INFINITY 0.0\n/*"


@pytest.mark.parametrize("name", [HOSTILE, "*/ #error boom /*", "a\"b'c\\d", "\u00e9t\u00e9\u2028x", "\x00\x01",
                                  "int", "9lives", "__x__", "_" * 80, "a" * 200, ""])
def test_identifier_is_plain_c(name):
    ident = c_identifier(name)
    assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", ident), ident
    assert "__" not in ident and not ident.endswith("_") and len(ident) <= 48


def test_identifiers_stay_distinct():
    names = ["a b", "a-b", "a_b", "a__b", "a*/b"]
    ids = unique_identifiers(names)
    assert len(set(ids.values())) == len(names)


def test_frame_never_takes_a_builtin_function_name():
    reserved = set(BUILTIN_FUNCTIONS)
    ids = frame_identifiers(["centroidal", "centroidal_frame", "centroidal frame", "mass", "com"], reserved,
                            FRAME_QUANTITIES)
    assert len(set(ids.values())) == len(ids)
    for ident in ids.values():
        assert not any(f"{ident}_{qty}" in reserved for qty in FRAME_QUANTITIES), ident
    assert ids["mass"] == "mass" and ids["com"] == "com"   # no clash, no rename


def _text_files(root):
    for d, _, files in os.walk(root):
        if os.sep + "build" in d:
            continue
        for f in files:
            if f not in ("manifest.json", "robot.urdf"):
                yield os.path.join(d, f)


@pytest.mark.slow
def test_hostile_joint_name_cannot_inject_code(tmp_path):
    """A joint name that closes a comment and redefines INFINITY: the controller C holds only its
    sanitized identifier, compiles under -Werror, and keeps the wheels' infinite joint limits."""
    urdf = open(f"{REPO}/robots/towr_isir/towr_isir.urdf").read()
    escaped = HOSTILE.replace("\n", "&#10;")
    assert urdf.count('name="fl_haa"') == 1
    (tmp_path / "towr_isir.urdf").write_text(urdf.replace('name="fl_haa"', f'name="{escaped}"'))
    toml = open(f"{REPO}/robots/towr_isir/robot.toml").read()
    toml = toml.replace("fl_haa = 0.0\n", "")        # q_stand: an absent joint stands at 0.0, its value anyway
    toml = toml.replace('mjcf = "towr_isir.xml"', "")
    assert "fl_haa" not in re.sub(r"#.*", "", toml)
    (tmp_path / "robot.toml").write_text(toml)
    out = tmp_path / "gen"
    generate(str(tmp_path / "towr_isir.urdf"), str(out), spec=load_spec(str(tmp_path / "robot.toml")))
    for path in _text_files(out):
        text = open(path, errors="replace").read()
        assert "#undef INFINITY" not in text and "INFINITY 0.0" not in text, path
        assert "fl_haa*/" not in text, path
    step = (out / "towr_isir_wbc_step.c").read_text()
    assert "fl_haa_undef_INFINITY_define_INFINITY_0_0" in step     # the identifier stands in the comment
    assert re.search(r"q_lower\[16\] = \{[^}]*-INFINITY", step)   # continuous wheels: unbounded
    proc = subprocess.run(["make", "-C", str(out), "wbc", f"RUNTIME={REPO}/runtime_c",
                           "CFLAGS=-O0 -std=c99 -Wall -Wextra -pedantic -Werror"],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:]


def test_frame_named_like_a_builtin_is_checked_as_itself(tmp_path, write_urdf):
    """A link called 'centroidal' exported as a frame: its functions get another name, the built-in
    centroidal Jacobian stays J_G, and check compares each function with its own Pinocchio value."""
    text, links = random_urdf(3, n_links=5)
    text = re.sub(rf'"{links[2]}"', '"centroidal"', text)
    urdf = write_urdf(text)
    worst = check(urdf, frames=["centroidal"], samples=3, out_dir=str(tmp_path / "gen"))
    assert f"randbot_centroidal_jacobian" in worst and "randbot_centroidal_frame_jacobian" in worst
    assert all(err <= TOLERANCE for err in worst.values()), worst


def _folder(tmp_path, files):
    (tmp_path / "src").mkdir()
    for rel, text in files.items():
        (tmp_path / rel).write_text(text)
    return str(tmp_path)


@pytest.mark.parametrize("files,problem", [
    ({"src/a.h": "int r_x_position(const double *q);\n", "src/b.h": "int r_x_position(const double *q);\n"},
     "declared by both"),
    ({"r.h": "#define R_Q_a 7\n", "src/f.h": "#define R_Q_a 1\n"}, "macro R_Q_a"),
    ({"src/a.h": "int wbc_qp_solve(const double *q);\n"}, "also a function of runtime_c"),
])
def test_symbol_clash_is_an_error(tmp_path, files, problem):
    from codegen.emit import check_unique_symbols
    from codegen.errors import WbcgenError
    with pytest.raises(WbcgenError, match=problem):
        check_unique_symbols(_folder(tmp_path, files), "robot.urdf")


def test_same_macro_twice_with_one_value_is_fine(tmp_path):
    from codegen.emit import check_unique_symbols
    check_unique_symbols(_folder(tmp_path, {"r.h": "#define R_NQ 23\n", "r_wbc.h": "#define R_NQ 23\n"}), "u")
