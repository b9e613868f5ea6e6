"""The layout of the hand-written runtime (runtime_c/src): no function longer than MAX_LINES lines,
and the private headers reachable from every file of src/ (the generated Makefiles compile
$(RUNTIME)/src/*.c with -I$(RUNTIME)/include only)."""
import pathlib
import re

import pytest

SRC = pathlib.Path(__file__).resolve().parents[2] / "runtime_c" / "src"
MAX_LINES = 120

_HEAD = re.compile(r"^[A-Za-z_][^;{}]*\(")  # a definition starts at column 0 with a name and '('


def function_lengths(text):
    """[(name, first line, lines)] of the functions of a C file: a definition starts at column 0, its
    body opens with a '{' at column 0 (or at the end of the head) and ends at the matching '}' of
    column 0; lines counted from the head to the closing brace. Braces in comments, strings and
    character literals are ignored."""
    code = _strip(text).split("\n")
    out, i = [], 0
    while i < len(code):
        line = code[i]
        if _HEAD.match(line) and not line.startswith(("#", "typedef", "struct", "enum", "union")):
            name = re.findall(r"(\w+)\s*\(", line)[0]
            j = i
            while j < len(code) and "{" not in code[j] and ";" not in code[j]:
                if j > i and (not code[j].strip() or code[j].startswith("#")):
                    break  # a macro use or a declaration list, not a definition
                j += 1
            if j < len(code) and "{" in code[j]:
                depth, k = 0, j
                while k < len(code):
                    depth += code[k].count("{") - code[k].count("}")
                    if depth == 0:
                        break
                    k += 1
                out.append((name, i + 1, k - i + 1))
                i = k + 1
                continue
        i += 1
    return out


def _strip(text):
    """text with comments, strings and char literals blanked (line structure kept)."""
    def blank(m):
        return re.sub(r"[^\n]", " ", m.group(0))
    return re.sub(r'/\*.*?\*/|//[^\n]*|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'', blank, text, flags=re.S)


def test_scanner_finds_a_long_function():
    body = "\n".join(f"    x += {i};" for i in range(MAX_LINES))
    text = ("/* a { brace in a comment */\nstatic int short_one(int a)\n{\n    return a; /* } */\n}\n\n"
            f"int long_one(int x,\n             int y)\n{{\n    if (y) {{\n{body}\n    }}\n    return x;\n}}\n")
    found = {name: n for name, _, n in function_lengths(text)}
    assert found["short_one"] == 4
    assert found["long_one"] == MAX_LINES + 7
    assert found["long_one"] > MAX_LINES


@pytest.mark.parametrize("path", sorted(SRC.glob("*.c")), ids=lambda p: p.name)
def test_no_function_longer_than_max_lines(path):
    long = [(name, line, n) for name, line, n in function_lengths(path.read_text()) if n > MAX_LINES]
    assert not long, f"{path.name}: functions over {MAX_LINES} lines (name, line, lines): {long}"


def test_private_headers_are_included_from_src():
    private = {p.name for p in SRC.glob("*.h")}
    for path in SRC.glob("*.c"):
        for inc in re.findall(r'#include\s*[<"]([^>"]+)[>"]', path.read_text()):
            if inc in private:
                assert f'#include "{inc}"' in path.read_text(), (path.name, inc)


def test_a_level_with_more_task_rows_than_nv_fits_its_work():
    """The per-level QP scratch holds every task row of a level: P-WQP on towr_isir_arm with four frame
    tasks (34 task rows, nv = 28) solves, and agrees with P-HWQP with every task on one level."""
    import numpy as np

    from sim_harness import oracle as R
    from sim_harness.ctick import PD, PI, CTick, load_library
    from test_oracle import reference, state

    lib = load_library()
    cm = R.load_control_model("towr_isir_arm")
    keep = []

    def widen(c):
        arrays = (np.array([0, 1, 2, 2, 2, 2], dtype=np.int32), np.array([1, 1, 1, 1, 1, 1], dtype=np.int32),
                  np.array([1.0, 1.0, 1.0, 0.5, 0.25, 0.125]), np.array([-1, -1, 0, 0, 0, 0], dtype=np.int32))
        keep.extend(arrays)
        c.cfg.ntask = 6
        c.cfg.task_type, c.cfg.task_level = arrays[0].ctypes.data_as(PI), arrays[1].ctypes.data_as(PI)
        c.cfg.task_weight, c.cfg.task_frame = arrays[2].ctypes.data_as(PD), arrays[3].ctypes.data_as(PI)
        c.work = np.zeros(lib.wbc_tick_work_size(c.cfg) // 8 + 1)
        return c

    pw, hw = widen(CTick(cm, "pwqp", lib=lib)), widen(CTick(cm, "phwqp", lib=lib))
    assert 6 + 4 + 4 * 6 > cm.n
    for seed in range(3):
        q, v = state(cm, seed, speed=0.02, noise=0.01)
        meas = R.measure(cm, q, v)
        ref = reference(meas, seed)
        a, b = pw.compute_from_measurements(meas, q, v, ref), hw.compute_from_measurements(meas, q, v, ref)
        assert a["status"] == 0 and b["status"] == 0, (a["message"], b["message"])
        assert np.max(np.abs(a["tau"] - b["tau"])) < 1e-8 * np.max(np.abs(b["tau"]))
