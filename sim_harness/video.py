"""MP4 of a logged run: offscreen MuJoCo rendering, camera tracking the base from the side-rear.

    render(robot_name, terrain, qpos_log, period, out_mp4, fps=30, width=640, height=360) -> str | None
    wbcgen video RUN_DIR [--scenario S] [--seed N] [--terrain T] [--out FILE]   (RUN_DIR/log.npz -> run.mp4)

qpos_log is K x nq in OUR convention (sim_harness/mujoco_robot.py: q = [p, quat xyzw, joints in manifest
order]), one row every `period` seconds (log.npz keys q and period). Frames are the rows nearest to
i / fps, piped as raw RGB to ffmpeg (H.264 = libx264 when ffmpeg has it, else MPEG-4 part 2).

OpenGL: MUJOCO_GL must be set before mujoco is imported, so the rendering runs in a child process
(python -m sim_harness.video --worker JOB): first with MUJOCO_GL=egl (Mesa's EGL, surfaceless), then
with osmesa (software). Debian packages: libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 ffmpeg. When
no GL or no encoder can be had, render() prints one line "video skipped: <why>" and returns None.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from codegen import cli_args as A
from codegen.atomic import atomic_file
from codegen.errors import WbcgenError

ROBOTS = ("towr_isir", "towr_isir_arm", "quad_isir")

GL_BACKENDS = ("egl", "osmesa")
RC_NO_GL, RC_ENCODER = 3, 4
CAMERA = dict(distance=3.4, azimuth=35.0, elevation=-17.0)   # behind (-x) and right (-y) of the robot


def _encoder_args(ffmpeg: str) -> list[str] | None:
    try:
        out = subprocess.run([ffmpeg, "-hide_banner", "-encoders"], capture_output=True, text=True,
                             timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    if " libx264 " in out:
        return ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p"]
    if " mpeg4 " in out:
        return ["-c:v", "mpeg4", "-q:v", "4", "-pix_fmt", "yuv420p"]
    return None


def render(robot_name: str, terrain, qpos_log, period: float, out_mp4: str, fps: int = 30,
           width: int = 640, height: int = 360, quiet: bool = False, shown_as: str | None = None,
           world_qpos=None) -> str | None:
    """Render the run to out_mp4; returns its path, or None (after one "video skipped: ..." line).
    ``shown_as``: the path printed (when out_mp4 is a temporary name of it); ``world_qpos``: K x n of
    the terrain's own joints (a door's hinge: run.py's log "world_qpos"), else they stay at qpos0."""
    def skip(why: str) -> None:
        print(f"video skipped: {why}")
        return None

    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        return skip("ffmpeg not found (Debian: apt-get install ffmpeg)")
    enc = _encoder_args(ffmpeg)
    if enc is None:
        return skip("ffmpeg has neither the libx264 nor the mpeg4 encoder")
    q = np.asarray(qpos_log, float)
    if q.ndim != 2 or q.shape[0] == 0:
        return skip(f"empty or malformed qpos log (shape {q.shape})")
    width, height = int(width) // 2 * 2, int(height) // 2 * 2   # yuv420p wants even sizes
    out_mp4 = os.path.abspath(out_mp4)
    os.makedirs(os.path.dirname(out_mp4), exist_ok=True)
    errors = []
    with tempfile.TemporaryDirectory(prefix="wbcgen_video_") as tmp:
        job = os.path.join(tmp, "job.pkl")
        with open(job, "wb") as fh:
            pickle.dump(dict(robot=robot_name, terrain=terrain, q=q, period=float(period), out=out_mp4,
                             world_qpos=None if world_qpos is None else np.asarray(world_qpos, float),
                             fps=int(fps), width=width, height=height, ffmpeg=ffmpeg, enc=enc), fh)
        for gl in GL_BACKENDS:
            env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl)
            root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
            env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
            try:
                p = subprocess.run([sys.executable, "-m", "sim_harness.video", "--worker", job], env=env,
                                   capture_output=True, text=True, timeout=3600)
            except subprocess.TimeoutExpired:
                return skip(f"rendering with {gl} timed out")
            last = (p.stderr.strip().splitlines() or [""])[-1]
            if p.returncode == 0 and os.path.isfile(out_mp4) and os.path.getsize(out_mp4) > 0:
                if not quiet:
                    print(f"video: {shown_as or out_mp4} ({p.stdout.strip()}, MUJOCO_GL={gl})")
                return out_mp4
            if p.returncode == RC_ENCODER:
                return skip(f"ffmpeg failed: {last}")
            errors.append(f"{gl}: {last or f'exit code {p.returncode}'}")
    return skip("no offscreen OpenGL (" + "; ".join(errors) + "); Debian: apt-get install libegl1 "
                "libegl-mesa0 libgl1-mesa-dri libosmesa6")


