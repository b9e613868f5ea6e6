"""Argument checking shared by every ``wbcgen`` subcommand: bad input is caught while parsing, before any
work, and reported as one line ``wbcgen: <command>: <argument>: <problem>`` with exit code 2.

The ``type=`` helpers raise ``argparse.ArgumentTypeError``; :class:`Parser` turns argparse's own errors
(and theirs) into a :class:`UsageError`, which the commands print like any other ``WbcgenError``.
"""
from __future__ import annotations

import argparse
import difflib
import fnmatch
import functools
import math
import os
import re
import sys
import tempfile

from .errors import WbcgenError

SEED_MAX = 2**31 - 1           # seeds go through numpy RNGs and int64 logs
MAX_SIM_SECONDS = 600.0        # the per-tick log of a longer run does not fit in memory comfortably


class UsageError(WbcgenError):
    """A bad command line (exit 2, like any bad input)."""


class Parser(argparse.ArgumentParser):
    """argparse without the multi-line usage dump: one ``wbcgen: ...`` line, raised as UsageError."""

    def error(self, message):  # noqa: D401 - argparse's hook
        prog = self.prog[len("wbcgen"):].strip() if self.prog.startswith("wbcgen") else self.prog
        m = re.match(r"argument (\S+): (.*)", message, re.S)
        element, problem = (m.group(1), m.group(2)) if m else ("arguments", message)
        c = re.match(r"invalid choice: '(.*)' \(choose from (.*)\)", problem, re.S)
        if c:
            choices = [x.strip().strip("'") for x in c.group(2).split(",")]
            close = difflib.get_close_matches(c.group(1), choices, n=1)
            problem = (f"unknown value {c.group(1)!r}" + (f" (did you mean {close[0]}?)" if close else "")
                       + f"; one of: {', '.join(choices)}")
        raise UsageError(prog or "command line", element, problem + f" (see {self.prog} --help)")


def reports_errors(main):
    """A subcommand's main(argv): a WbcgenError becomes its one stderr line and exit code 2."""
    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except WbcgenError as exc:
            print(f"wbcgen: {exc}", file=sys.stderr)
            return 2
    return wrapped


def run_main(main, argv=None) -> int:
    """``python -m`` entry of a subcommand: as ``wbcgen``, exit 130 on Ctrl-C without a traceback."""
    try:
        return main(argv)
    except KeyboardInterrupt:
        print("wbcgen: interrupted", file=sys.stderr)
        return 130


