"""`wbcgen` command lines: hostile arguments end in one line and exit 2 before any work; outputs appear
whole or not at all (an interrupted run leaves the earlier folder as it was); Ctrl-C is exit 130."""
from __future__ import annotations

import filecmp
import glob
import hashlib
import io
import os
import signal
import subprocess
import sys
import time
import tomllib
import zipfile

import numpy as np
import pytest

from codegen import cli, cli_args
from codegen.atomic import TMP_MARK, atomic_dir, atomic_file
from codegen.errors import WbcgenError

from conftest import REPO  # noqa: E402
CASES_FILE = os.path.join(REPO, "tests", "data", "hostile", "cli", "cases.toml")
with open(CASES_FILE, "rb") as _fh:
    CASES = tomllib.load(_fh)["case"]
ENV = dict(os.environ, PYTHONPATH=REPO + os.pathsep + os.environ.get("PYTHONPATH", ""))


def wbcgen(argv, cwd, **kw):
    return subprocess.run([sys.executable, "-m", "sim_harness.cli", *argv], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=120, **kw)


# ------------------------------------------------------------------------------- log.npz fixtures
def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _q(rows=3, nq=23):
    q = np.zeros((rows, nq))
    q[:, 2], q[:, 6] = 0.44, 1.0
    return q


def _pickled_q() -> bytes:
    arr = np.empty(2, dtype=object)
    arr[0], arr[1] = [1.0], "x"
    buf = io.BytesIO()
    np.savez(buf, q=arr, allow_pickle=True)
    return buf.getvalue()


FIXTURES = {
    "npz_good": lambda: _npz(q=_q(), period=np.array(0.002), scenario=np.array("towr_stand"), seed=np.array(-1)),
    "truncated_npz": lambda: _npz(q=_q(200), period=np.array(0.002))[:400],
    "npz_without_q": lambda: _npz(v=np.zeros((3, 22)), period=np.array(0.002)),
    "npz_q_1d": lambda: _npz(q=np.zeros(23), period=np.array(0.002)),
    "npz_q_nan": lambda: _npz(q=_q() * np.nan, period=np.array(0.002)),
    "npz_q_wrong_nq": lambda: _npz(q=_q(nq=29), period=np.array(0.002)),
    "npz_period_negative": lambda: _npz(q=_q(), period=np.array(-1.0)),
    "npz_pickled": _pickled_q,
}


def _write_files(root, files: dict) -> None:
    for rel, content in files.items():
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        data = FIXTURES[content[1:]]() if content.startswith("@") else content.encode()
        with open(path, "wb") as fh:
            fh.write(data)


def test_corpus_is_well_formed():
    names = [c["name"] for c in CASES]
    assert len(names) == len(set(names)) and len(names) >= 60
    for c in CASES:
        assert set(c) <= {"name", "argv", "exit", "stderr", "files"}, c
        assert isinstance(c["argv"], list) and c["exit"] in (0, 1, 2, 130) and c["stderr"], c
        for v in c.get("files", {}).values():
            assert not v.startswith("@") or v[1:] in FIXTURES, c
    with zipfile.ZipFile(io.BytesIO(FIXTURES["npz_good"]())) as z:   # the fixtures are what they say
        assert "q.npy" in z.namelist()
    with pytest.raises(zipfile.BadZipFile):
        zipfile.ZipFile(io.BytesIO(FIXTURES["truncated_npz"]()))


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_hostile_command_line(case, tmp_path):
    work = tmp_path / "cwd"
    work.mkdir()
    _write_files(work, case.get("files", {}))
    before = sorted(os.path.relpath(p, work) for p in glob.glob(str(work / "**"), recursive=True))
    argv = [a.replace("{repo}", REPO) for a in case["argv"]]
    t0 = time.perf_counter()
    proc = wbcgen(argv, cwd=work)
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    assert proc.returncode == case["exit"], (proc.returncode, proc.stderr)
    assert case["stderr"] in proc.stderr, proc.stderr
    if case["exit"] == 2:
        lines = proc.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("wbcgen: "), proc.stderr
        assert proc.stdout == "", proc.stdout              # nothing ran
        after = sorted(os.path.relpath(p, work) for p in glob.glob(str(work / "**"), recursive=True))
        assert [p for p in after if p not in before and not os.path.isdir(work / p)] == [], after
        assert not glob.glob(str(work / "**" / f"*{TMP_MARK}*"), recursive=True)
    assert time.perf_counter() - t0 < 60


