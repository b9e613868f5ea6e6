"""Hostile and careless URDFs: each file of tests/data/hostile/urdf/ must be refused with one line
``<file>: <element>: <problem>`` (expected.toml says which), and the CLI must exit 2 with that line."""
import glob
import os
import subprocess
import sys
import tomllib

import pytest

from codegen.errors import WbcgenError
from codegen.model import MAX_FILE_BYTES, load_urdf
from conftest import REPO

CORPUS = os.path.join(REPO, "tests", "data", "hostile", "urdf")
with open(os.path.join(CORPUS, "expected.toml"), "rb") as _f:
    EXPECTED = tomllib.load(_f)
FILES = sorted(os.path.basename(p) for p in glob.glob(os.path.join(CORPUS, "*")) if not p.endswith(".toml"))


def test_every_case_has_an_expectation_and_every_expectation_a_case():
    assert set(FILES) == set(EXPECTED)
    assert len(FILES) >= 40


@pytest.mark.parametrize("case", FILES)
def test_hostile_urdf_is_one_clear_error(case):
    path = os.path.join(CORPUS, case)
    with pytest.raises(WbcgenError) as exc:
        load_urdf(path)
    msg = str(exc.value)
    want = EXPECTED[case]
    assert "\n" not in msg and "\r" not in msg
    assert msg.startswith(f"{path}: ")
    assert want["element"] in exc.value.element, msg
    assert want["problem"] in exc.value.problem, msg


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "codegen.cli", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


@pytest.mark.parametrize("case", ["utf16.urdf", "huge_masses_merged.urdf", "mimic.urdf", "no_inertial.urdf",
                                  "doctype_external_entity.urdf"])
def test_cli_generate_exits_2_with_one_line(tmp_path, case):
    path = os.path.join(CORPUS, case)
    out = tmp_path / "out"
    proc = _cli("generate", path, "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wbcgen: {path}: "), proc.stderr
    assert EXPECTED[case]["problem"] in lines[0]
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not list(out.glob("*.c"))


@pytest.mark.parametrize("case", ["utf16.urdf", "parent_is_child.urdf"])
def test_cli_check_refuses_before_pinocchio_reads_it(case):
    # Pinocchio cannot read the UTF-16 file and segfaults on a joint whose parent is its child
    path = os.path.join(CORPUS, case)
    proc = _cli("check", path, "--samples", "1")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wbcgen: {path}: ") and "Traceback" not in proc.stderr


def test_oversized_file_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "big.urdf"
    with open(path, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)     # sparse: nothing is written, nothing must be read
    with pytest.raises(WbcgenError) as exc:
        load_urdf(path)
    assert exc.value.element == "file" and "larger than" in exc.value.problem


def test_mimic_with_its_coupling_declared_is_accepted(write_urdf):
    from codegen.spec import Coupling
    path = os.path.join(CORPUS, "mimic.urdf")
    declared = Coupling("j2", "j1", -2.0)
    model = load_urdf(path, couplings=[declared])
    assert [b.name for b in model.joints] == ["j1", "j2"]
    assert load_urdf(path, couplings=[{"joint": "j2", "master": "j1", "ratio": -2.0}]).nv == model.nv
    for wrong in (Coupling("j2", "j1", 2.0), Coupling("j1", "j2", -2.0)):
        with pytest.raises(WbcgenError, match="ratio = -2.0"):
            load_urdf(path, couplings=[wrong])


def test_unreadable_and_irregular_files(tmp_path):
    for path, problem in (("/proc/self/mem", "cannot be read"), ("/dev/null", "not a regular file"),
                          (str(tmp_path), "not a regular file"), (str(tmp_path / "none.urdf"), "no such file")):
        with pytest.raises(WbcgenError) as exc:
            load_urdf(path)
        assert exc.value.element == "file" and problem in exc.value.problem


def test_too_many_links_is_refused_before_the_tree_is_built(write_urdf):
    from codegen.model import MAX_LINKS
    text = '<robot name="r">' + "".join(f'<link name="l{k}"/>' for k in range(MAX_LINKS + 1)) + "</robot>"
    with pytest.raises(WbcgenError, match=f"{MAX_LINKS + 1} links: more than {MAX_LINKS}"):
        load_urdf(write_urdf(text))