def _worker(job_path: str) -> int:
    with open(job_path, "rb") as fh:
        job = pickle.load(fh)
    import mujoco   # MUJOCO_GL is already set by the parent

    from .mujoco_robot import MujocoRobot
    robot = MujocoRobot(job["robot"], job["terrain"])
    m, d = robot.model, robot.data
    W, H = job["width"], job["height"]
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), W)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), H)
    # the directional light's shadow map spans shadowclip x the model extent (~20 m on a course): at the
    # default 1.0 the far terrain gets black shadow-acne streaks; 0.3 keeps sharp shadows near the robot
    m.vis.map.shadowclip = 0.3
    try:
        renderer = mujoco.Renderer(m, H, W)
    except Exception as e:  # noqa: BLE001 - any GL failure means: try the next backend
        print(f"GL context failed: {type(e).__name__}: {e}", file=sys.stderr)
        return RC_NO_GL
    q, period, fps = job["q"], job["period"], job["fps"]
    K = q.shape[0]
    n_frames = int(np.floor((K - 1) * period * fps + 1e-9)) + 1
    cmd = [job["ffmpeg"], "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{W}x{H}", "-r", str(fps), "-i", "-", *job["enc"], "-movflags", "+faststart", job["out"]]
    enc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
    size = min(1.0, max(0.25, float(robot.nominal_base_height or 0.44) / 0.44))   # a small robot closer
    cam.distance *= size
    opt = mujoco.MjvOption()
    look = None
    v0 = np.zeros(robot.nv)
    try:
        for i in range(n_frames):
            k = min(K - 1, int(round(i / (fps * period))))
            if job.get("world_qpos") is not None and job["world_qpos"].shape[1] == robot.world_qadr.size:
                d.qpos[robot.world_qadr] = job["world_qpos"][k]
            robot.set_state(q[k], v0)
            p = q[k, 0:3]
            target = np.array([p[0], p[1], p[2] - 0.15 * size])
            # follow x exactly, low-pass y and z (a push or a stair must not shake the view)
            look = target if look is None else np.array([target[0], *(0.85 * look[1:] + 0.15 * target[1:])])
            cam.lookat[:] = look
            renderer.update_scene(d, camera=cam, scene_option=opt)
            enc.stdin.write(renderer.render().tobytes())
        enc.stdin.close()
    except BrokenPipeError:
        pass
    rc = enc.wait()
    renderer.close()
    if rc != 0:
        print(f"ffmpeg exit {rc}: {enc.stderr.read().decode(errors='replace').strip()[-300:]}", file=sys.stderr)
        return RC_ENCODER
    print(f"{n_frames} frames {W}x{H} @ {fps} fps, {job['enc'][1]}")
    return 0