# --------------------------------------------------------------------------------------- help
def test_help_lists_the_exit_codes(tmp_path):
    proc = wbcgen(["--help"], cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    for code in ("0 ", "1 ", "2 ", "130 "):
        assert f"\n  {code}" in proc.stdout, proc.stdout
    assert cli.EXIT_CODES.strip() in proc.stdout and cli.EXIT_CODES in cli.__doc__
    sim = wbcgen(["sim", "--help"], cwd=tmp_path)
    assert sim.returncode == 0 and "--seconds" in sim.stdout and "towr_stand" in sim.stdout


# ------------------------------------------------------------------------------- the type helpers
def test_number_helpers_reject_what_they_should():
    import argparse
    pf = cli_args.positive_float(10.0)
    assert pf("2.5") == 2.5 and pf(" 10 ") == 10.0
    for bad in ("0", "-1", "nan", "inf", "-inf", "1e400", "10.0001", "", "1,5"):
        with pytest.raises(argparse.ArgumentTypeError):
            pf(bad)
    ni = cli_args.int_in(1, 5)
    assert ni("1") == 1 and ni("5") == 5
    for bad in ("0", "6", "2.0", "1e1", "0x3", "9" * 5000, "three"):
        with pytest.raises(argparse.ArgumentTypeError):
            ni(bad)


def test_push_option_parses_force_time_and_direction():
    import argparse
    t0, dur, f = cli_args.push("400, 9, 3, 90")
    assert (t0, dur) == (9.0, 3.0) and np.allclose(f, [0.0, 400.0, 0.0], atol=1e-12)
    assert np.allclose(cli_args.push("10,0,0.5,-135")[2], [-10 / np.sqrt(2), -10 / np.sqrt(2), 0.0])
    for bad in ("400,9,3", "400,9,3,90,1", "-1,9,3,90", "400,-1,3,90", "400,9,0,90", "400,9,3,inf", "a,9,3,90",
                "1e6,9,3,90"):
        with pytest.raises(argparse.ArgumentTypeError):
            cli_args.push(bad)


def test_output_folder_checks(tmp_path):
    import argparse
    owned = ("log.npz", "*.png")
    ok = tmp_path / "run"
    ok.mkdir()
    (ok / "log.npz").write_text("old")
    (ok / "a.png").write_text("old")
    assert cli_args.check_out_dir(str(ok), owned, "test") == str(ok)
    assert cli_args.check_out_dir(str(tmp_path / "new" / "deeper"), owned, "test")
    assert (tmp_path / "new").is_dir() and not (tmp_path / "new" / "deeper").exists()  # parent made, no more
    (ok / "notes.txt").write_text("mine")
    with pytest.raises(argparse.ArgumentTypeError, match="notes.txt"):
        cli_args.check_out_dir(str(ok), owned, "test")
    if os.geteuid() != 0:                      # root writes anywhere; the probe is only meaningful otherwise
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(argparse.ArgumentTypeError, match="cannot write"):
                cli_args.check_out_dir(str(ro / "x"), owned, "test")
        finally:
            ro.chmod(0o700)
    assert not glob.glob(str(tmp_path / "**" / ".wbcgen-probe-*"), recursive=True)


# ----------------------------------------------------------------------------------- atomic_dir
def _tree(root):
    out = {}
    for d, _, names in os.walk(root):
        for n in names:
            p = os.path.join(d, n)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = hashlib.sha256(fh.read()).hexdigest()
    return out


def test_atomic_dir_replaces_on_success_and_keeps_on_failure(tmp_path):
    target = tmp_path / "out"
    with atomic_dir(str(target)) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and not target.exists()
        open(os.path.join(tmp, "a.txt"), "w").write("first")
        os.mkdir(os.path.join(tmp, "build"))
        open(os.path.join(tmp, "build", "lib.so"), "w").write("lib")
    first = _tree(target)
    assert first == _tree(target) and set(first) == {"a.txt", "build/lib.so"}
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o777 & ~umask          # not mkdtemp's 0700
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)):
            with atomic_dir(str(target)) as tmp:
                open(os.path.join(tmp, "a.txt"), "w").write("half")
                raise exc
        assert _tree(target) == first
    with atomic_dir(str(target), keep=("build",)) as tmp:      # build/ carried over, a.txt replaced, b.txt new
        open(os.path.join(tmp, "b.txt"), "w").write("second")
    assert set(_tree(target)) == {"b.txt", "build/lib.so"}
    assert (target / "build" / "lib.so").read_text() == "lib"
    with atomic_dir(str(target), keep=("build",)) as tmp:      # the new run's own build/ wins
        os.mkdir(os.path.join(tmp, "build"))
        open(os.path.join(tmp, "build", "lib.so"), "w").write("new lib")
    assert (target / "build" / "lib.so").read_text() == "new lib"
    assert os.listdir(tmp_path) == ["out"]                     # no temporary folder left behind
    with pytest.raises(WbcgenError, match="not a folder"):
        with atomic_dir(str(tmp_path / "out" / "build" / "lib.so")):
            pass


