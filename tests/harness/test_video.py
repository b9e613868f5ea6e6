"""sim_harness.video: a short qpos log on a terrain -> an MP4 (H.264 when ffmpeg has libx264), the
`wbcgen video RUN_DIR` command, and the one-line skip when no encoder can be had."""
import os
import shutil
import subprocess

import numpy as np
import pytest

from sim_harness import terrain, video
from sim_harness.mujoco_robot import MujocoRobot

ROBOT = "towr_isir"


def _qlog(t, seconds=0.3, period=0.002):
    """The stand posture rolled forward at 1 m/s over the start of the course (our q convention)."""
    q0, _ = MujocoRobot(ROBOT).state()
    K = int(round(seconds / period)) + 1
    Q = np.tile(q0, (K, 1))
    Q[:, 0] = 1.0 + np.arange(K) * period
    Q[:, 2] += np.array([t.height(x, 0.0) for x in Q[:, 0]])
    return Q, period


def _probe(path):
    with open(path, "rb") as fh:
        head = fh.read(12)
    assert head[4:8] == b"ftyp", "not an MP4"
    if shutil.which("ffprobe") is None:
        return None, None
    out = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
                          "stream=codec_name,width,height,nb_read_frames", "-of", "default=nw=1", path],
                         capture_output=True, text=True, check=True, timeout=60)
    kv = dict(line.split("=", 1) for line in out.stdout.split())
    return kv, int(kv["nb_read_frames"])


def _render_or_skip(capsys, *args, **kw):
    path = video.render(*args, **kw)
    if path is None:
        why = capsys.readouterr().out.strip()
        assert why.startswith("video skipped:")
        pytest.skip(why)
    return path


def test_render_short_log(tmp_path, capsys):
    t = terrain.build("towr_artificial")
    Q, period = _qlog(t)
    out = str(tmp_path / "a.mp4")
    path = _render_or_skip(capsys, ROBOT, t, Q, period, out, fps=30, width=320, height=180)
    assert path == out and os.path.getsize(out) > 1000
    kv, n = _probe(out)
    if kv is not None:
        assert kv["width"] == "320" and kv["height"] == "180"
        assert n == 10                                   # 0.3 s at 30 fps, first and last row included
        if " libx264 " in subprocess.run(["ffmpeg", "-hide_banner", "-encoders"], capture_output=True,
                                         text=True).stdout:
            assert kv["codec_name"] == "h264"


def test_video_command_on_a_run_dir(tmp_path, capsys):
    t = terrain.build("towr_asymmetric", seed=3)
    Q, period = _qlog(t, seconds=0.2)
    np.savez_compressed(tmp_path / "log.npz", q=Q, period=np.array(period), scenario=np.array("no_such_scenario"),
                        seed=np.array(3))
    robot, tt, q, p, world_q = video.resolve_run(str(tmp_path), terrain_name="towr_asymmetric")
    assert robot == ROBOT and tt.worldbody_xml == t.worldbody_xml and p == period and q.shape == Q.shape
    assert world_q is None           # a terrain without joints of its own
    from sim_harness.cli import main
    rc = main(["video", str(tmp_path), "--terrain", "towr_asymmetric", "--fps", "10", "--width", "160",
               "--height", "90"])
    if rc != 0:
        why = capsys.readouterr().out.strip()
        assert "video skipped:" in why
        pytest.skip(why)
    assert os.path.getsize(tmp_path / "run.mp4") > 500
    _, n = _probe(str(tmp_path / "run.mp4"))
    assert n in (None, 3)


def test_skips_with_one_line_without_ffmpeg(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(video.shutil, "which", lambda name: None)
    assert video.render(ROBOT, None, np.zeros((2, 23)), 0.002, str(tmp_path / "x.mp4")) is None
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("video skipped: ffmpeg not found")


def test_osmesa_fallback(tmp_path, capsys, monkeypatch):
    """The software backend alone (what a machine without EGL gets after the EGL attempt fails)."""
    monkeypatch.setattr(video, "GL_BACKENDS", ("osmesa",))
    t = terrain.build("flat")
    Q, period = _qlog(t, seconds=0.1)
    path = _render_or_skip(capsys, ROBOT, t, Q, period, str(tmp_path / "o.mp4"), fps=20, width=160, height=90)
    assert "MUJOCO_GL=osmesa" in capsys.readouterr().out
    assert os.path.getsize(path) > 300
