"""``wbcgen build``: a malformed manifest.json is a one-line error, and make's progress reaches the
user while the build runs, not at its end."""
import json
import os
import stat
import subprocess
import sys
import time

import pytest

from codegen.build import build
from codegen.emit import generate
from codegen.errors import WbcgenError
from urdf_factory import random_urdf

BAD = [({}, "name"), ([], "manifest"), ({"name": "bot"}, "functions"), ({"functions": ["bot_com"]}, "name"),
       ({"name": "bot", "functions": "bot_com"}, "functions"), ({"name": "bot", "functions": []}, "functions"),
       ({"name": "a b", "functions": ["f"]}, "name"), ("not json", "json")]


@pytest.mark.parametrize("content,key", BAD)
def test_malformed_manifest_is_one_line_naming_the_key(tmp_path, content, key):
    (tmp_path / "manifest.json").write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(WbcgenError) as exc:
        build(str(tmp_path))
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{tmp_path / 'manifest.json'}: {key}: "), msg


@pytest.mark.parametrize("content", ["{}", "[]", '{"name": "bot"}'])
def test_cli_build_of_malformed_manifest_exits_2_with_one_line(tmp_path, content):
    (tmp_path / "manifest.json").write_text(content)
    proc = subprocess.run([sys.executable, "-m", "codegen.cli", "build", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wbcgen: ") and "manifest.json" in lines[0], proc.stderr


class Recorder:
    """stderr that remembers when each line was written."""

    def __init__(self):
        self.lines, self.pending = [], ""

    def write(self, text):
        *done, self.pending = (self.pending + text).split("\n")
        self.lines += [(time.monotonic(), line) for line in done]

    def flush(self):
        pass


@pytest.mark.slow
def test_progress_is_streamed_with_elapsed_time_and_count(write_urdf, tmp_path, monkeypatch):
    text, _ = random_urdf(2, 4, name="streambot")
    out = str(tmp_path / "gen")
    manifest = generate(write_urdf(text), out)
    slow_cc = tmp_path / "slowcc"                     # a compiler that takes a second per file
    slow_cc.write_text("#!/bin/sh\nsleep 1\nexec cc \"$@\"\n")
    slow_cc.chmod(slow_cc.stat().st_mode | stat.S_IEXEC)
    rec = Recorder()
    monkeypatch.setattr(sys, "stderr", rec)
    build(out, cc=str(slow_cc), jobs=1)
    n = len(manifest["functions"])
    done = [(t, l) for t, l in rec.lines if "  OK  src/" in l]
    assert len(done) == n
    assert done[-1][1].endswith(f"[{n}/{n}]") and done[0][1].endswith(f"[1/{n}]")
    bad = [l for _, l in rec.lines[1:-1] if not (l.startswith("[") and " s] " in l)]
    assert not bad, bad
    assert done[-1][0] - done[0][0] > 0.8 * (n - 1)   # lines arrive as files finish, not all at the end
    assert os.path.isfile(os.path.join(out, "build", "libstreambot.so"))
