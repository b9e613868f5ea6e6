"""``wbcgen build DIR``: compile a generated folder with its own Makefile into build/lib<name>.{so,a}."""
from __future__ import annotations

import json
import os
import subprocess
import sys

from .errors import WbcgenError


def read_manifest(out_dir: str) -> dict:
    path = os.path.join(out_dir, "manifest.json")
    try:
        with open(path) as fh:
            return json.load(fh)
    except (FileNotFoundError, NotADirectoryError):
        raise WbcgenError(path, "file", "no manifest.json: run 'wbcgen generate' first") from None
    except json.JSONDecodeError as exc:
        raise WbcgenError(path, "json", f"not valid JSON ({exc})") from None


def build(out_dir: str, cc: str | None = None, cflags: str | None = None, jobs: int | None = None) -> str:
    """Run make in ``out_dir``; return the path of the shared library."""
    manifest = read_manifest(out_dir)
    cmd = ["make", "-C", out_dir, f"-j{jobs or os.cpu_count() or 1}", "--no-print-directory"]
    runtime = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "runtime_c")
    cmd.append(f"RUNTIME={runtime}")
    if cc:
        cmd.append(f"CC={cc}")
    if cflags:
        cmd.append(f"CFLAGS={cflags}")
    print(f"[wbcgen] building {manifest['name']} ({len(manifest['functions'])} files)", file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sys.stderr.write(proc.stdout)
    if proc.returncode != 0:
        last = [l for l in proc.stdout.splitlines() if l.strip()][-1:] or ["make failed"]
        raise WbcgenError(out_dir, "build", last[0])
    lib = os.path.join(out_dir, "build", f"lib{manifest['name']}.so")
    print(f"[wbcgen] built {lib} and lib{manifest['name']}.a", file=sys.stderr, flush=True)
    return lib