# ---------------------------------------------------------------------------------------- numbers
def int_in(lo: int, hi: int):
    """An integer in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            v = int(text.strip(), 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_show(text)} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range ({_range(lo, hi)})")
        return v
    parse.__name__ = "integer"
    return parse


def float_in(lo: float, hi: float, lo_open: bool = False):
    """A finite number in [lo, hi] (or (lo, hi] with lo_open)."""
    def parse(text: str) -> float:
        try:
            v = float(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_show(text)} is not a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{_show(text)} is not a finite number")
        if (v <= lo if lo_open else v < lo) or v > hi:
            raise argparse.ArgumentTypeError(f"{text.strip()} is out of range "
                                             f"({'> ' if lo_open else '>= '}{lo:g} and <= {hi:g})")
        return v
    parse.__name__ = "number"
    return parse


def float_pair(lo: float, hi: float):
    """LO,HI: two finite numbers in [lo, hi] with LO <= HI."""
    one = float_in(lo, hi)

    def parse(text: str) -> tuple[float, float]:
        parts = text.split(",")
        if len(parts) != 2:
            raise argparse.ArgumentTypeError(f"{_show(text)} is not LO,HI")
        a, b = one(parts[0]), one(parts[1])
        if a > b:
            raise argparse.ArgumentTypeError(f"{_show(text)}: LO {a:g} is above HI {b:g}")
        return (a, b)
    parse.__name__ = "range"
    return parse


def positive_int(hi: int = 10**9):
    return int_in(1, hi)


def nonneg_int(hi: int = SEED_MAX):
    return int_in(0, hi)


def positive_float(hi: float = 1e9):
    return float_in(0.0, hi, lo_open=True)


MAX_PUSH_N = 1e5     # |FORCE_N| of --push


def push(text: str) -> tuple:
    """--push FORCE_N,START_S,DURATION_S,DIRECTION_DEG: a horizontal force on the base from START_S for
    DURATION_S, its direction in the horizontal plane (0 = +x, 90 = +y). Returns (start, duration,
    force_world (3))."""
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{_show(text)} is not FORCE_N,START_S,DURATION_S,DIRECTION_DEG")
    names = ("FORCE_N", "START_S", "DURATION_S", "DIRECTION_DEG")
    vals = []
    for name, part in zip(names, parts):
        try:
            x = float(part.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {_show(part)} is not a number") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{name} {_show(part)} is not a finite number")
        vals.append(x)
    force, start, duration, deg = vals
    if not 0.0 <= force <= MAX_PUSH_N:
        raise argparse.ArgumentTypeError(f"FORCE_N {force:g} is out of range (>= 0 and <= {MAX_PUSH_N:g})")
    if not 0.0 <= start <= MAX_SIM_SECONDS:
        raise argparse.ArgumentTypeError(f"START_S {start:g} is out of range (>= 0 and <= {MAX_SIM_SECONDS:g})")
    if not 0.0 < duration <= MAX_SIM_SECONDS:
        raise argparse.ArgumentTypeError(f"DURATION_S {duration:g} is out of range (> 0 and <= {MAX_SIM_SECONDS:g})")
    a = math.radians(deg)
    return (start, duration, (force * math.cos(a), force * math.sin(a), 0.0))


def _range(lo, hi) -> str:
    return f"{lo} .. {hi}"


def _show(text: str) -> str:
    return repr(text) if len(text) <= 40 else repr(text[:40]) + "..."


# ------------------------------------------------------------------------------------------ paths
def _plain_path(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("empty path")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in text):
        raise argparse.ArgumentTypeError(f"{_show(text)}: the path holds a control character (newline, tab, ...)")
    return text


def _writable_parent(path: str, real: str | None = None) -> None:
    """Create the parent folder of ``real`` (default ``path``) and write a probe file there; errors
    name ``path`` as the user gave it."""
    parent = os.path.dirname(os.path.abspath(real or path))
    try:
        os.makedirs(parent, exist_ok=True)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{path}: cannot create its parent folder: {e.strerror or e}") from None
    if not os.path.isdir(parent):
        raise argparse.ArgumentTypeError(f"{path}: its parent is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".wbcgen-probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{path}: cannot write into its folder: {e.strerror or e}") from None


def foreign_entries(folder: str, owned: tuple[str, ...]) -> list[str]:
    """Entries of an existing output folder that the command does not write (it will not replace those)."""
    return sorted(e for e in os.listdir(folder) if not any(fnmatch.fnmatchcase(e, p) for p in owned))


def check_out_dir(path: str, owned: tuple[str, ...], command: str) -> str:
    """An output folder wbcgen may (re)place as a whole; raises ArgumentTypeError when it may not."""
    path = _plain_path(path)
    real = os.path.realpath(path)
    if os.path.exists(real) and not os.path.isdir(real):
        raise argparse.ArgumentTypeError(f"{path}: exists and is not a folder")
    cwd = os.path.realpath(os.getcwd())
    if os.path.commonpath([cwd, real]) == real:
        raise argparse.ArgumentTypeError(f"{path}: is the current folder or holds it; give a folder below it")
    _writable_parent(path, real)
    if os.path.isdir(real):
        try:
            foreign = foreign_entries(real, owned)
        except OSError as e:
            raise argparse.ArgumentTypeError(f"{path}: cannot list it: {e.strerror or e}") from None
        if foreign:
            more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
            raise argparse.ArgumentTypeError(
                f"{path}: holds {foreign[0]!r}{more}, which {command} does not write; the folder is replaced "
                f"as a whole, so give a new or empty folder")
    return path


def out_dir(owned: tuple[str, ...], command: str):
    """type= for an output folder written with codegen.atomic.atomic_dir (same ``owned`` patterns)."""
    def parse(text: str) -> str:
        return check_out_dir(text, owned, command)
    parse.__name__ = "folder"
    return parse


def out_file(text: str) -> str:
    """type= for an output file: not a folder, its parent creatable and writable."""
    path = _plain_path(text)
    if os.path.isdir(path):
        raise argparse.ArgumentTypeError(f"{path}: is a folder, expected a file name")
    _writable_parent(path)
    return path


def in_file(text: str) -> str:
    """type= for an input file that must exist and be readable."""
    path = _plain_path(text)
    if not os.path.exists(path):
        raise argparse.ArgumentTypeError(f"{path}: no such file")
    if not os.path.isfile(path):
        raise argparse.ArgumentTypeError(f"{path}: not a regular file")
    try:
        with open(path, "rb") as fh:
            fh.read(1)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{path}: cannot read it: {e.strerror or e}") from None
    return path


def in_dir(text: str) -> str:
    """type= for an input folder that must exist and be listable."""
    path = _plain_path(text)
    if not os.path.isdir(path):
        raise argparse.ArgumentTypeError(f"{path}: " + ("not a folder" if os.path.exists(path) else "no such folder"))
    try:
        os.listdir(path)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{path}: cannot list it: {e.strerror or e}") from None
    return path


def text(text: str) -> str:
    """type= for a name or a list of names: no control characters."""
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in text):
        raise argparse.ArgumentTypeError(f"{_show(text)} holds a control character (newline, tab, ...)")
    return text


def writable_dir(text: str) -> str:
    """type= for a folder that holds several outputs (created if missing, must be writable)."""
    path = _plain_path(text)
    if os.path.exists(path) and not os.path.isdir(path):
        raise argparse.ArgumentTypeError(f"{path}: exists and is not a folder")
    _writable_parent(os.path.join(path, "x"))
    return path


def generated_dir(text: str) -> str:
    """type= for a folder written by ``wbcgen generate``: a manifest.json object naming its functions."""
    import json
    path = in_dir(text)
    mpath = os.path.join(path, "manifest.json")
    try:
        with open(mpath) as fh:
            manifest = json.load(fh)
    except FileNotFoundError:
        raise argparse.ArgumentTypeError(f"{path}: no manifest.json, not a generated folder "
                                         f"(run 'wbcgen generate' first)") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise argparse.ArgumentTypeError(f"{mpath}: unreadable or not JSON ({e})") from None
    problem = manifest_problem(manifest)
    if problem:
        raise argparse.ArgumentTypeError(f"{mpath}: {problem}; not written by 'wbcgen generate'")
    return path


def manifest_problem(manifest) -> str | None:
    """Why ``manifest`` is not the manifest.json of a generated folder (None when it is)."""
    if not isinstance(manifest, dict):
        return f"a JSON {type(manifest).__name__}, expected an object"
    need = {"name": str, "functions": list, "nq": int, "nv": int, "urdf": str, "signatures": dict}
    for key, typ in need.items():
        if key not in manifest:
            return f"no {key!r} key"
        if not isinstance(manifest[key], typ) or isinstance(manifest[key], bool):
            return f"{key!r} is not a JSON {'string' if typ is str else typ.__name__}"
    if not all(isinstance(f, str) for f in manifest["functions"]):
        return "'functions' holds a non-string"
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", manifest["name"]):
        return f"'name' {manifest['name']!r} is not a C identifier"
    return None
