"""``wbcgen build DIR``: compile a generated folder with its own Makefile into build/lib<name>.{so,a}.

make's output is streamed line by line as it comes, each line stamped with the time since the build
started and, for a finished file, how many of the folder's files are done: a large model takes
minutes and the user should see which file is compiling."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from .errors import WbcgenError
from .names import c_identifier


def read_manifest(out_dir: str) -> dict:
    path = os.path.join(out_dir, "manifest.json")
    try:
        with open(path) as fh:
            manifest = json.load(fh)
    except (FileNotFoundError, NotADirectoryError):
        raise WbcgenError(path, "file", "no manifest.json: run 'wbcgen generate' first") from None
    except json.JSONDecodeError as exc:
        raise WbcgenError(path, "json", f"not valid JSON ({exc})") from None
    except (UnicodeDecodeError, IsADirectoryError, PermissionError) as exc:
        raise WbcgenError(path, "file", f"cannot be read ({exc.__class__.__name__})") from None
    check_manifest(manifest, path)
    return manifest


def check_manifest(manifest, path: str) -> None:
    """The keys build needs, each of the right type: a one-line error instead of a KeyError."""
    if not isinstance(manifest, dict):
        raise WbcgenError(path, "manifest", f"is a JSON {type(manifest).__name__}, expected an object: "
                                            "regenerate with 'wbcgen generate'")
    name = manifest.get("name")
    if "name" not in manifest:
        raise WbcgenError(path, "name", "missing: regenerate with 'wbcgen generate'")
    if not isinstance(name, str) or not name or c_identifier(name, "robot") != name:
        raise WbcgenError(path, "name", f"{name!r} is not a C identifier")
    if "functions" not in manifest:
        raise WbcgenError(path, "functions", "missing: regenerate with 'wbcgen generate'")
    funcs = manifest["functions"]
    if not isinstance(funcs, list) or not funcs or not all(isinstance(f, str) and f for f in funcs):
        raise WbcgenError(path, "functions", "expected a non-empty list of function names")


def runtime_dir() -> str:
    """The C runtime (include/, src/, Makefile): codegen/runtime in an installed wheel, else the
    repository's runtime_c/ next to this package (a checkout or an editable install)."""
    here = os.path.dirname(os.path.abspath(__file__))
    packaged = os.path.join(here, "runtime")
    if os.path.isdir(os.path.join(packaged, "include")):
        return packaged
    return os.path.join(os.path.dirname(here), "runtime_c")


def build(out_dir: str, cc: str | None = None, cflags: str | None = None, jobs: int | None = None,
          make_vars: dict[str, str] | None = None) -> str:
    """Run make in ``out_dir``; return the path of the shared library."""
    manifest = read_manifest(out_dir)
    if not os.path.isfile(os.path.join(out_dir, "Makefile")):
        raise WbcgenError(out_dir, "Makefile", "missing: regenerate with 'wbcgen generate'")
    cmd = ["make", "-C", out_dir, f"-j{jobs or os.cpu_count() or 1}", "--no-print-directory"]
    cmd.append(f"RUNTIME={runtime_dir()}")
    if cc:
        cmd.append(f"CC={cc}")
    if cflags:
        cmd.append(f"CFLAGS={cflags}")
    cmd += [f"{k}={v}" for k, v in (make_vars or {}).items()]
    n = len(manifest["functions"])
    large = (manifest.get("optimization") or {}).get("large_functions") or []
    note = f", {len(large)} large at {manifest['optimization'].get('large')}" if large else ""
    print(f"[wbcgen] building {manifest['name']} ({n} files{note})", file=sys.stderr, flush=True)
    last = run_streamed(cmd, n)
    if last is not None:
        raise WbcgenError(out_dir, "build", last)
    lib = os.path.join(out_dir, "build", f"lib{manifest['name']}.so")
    print(f"[wbcgen] built {lib} and lib{manifest['name']}.a", file=sys.stderr, flush=True)
    return lib


def run_streamed(cmd: list[str], n_files: int) -> str | None:
    """Run ``cmd``, echoing each output line on stderr as it arrives; None on success, else the
    last non-empty line."""
    t0 = time.monotonic()
    done, last = 0, "make failed"
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                errors="replace", bufsize=1)
    except FileNotFoundError:
        return "make not found: install make (and a C compiler)"
    with proc:
        for line in proc.stdout:
            line = line.rstrip("\n")
            if line.startswith("  OK  "):
                done += 1
                line = f"{line}  [{done}/{n_files}]"
            if line.strip():
                last = line.strip()
            print(f"[{time.monotonic() - t0:6.1f} s] {line}", file=sys.stderr, flush=True)
    return None if proc.returncode == 0 else last
