"""codegen.emit / codegen.build: the generated C compiles clean everywhere, uses no heap or stdio,
is byte-identical when regenerated, and cannot be injected into by hostile URDF names."""
import filecmp
import json
import os
import re
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from codegen.build import build
from codegen.emit import generate
from codegen.names import c_identifier
from urdf_factory import random_urdf

STRICT = "-std=c99 -Wall -Wextra -Werror -pedantic"
HOSTILE = ['evil"link', "a*/ int x; /*", "new\nline", "ünïcødé_λ", "#include <stdlib.h>", "1st", "int"]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    text, links = random_urdf(7, 8, name="cg")
    urdf = d / "cg.urdf"
    urdf.write_text(text)
    out = d / "out"
    manifest = generate(str(urdf), str(out), frames=[links[3], links[5]])
    return str(urdf), str(out), manifest, links


def sources(out):
    return sorted(os.path.join(out, "src", f) for f in os.listdir(os.path.join(out, "src")) if f.endswith(".c"))


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_compiles_clean_strict(generated, tmp_path, cc):
    _, out, _, _ = generated
    for src in sources(out):
        subprocess.run([cc, *STRICT.split(), "-O1", "-c", src, "-o", str(tmp_path / "x.o")], check=True)


@pytest.mark.parametrize("cc,flags", [
    ("arm-none-eabi-gcc", "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard"),
    ("aarch64-linux-gnu-gcc", ""),
    ("gcc", "-Dcasadi_real=float"),
])
@pytest.mark.slow
def test_cross_and_float_builds(generated, tmp_path, cc, flags):
    _, out, _, _ = generated
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed (make test installs it)")
    for src in sources(out):
        subprocess.run([cc, *STRICT.split(), *flags.split(), "-O2", "-c", src, "-o", str(tmp_path / "x.o")],
                       check=True)


def test_library_references_no_heap_or_stdio(generated):
    _, out, manifest, _ = generated
    build(out, cflags="-O2 " + STRICT)
    nm = subprocess.run(["nm", "-u", os.path.join(out, "build", f"lib{manifest['name']}.a")],
                        capture_output=True, text=True, check=True).stdout
    undefined = {line.split()[-1] for line in nm.splitlines() if line.strip() and not line.endswith(":")}
    assert undefined <= {"sin", "cos", "sincos", "sqrt", "fabs", "_GLOBAL_OFFSET_TABLE_"}, undefined
    for bad in ("malloc", "calloc", "realloc", "free", "printf", "fprintf", "puts"):
        assert bad not in undefined


def test_casadi_external_loads_every_function(generated):
    _, out, manifest, _ = generated
    build(out)
    lib = os.path.join(out, "build", f"lib{manifest['name']}.so")
    for fn in manifest["functions"]:
        f = ca.external(fn, lib)
        sig = manifest["signatures"][fn]
        assert [f.size1_in(i) for i in range(f.n_in())] == [r for _, r, _ in sig["inputs"]]
        assert [(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())] == [(r, c) for _, r, c in sig["outputs"]]


def test_manifest_fields(generated):
    _, out, manifest, links = generated
    on_disk = json.load(open(os.path.join(out, "manifest.json")))
    assert on_disk == json.loads(json.dumps(manifest))
    assert on_disk["nv"] == on_disk["nq"] - 1 == 6 + len(on_disk["joints"])
    assert set(on_disk["frames"]) == {links[3], links[5]}
    for fn in ("mass_matrix", "nonlinear_effects", "gravity", "inverse_dynamics", "com", "centroidal_map",
               "centroidal_bias"):
        assert f"cg_{fn}" in on_disk["functions"]
    for ident in on_disk["frames"].values():
        for kind in ("position", "rotation", "jacobian", "jdot_v"):
            assert f"cg_{ident}_{kind}" in on_disk["functions"]


def test_regeneration_is_byte_identical(generated, tmp_path):
    urdf, out, manifest, links = generated
    again = tmp_path / "again"
    generate(urdf, str(again), frames=[links[3], links[5]])
    cmp = filecmp.dircmp(out, str(again), ignore=["build"])
    assert not cmp.diff_files and not cmp.left_only and not cmp.right_only
    for sub in cmp.subdirs.values():
        assert not sub.diff_files and not sub.left_only and not sub.right_only
        _, mismatch, errors = filecmp.cmpfiles(sub.left, sub.right, sub.common_files, shallow=False)
        assert not mismatch and not errors
    _, mismatch, errors = filecmp.cmpfiles(out, str(again), cmp.common_files, shallow=False)
    assert not mismatch and not errors


def test_hostile_names_cannot_inject(write_urdf, tmp_path):
    inertial = '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'
    from xml.sax.saxutils import quoteattr
    parts = [f'<robot name={quoteattr("r*/ bad")}><link name="base">{inertial}</link>']
    for k, name in enumerate(HOSTILE):
        parts.append(f"<link name={quoteattr(name)}>{inertial}</link>")
        parts.append(f'<joint name={quoteattr(name + "_j")} type="revolute"><parent link="base"/>'
                     f'<child link={quoteattr(name)}/><origin xyz="0 {k * 0.1} 0"/><axis xyz="0 0 1"/>'
                     '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>')
    parts.append("</robot>")
    urdf = write_urdf("".join(parts))
    out = tmp_path / "out"
    manifest = generate(urdf, str(out), frames=HOSTILE)
    build(str(out), cflags="-O1 " + STRICT)
    idents = list(manifest["frames"].values())
    assert len(set(idents)) == len(HOSTILE)
    for ident in idents + [manifest["name"]] + manifest["joint_ids"]:
        assert ident == c_identifier(ident) and ident.isascii() and ident.replace("_", "a").isalnum()
    for path in sources(str(out)) + [str(out / f"{manifest['name']}.h")]:
        code = open(path, encoding="utf-8").read()
        assert code.isascii()
        assert "<stdlib" not in code
        for name in HOSTILE:
            if re.search(r"[^A-Za-z0-9_]", name):  # quotes, comment ends, newlines, non-ASCII, #include
                assert name not in code


def test_identifier_sanitizer():
    assert c_identifier("fl wheel/link") == "fl_wheel_link"
    assert c_identifier("9lives") == "x9lives"
    assert c_identifier("while") == "while_x"
    assert c_identifier("*/") == "x"
    assert len(c_identifier("a" * 200)) <= 48