def test_atomic_file(tmp_path):
    target = tmp_path / "v.mp4"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_file(str(target)) as tmp:
            assert tmp.endswith(".mp4") and os.path.dirname(tmp) == str(tmp_path)
            open(tmp, "w").write("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old"
    with atomic_file(str(target)) as tmp:
        open(tmp, "w").write("new")
    assert target.read_text() == "new" and os.listdir(tmp_path) == ["v.mp4"]


# ---------------------------------------------------------------------------------- generate
def test_regenerate_replaces_the_folder_and_keeps_build(tmp_path, capsys):
    from urdf_factory import random_urdf
    text, _ = random_urdf(3, n_links=3)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    g, fresh = tmp_path / "g", tmp_path / "fresh"
    assert cli.main(["generate", str(urdf), "--out", str(fresh)]) == 0
    assert cli.main(["generate", str(urdf), "--out", str(g)]) == 0
    (g / "build").mkdir()
    (g / "build" / "marker.o").write_text("from an earlier build")
    (g / "old_wbc_step.c").write_text("a file an earlier generation wrote")
    assert cli.main(["generate", str(urdf), "--out", str(g), "--frames", "no_such_frame"]) == 2   # fails: no change
    assert (g / "old_wbc_step.c").exists() and (g / "build" / "marker.o").exists()
    assert cli.main(["generate", str(urdf), "--out", str(g)]) == 0
    assert (g / "build" / "marker.o").read_text() == "from an earlier build"
    assert not (g / "old_wbc_step.c").exists()
    cmp = filecmp.dircmp(fresh, g, ignore=["build"])
    assert not cmp.left_only and not cmp.right_only and not cmp.diff_files, (cmp.left_only, cmp.right_only)
    assert _tree(fresh) == {k: v for k, v in _tree(g).items() if not k.startswith("build/")}
    assert sorted(os.listdir(tmp_path)) == ["fresh", "g", "r.urdf"]


# ------------------------------------------------------------------------------------ Ctrl-C
def _wait_for(pred, timeout, proc):
    t0 = time.time()
    while not pred():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout, "timed out"
        time.sleep(0.05)


def _sigint_as_at_a_terminal():
    """A child of a background job (CI, nohup) inherits SIGINT ignored; a user's Ctrl-C is not."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_sim_leaves_the_earlier_run_untouched(tmp_path):
    d = tmp_path / "D"
    first = wbcgen(["sim", "towr_stand", "--seconds", "0.05", "--no-plots", "--controller", "pd", "--out", "D"],
                   cwd=tmp_path)
    assert first.returncode in (0, 1), first.stderr
    before = _tree(d)
    assert {"log.npz", "metrics.json"} <= set(before)
    stamps = {f: os.stat(d / f).st_mtime_ns for f in before}
    proc = subprocess.Popen([sys.executable, "-m", "sim_harness.cli", "sim", "towr_stand", "--seconds", "60",
                             "--no-plots", "--controller", "pd", "--out", "D"], cwd=tmp_path, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_sigint_as_at_a_terminal)
    try:
        _wait_for(lambda: glob.glob(str(tmp_path / f".D{TMP_MARK}*")), 60, proc)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (out, err)
    assert err.strip() == "wbcgen: interrupted" and "Traceback" not in out + err
    assert _tree(d) == before and {f: os.stat(d / f).st_mtime_ns for f in before} == stamps
    assert sorted(os.listdir(tmp_path)) == ["D"]


def _group(pgid: int) -> list[int]:
    pids = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            with open(stat) as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.split("/")[2]))
    return pids


def test_interrupted_sweep_stops_its_workers(tmp_path):
    """Ctrl-C at a terminal reaches the whole process group: the parent and every worker."""
    proc = subprocess.Popen([sys.executable, "-m", "sim_harness.cli", "sweep", "towr_stand", "--seeds", "2", "--jobs",
                             "2", "--seconds", "60", "--controller", "pd", "--out", "S"], cwd=tmp_path, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_sigint_as_at_a_terminal)
    try:
        _wait_for(lambda: glob.glob(str(tmp_path / f".S{TMP_MARK}*")) and len(_group(proc.pid)) >= 3, 120, proc)
        time.sleep(2.0)                              # the two workers are starting their seeds
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (out, err)
    assert "Traceback" not in out + err and err.strip().splitlines() == ["wbcgen: interrupted"], err
    t0 = time.time()
    while _group(proc.pid) and time.time() - t0 < 5:
        time.sleep(0.1)
    assert _group(proc.pid) == []                  # no worker left running
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------------- generator vs harness
HARNESS_ONLY = ("mujoco", "matplotlib", "clarabel")
# runs `wbcgen ARGV` with the harness's third-party modules unimportable (as without the sim extra)
WITHOUT_SIM = ("import sys\n"
               f"for m in {HARNESS_ONLY!r}: sys.modules[m] = None\n"
               "from sim_harness.cli import main\n"
               "sys.argv[0] = 'wbcgen'\n"
               "sys.exit(main(sys.argv[1:]))\n")


def test_codegen_never_imports_the_harness(tmp_path):
    code = ("import importlib, pkgutil, sys, codegen\n"
            "for m in pkgutil.walk_packages(codegen.__path__, 'codegen.'):\n"
            "    importlib.import_module(m.name)\n"
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('sim_harness', 'mujoco', 'matplotlib', 'clarabel'))))\n"
            "print(len([m for m in sys.modules if m.startswith('codegen.')]))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    harness, n = proc.stdout.splitlines()
    assert harness == "" and int(n) >= 15, proc.stdout


def test_generator_commands_need_no_mujoco_or_matplotlib(tmp_path):
    from urdf_factory import random_urdf
    text, _ = random_urdf(3, n_links=3)
    (tmp_path / "r.urdf").write_text(text)

    def run(*argv):
        return subprocess.run([sys.executable, "-c", WITHOUT_SIM, *argv], cwd=tmp_path, env=ENV,
                              capture_output=True, text=True, timeout=300)
    gen = run("generate", "r.urdf", "--out", "g")
    assert gen.returncode == 0 and "Traceback" not in gen.stderr, gen.stderr
    built = run("build", "g")
    assert built.returncode == 0, built.stderr
    assert glob.glob(str(tmp_path / "g" / "build" / "lib*.so")), built.stderr
    checked = run("check", "r.urdf", "--samples", "2")
    assert checked.returncode == 0 and "0 failed" in checked.stdout, checked.stdout + checked.stderr
    for argv in (["sim", "towr_stand", "--out", "d"], ["demo", "--out", "o"]):     # one line, not a traceback
        proc = run(*argv)
        assert proc.returncode == 2 and proc.stdout == "", proc.stderr
        assert proc.stderr.splitlines() == [f"wbcgen: {argv[0]}: mujoco: not installed: pip install 'wbcgen[sim]'"]
    assert run("--help").returncode == 0


def test_generator_cli_alone_has_only_its_commands(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "codegen.cli", "sim", "towr_stand"], cwd=tmp_path, env=ENV,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("wbcgen: command line: COMMAND: unknown value 'sim'; one of: generate, build, "
                                   "check, init (see wbcgen --help)")


def test_help_lists_every_command_on_one_line(tmp_path):
    from sim_harness import cli as wbcgen_cli
    commands = wbcgen_cli.parser()._subparsers._group_actions[0].choices
    assert list(commands) == ["generate", "build", "check", "init", "demo", "sim", "sweep", "campaign", "soak", "video", "bench"]
    out = wbcgen(["--help"], cwd=tmp_path).stdout
    listing = out[out.index("  COMMAND\n") + len("  COMMAND\n"):out.index("\noptions:")].splitlines()
    assert [line.split()[0] for line in listing if line.strip()] == list(commands), out
    assert all(line.startswith("    ") and len(line.split(None, 1)) == 2 for line in listing if line.strip()), out
    bench = wbcgen(["bench", "--help"], cwd=tmp_path)
    assert bench.returncode == 0 and "dynamics,qp,tick" in bench.stdout


def test_the_wheel_ships_every_runtime_file():
    """A non-editable install builds from codegen/runtime (pyproject's package-data): every file of
    runtime_c/include and runtime_c/src must match its globs."""
    import fnmatch
    from codegen.build import runtime_dir
    with open(os.path.join(REPO, "pyproject.toml"), "rb") as fh:
        setup = tomllib.load(fh)["tool"]["setuptools"]
    assert setup["package-dir"]["codegen.runtime"] == "runtime_c"
    assert os.path.samefile(runtime_dir(), os.path.join(REPO, "runtime_c"))
    for sub in ("include", "src"):
        globs = setup["package-data"][f"codegen.runtime.{sub}"]
        files = os.listdir(os.path.join(REPO, "runtime_c", sub))
        assert files and all(any(fnmatch.fnmatch(f, g) for g in globs) for f in files), (sub, files, globs)