# ------------------------------------------------------------------------------ wbcgen video RUN_DIR
def _scalar(log, key):
    if key not in log:
        return None
    v = np.asarray(log[key])
    if v.dtype == object:
        return None
    v = v.item() if v.shape == () else (v.reshape(-1)[0].item() if v.size else None)
    if isinstance(v, bytes):
        v = v.decode(errors="replace")
    if v is None or (isinstance(v, str) and v.strip().lower() in ("", "none")):
        return None
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def load_log(run_dir: str) -> tuple[dict, dict]:
    """(arrays of RUN_DIR/log.npz, RUN_DIR/metrics.json or {}); a missing, truncated or corrupt log, or
    one without a usable q, is bad input (WbcgenError)."""
    import zipfile
    import zlib
    path = os.path.join(run_dir, "log.npz")
    if not os.path.isfile(path):
        raise WbcgenError(run_dir, "log.npz", "no such file (give the --out folder of a `wbcgen sim` run)")
    log = {}
    try:
        with np.load(path, allow_pickle=False) as npz:
            for key in ("q", "period", "scenario", "seed", "robot", "world_qpos"):
                if key in npz.files:
                    log[key] = npz[key]
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        raise WbcgenError(path, "file", f"not a readable .npz ({type(e).__name__}: {e})") from None
    if "q" not in log:
        raise WbcgenError(path, "q", "missing (the logged joint positions)")
    q = log["q"]
    if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 8 or not np.issubdtype(q.dtype, np.number):
        raise WbcgenError(path, "q", f"expected a K x nq array of numbers, got {q.dtype} of shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise WbcgenError(path, "q", "holds non-finite values")
    if "period" in log:
        per = log["period"]
        if per.size != 1 or not np.issubdtype(per.dtype, np.number) or not (0 < float(per.reshape(-1)[0]) < 1):
            raise WbcgenError(path, "period", f"expected a positive number of seconds below 1, got {per!r}")
    meta = {}
    mpath = os.path.join(run_dir, "metrics.json")
    if os.path.isfile(mpath):
        try:
            with open(mpath) as fh:
                meta = json.load(fh)
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise WbcgenError(mpath, "file", f"not readable JSON ({e})") from None
        if not isinstance(meta, dict):
            raise WbcgenError(mpath, "file", "expected a JSON object")
    return log, meta


def resolve_run(run_dir: str, scenario: str | None = None, seed: int | None = None,
                terrain_name: str | None = None, robot: str | None = None):
    """(robot_name, terrain or None, q, period, world_qpos or None) of RUN_DIR/log.npz (scenario / seed
    from the log's keys `scenario`, `seed`, else metrics.json, unless given; world_qpos: the terrain's
    own joints, a door's hinge)."""
    from . import terrain as terrain_mod
    from .mujoco_robot import control_period
    log, meta = load_log(run_dir)
    scenario = scenario or _scalar(log, "scenario") or meta.get("scenario")
    if seed is None:
        s = _scalar(log, "seed")
        s = meta.get("seed") if s is None else s
        seed = None if not isinstance(s, (int, np.integer)) or isinstance(s, bool) or s < 0 else int(s)
    scn = None
    if scenario is not None:
        from . import scenarios
        try:
            scn = scenarios.get(str(scenario), seed=seed)
        except (KeyError, ValueError):
            scn = None
    t = None
    if terrain_name:
        t = terrain_mod.build(terrain_name, seed)
    elif scn is not None and scn.terrain is not None:
        t = scn.terrain
    elif scenario in terrain_mod.NAMES:
        t = terrain_mod.build(str(scenario), seed)
    robot = robot or (getattr(scn, "robot", None) if scn is not None else None) or meta.get("robot") or "towr_isir"
    period = _scalar(log, "period") or meta.get("period_s") or control_period(robot)
    if not isinstance(period, (int, float)) or isinstance(period, bool) or not 0 < period < 1:
        raise WbcgenError(os.path.join(run_dir, "metrics.json"), "period_s", f"expected seconds, got {period!r}")
    world_q = np.asarray(log["world_qpos"], float) if "world_qpos" in log else None
    return robot, t, np.asarray(log["q"], float), float(period), world_q


def _robot_nq(robot: str) -> int:
    from .mujoco_robot import MujocoRobot
    return MujocoRobot(robot).nq


def parser() -> argparse.ArgumentParser:
    from . import scenarios, terrain as terrain_mod
    ap = A.Parser(prog="wbcgen video", description="render RUN_DIR/log.npz to an MP4")
    ap.add_argument("run_dir", type=A.in_dir)
    ap.add_argument("--scenario", choices=scenarios.names(), help="default: the log's `scenario` key, else metrics.json")
    ap.add_argument("--seed", type=A.nonneg_int(), default=None, help="default: the log's `seed` key (none = canonical)")
    ap.add_argument("--terrain", choices=terrain_mod.NAMES, help="terrain name (overrides the scenario's)")
    ap.add_argument("--robot", choices=ROBOTS, help="default: the scenario's robot")
    ap.add_argument("--out", type=A.out_file, help="default: RUN_DIR/run.mp4")
    ap.add_argument("--fps", type=A.int_in(1, 240), default=30, help="frames per second (1 .. 240)")
    ap.add_argument("--width", type=A.int_in(16, 4096), default=640, help="pixels (16 .. 4096)")
    ap.add_argument("--height", type=A.int_in(16, 4096), default=360, help="pixels (16 .. 4096)")
    return ap


@A.reports_errors
def main(argv: list[str] | None = None) -> int:
    """Exit 0 with the MP4 written, 1 when it was skipped (no GL, no encoder), 2 on bad input."""
    a = parser().parse_args(argv)
    robot, t, q, period, world_q = resolve_run(a.run_dir, a.scenario, a.seed, a.terrain, a.robot)
    if robot not in ROBOTS:
        raise WbcgenError(a.run_dir, "robot", f"unknown robot {robot!r} in the log's metadata; give --robot")
    nq = _robot_nq(robot)
    if q.shape[1] != nq:
        raise WbcgenError(os.path.join(a.run_dir, "log.npz"), "q",
                          f"{q.shape[1]} columns, but {robot} has nq = {nq} (give --robot?)")
    out = a.out or os.path.join(a.run_dir, "run.mp4")
    if os.path.isdir(out):
        raise WbcgenError(out, "--out", "is a folder, expected a file name")
    try:
        with atomic_file(out) as tmp:
            if render(robot, t, q, period, tmp, a.fps, a.width, a.height, shown_as=os.path.abspath(out),
                      world_qpos=world_q) is None:
                raise _Skipped
    except _Skipped:
        return 1
    return 0


class _Skipped(Exception):
    """render() printed why it made no video: nothing replaces --out."""


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        sys.exit(_worker(sys.argv[2]))
    sys.exit(A.run_main(main))
