"""The one ABI description (codegen/abi.py) against what the C compiler makes of wbc_abi.h: every
struct's sizeof and every field's offset and size equal the ctypes mirrors', every constant and enum
value equal the description's; the files generated from it are current; and the comparison catches a
field added on one side only."""
from __future__ import annotations

import ctypes as ct
import dataclasses
import os
import shutil
import subprocess

import pytest

from codegen import abi

from conftest import REPO as ROOT  # noqa: E402
INCLUDE = os.path.join(ROOT, "runtime_c", "include")


def compiled_layout(tmp_path, include_dir=INCLUDE, flags=()) -> dict:
    """{(struct, field): (offset, size)}, {(struct, '-'): (0, sizeof)}, constants and enums, as the C
    compiler lays them out (runtime_c/tests/abi_layout.c built against include_dir, with ``flags``)."""
    exe = os.path.join(tmp_path, "abi_layout")
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", *flags, "-I", include_dir,
                    os.path.join(ROOT, abi.LAYOUT_PATH), "-o", exe], check=True, capture_output=True)
    out = subprocess.run([exe], check=True, capture_output=True, text=True).stdout
    layout = {}
    for line in out.splitlines():
        parts = line.split()
        if parts[0] in ("constant", "enum"):
            layout[(parts[0], parts[1])] = int(parts[2])
        else:
            layout[(parts[0], parts[1])] = (int(parts[2]), int(parts[3]))
    return layout


def mirror_layout(structs=abi.STRUCTS, real=ct.c_double) -> dict:
    layout = {}
    for s in structs:
        cls = abi.ctypes_struct(s.name, structs, real=real)
        for f in s.fields:
            desc = getattr(cls, f.name)
            layout[(s.name, f.name)] = (desc.offset, desc.size)
        layout[(s.name, "-")] = (0, ct.sizeof(cls))
    for name, value in abi.constant_values().items():
        layout[("constant", name)] = value
    for e in abi.ENUMS:
        for m in e.members:
            layout[("enum", m.name)] = m.value
    return layout


def differences(c_layout: dict, py_layout: dict) -> list[str]:
    keys = sorted(set(c_layout) | set(py_layout))
    return [f"{k}: C {c_layout.get(k)} ctypes {py_layout.get(k)}" for k in keys if c_layout.get(k) != py_layout.get(k)]


def test_generated_files_are_current():
    for rel, text in abi.rendered_files().items():
        with open(os.path.join(ROOT, rel)) as fh:
            assert fh.read() == text, f"{rel} is stale: run python -m codegen.abi --write"


def test_c_layout_equals_ctypes_mirrors(tmp_path):
    diff = differences(compiled_layout(str(tmp_path)), mirror_layout())
    assert not diff, "\n".join(diff)
    # every struct of the description is in the program (a struct left out would compare nothing)
    assert {s.name for s in abi.STRUCTS} <= {k[0] for k in compiled_layout(str(tmp_path))}


def test_float_c_layout_equals_float_ctypes_mirrors(tmp_path):
    """A -DWBC_REAL=float build lays the structs out as the c_float mirrors (sim_harness.wbc_library)."""
    c_float = compiled_layout(str(tmp_path), flags=["-DWBC_REAL=float"])
    diff = differences(c_float, mirror_layout(real=ct.c_float))
    assert not diff, "\n".join(diff)
    assert c_float != compiled_layout(str(tmp_path))


def test_a_field_added_to_the_description_only_is_caught(tmp_path):
    extra = abi.Field("extra_kp", abi.CD, "test", "3", True)
    config = dataclasses.replace(abi.CONFIG, fields=abi.CONFIG.fields[:30] + (extra,) + abi.CONFIG.fields[30:])
    structs = tuple(config if s.name == "wbc_config" else s for s in abi.STRUCTS)
    diff = differences(compiled_layout(str(tmp_path)), mirror_layout(structs))
    assert any("wbc_config" in d and "'-'" in d for d in diff), diff     # sizeof differs
    assert any("extra_kp" in d for d in diff), diff


def test_a_field_added_to_the_c_header_only_is_caught(tmp_path):
    inc = tmp_path / "include"
    shutil.copytree(INCLUDE, inc)
    header = inc / "wbc_abi.h"
    text = header.read_text()
    anchor = "    wbc_real period;"
    assert anchor in text
    header.write_text(text.replace(anchor, "    wbc_real extra_gain;\n" + anchor, 1))
    diff = differences(compiled_layout(str(tmp_path), str(inc)), mirror_layout())
    assert any("wbc_config" in d and "'-'" in d for d in diff), diff
    assert any("'period'" in d for d in diff), diff                      # the fields after it moved


def test_gains_of_the_spec_are_the_config_gains():
    from codegen import spec
    assert spec.GAIN_SIZES == {f.name: (abi.evaluate(f.count) if f.count else 1)
                               for f in abi.CONFIG.fields if f.gain}
    assert list(spec.GAIN_SIZES)[:3] == ["com_kp", "com_kd", "angmom_kd"]


@pytest.mark.parametrize("expr, value", [("3", 3), ("3 * WBC_MAX_CONTACTS", 48), ("WBC_MAX_TASKS + 1", 17),
                                         ("(WBC_MAX_NV + 6)", 70)])
def test_evaluate(expr, value):
    assert abi.evaluate(expr) == value


def test_evaluate_refuses_other_text():
    with pytest.raises(ValueError):
        abi.evaluate("__import__('os')")


def test_rpy_rotation_is_pinocchios():
    """The loader's rotation of a base_rpy reference (codegen.spatial.rpy_rotation) is Pinocchio's
    rpyToMatrix, the oracle's, bit for bit on yaw-only rotations (the scenarios' references)."""
    import numpy as np
    import pinocchio as pin
    from codegen.spatial import rpy_rotation
    rng = np.random.default_rng(0)
    for _ in range(200):
        rpy = rng.uniform(-3.2, 3.2, 3)
        assert np.max(np.abs(rpy_rotation(rpy) - pin.rpy.rpyToMatrix(*rpy))) <= 4e-16
        yaw = np.r_[0.0, 0.0, rpy[2]]
        assert np.array_equal(rpy_rotation(yaw), pin.rpy.rpyToMatrix(*yaw))


def test_the_c_path_loads_without_the_oracle():
    """sim_harness.wbc_library (the generated C through ctypes) imports neither Pinocchio nor the oracle."""
    import subprocess
    import sys
    code = ("import sys; import sim_harness.wbc_library as w; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('pinocchio', 'mujoco') or m == 'sim_harness.oracle']; "
            "m = w.StepManifest.load(w.generated_folder('towr_isir')); "
            "print(bad, m.na, len(m.wheel_v), m.period)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert out.split("]")[0] == "[", out
    assert out.split("]")[1].split() == ["16", "4", "0.002"], out
