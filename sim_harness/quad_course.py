"""The rough course of thesis §5.5 S5-5 (Fig. 5.25–5.26) for QuadISIR: three roads the controller does not
know, and the base plan that turns with them.

    plan = plan_segments()                      # ((duration, (vx, vy)) ...), ((duration, yaw rate) ...)
    t = build(seed=None)                        # a terrain.Terrain: MujocoRobot("quad_isir", terrain=t)

The thesis gives the course's shape, not its sizes: "the first road in the x_0 axis has five small stairs,
the second road with the angle of 45° to the x_0 axis are configured with two symmetric bumps, the third
road is along the y_0 axis with unsymmetrical 3-left and 2-right bumps", 0.5 m/s, 210 steps, and the times
of the large errors: t ∈ [3, 7] s (stairs), [23, 36] s (symmetric bumps), [41, 54] s (one-sided bumps).
The sizes chosen here, and why:

- Roads: after T_b (1.5 s) the plan ramps to 0.5 m/s in 1 s, cruises CRUISE_S[0] along +x, turns the
  velocity and the yaw by 45° over TURN_S, cruises CRUISE_S[1], turns 45° more (to +y), cruises
  CRUISE_S[2] and stops in 1 s: 55 s of trotting, ~205 steps at the trot's 0.27 s; the features fall
  near the thesis' time windows. TURN_S = 6 s because turning while trotting is marginal: on the flat
  version of this course (no stairs, no bumps) 2 s and 8 s turns fall at a corner, 6 s turns pass (the
  stride-spread mode of the trot relations, see robots/quad_isir/robot.toml, grows on the outer side).
- Stairs (road 1, along x): five edges STAIR_TREAD apart from x = STAIR_X0: three up by STAIR_RISE, then
  two down by 1.5 STAIR_RISE each, back to the floor. 3 cm is "small" against the swing foot's 6 cm lift
  (sim_harness/quad_trot.LIFT_M), and the 0.5 m tread is shorter than the 0.6 m between the front and hind
  feet, so every stair is crossed with the feet on two levels.
- Symmetric bumps (road 2): two cosine bumps across the road (±ROAD_HALF_WIDTH), BUMP2_HEIGHT high and
  BUMP2_LENGTH long, centred on the planned path at plan times BUMP2_T.
- One-sided bumps (road 3): cosine bumps under the left feet (lateral 0.05..ROAD_HALF_WIDTH) at BUMP3_LEFT_T
  and under the right feet at BUMP3_RIGHT_T, BUMP3_HEIGHT high, BUMP3_LENGTH long.

Bumps are MuJoCo heightfields (terrain.HField, 1 cm cells, exact heights); stairs are boxes. ``seed``
(None or 0: this canonical course) scales each stair rise and each bump height by U(0.7, 1.3) and moves
each bump by U(-1, 1) s of plan time (±0.5 m).
"""
from __future__ import annotations

import math

import numpy as np

from . import terrain as T
from .legged_generator import BaseProfile

SPEED = 0.5
RAMP_S, TURN_S = 1.0, 6.0
CRUISE_S = (15.0, 13.0, 13.0)
T_B = 1.5                      # sim_harness/quad_trot: SQUAT_S + STAND_S (the plan's t of the first segment)
ROAD_HALF_WIDTH = 0.6          # feet at |y_b| = 0.24 m: bumps span the road, with room for lateral sway
STAIR_X0, STAIR_TREAD, STAIR_RISE = 1.0, 0.5, 0.03
BUMP2_HEIGHT, BUMP2_LENGTH, BUMP2_T = 0.04, 0.8, (27.0, 33.0)
BUMP3_HEIGHT, BUMP3_LENGTH = 0.03, 0.6
BUMP3_LEFT_T, BUMP3_RIGHT_T = (44.5, 48.5, 52.5), (46.5, 50.5)
CELL = 0.01                    # heightfield resolution [m]
JITTER = 0.3                   # ±30 % of each rise and height (seeded)
SHIFT_S = 1.0                  # ± plan time of each bump (seeded)


def _dir(deg: float) -> tuple[float, float]:
    return (SPEED * math.cos(math.radians(deg)), SPEED * math.sin(math.radians(deg)))


def plan_segments() -> tuple[tuple, tuple]:
    """((duration, (vx, vy)) ...), ((duration, yaw rate) ...) after T_b: the three roads, each 45° turn of
    the velocity over TURN_S with the yaw turning by 45° over the same time (rate ramp up, ramp down)."""
    v1, v2, v3 = _dir(0.0), _dir(45.0), _dir(90.0)
    c1, c2, c3 = CRUISE_S
    segs = ((RAMP_S, v1), (c1, v1), (TURN_S, v2), (c2, v2), (TURN_S, v3), (c3, v3), (RAMP_S, (0.0, 0.0)))
    w = (math.pi / 4) / (TURN_S / 2)     # a rate ramp up then down over TURN_S turns by w TURN_S / 2
    yaw = ((RAMP_S + c1, 0.0), (TURN_S / 2, w), (TURN_S / 2, 0.0), (c2, 0.0), (TURN_S / 2, w),
           (TURN_S / 2, 0.0))
    return segs, yaw


def planned_path(p0=(0.0, 0.0)):
    """The planned base position (x, y) and velocity at plan time t: callable t -> (p (2), v (2))."""
    segs, _ = plan_segments()
    prof = BaseProfile(T_B, np.asarray(p0, float), np.zeros(2), [d for d, _ in segs],
                       [np.asarray(v, float) for _, v in segs])

    def at(t):
        p, v, _ = prof.eval(t)
        return p, v
    return at


def _bump_field(name, centre, u, length, height, lat_lo, lat_hi) -> T.HField:
    """A cosine bump z = h (1 + cos(2 pi s / L)) / 2 for |s| <= L/2 along u, lateral n.(p - c) in
    [lat_lo, lat_hi] (n = u turned +90°), on a heightfield of CELL cells over its bounding box."""
    u = np.asarray(u, float) / np.linalg.norm(u)
    n = np.array([-u[1], u[0]])
    corners = [centre + s * u + l * n for s in (-length / 2, length / 2) for l in (lat_lo, lat_hi)]
    lo, hi = np.min(corners, axis=0) - 2 * CELL, np.max(corners, axis=0) + 2 * CELL
    nx, ny = int(math.ceil((hi[0] - lo[0]) / CELL)) + 1, int(math.ceil((hi[1] - lo[1]) / CELL)) + 1
    xs, ys = np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)
    X, Y = np.meshgrid(xs, ys)
    d = np.stack([X - centre[0], Y - centre[1]], axis=-1)
    s, lat = d @ u, d @ n
    inside = (np.abs(s) <= length / 2) & (lat >= lat_lo) & (lat <= lat_hi)
    z = np.where(inside, 0.5 * height * (1.0 + np.cos(2.0 * math.pi * s / length)), 0.0)
    return T.HField(name, float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1]), z)


def build(seed: int | None = None) -> T.Terrain:
    """The course (see the module docstring); seed None or 0 is the canonical one."""
    rng = None if not seed else np.random.default_rng(int(seed))

    def scale():
        return 1.0 if rng is None else float(rng.uniform(1.0 - JITTER, 1.0 + JITTER))

    def shift():
        return 0.0 if rng is None else float(rng.uniform(-SHIFT_S, SHIFT_S))

    path = planned_path()
    rises = [STAIR_RISE * scale() for _ in range(3)]
    levels = np.cumsum(rises).tolist()
    levels += [levels[-1] / 2.0]                    # two equal drops back to the floor
    boxes, features = [], []
    for k, z in enumerate(levels):
        x0 = STAIR_X0 + k * STAIR_TREAD
        boxes.append(T.slab(f"quad_stair{k}", x0, x0 + STAIR_TREAD, z, -ROAD_HALF_WIDTH - 0.4, ROAD_HALF_WIDTH + 0.4))
    features.append({"name": "stairs", "x_start": STAIR_X0, "x_end": STAIR_X0 + 4 * STAIR_TREAD,
                     "rises_m": [float(r) for r in np.diff([0.0] + levels + [0.0])]})
    fields = []
    bumps = [("bump2", tc, BUMP2_LENGTH, BUMP2_HEIGHT, -ROAD_HALF_WIDTH, ROAD_HALF_WIDTH) for tc in BUMP2_T]
    bumps += [("bump3_left", tc, BUMP3_LENGTH, BUMP3_HEIGHT, 0.05, ROAD_HALF_WIDTH) for tc in BUMP3_LEFT_T]
    bumps += [("bump3_right", tc, BUMP3_LENGTH, BUMP3_HEIGHT, -ROAD_HALF_WIDTH, -0.05) for tc in BUMP3_RIGHT_T]
    for k, (kind, tc, L, h, lat_lo, lat_hi) in enumerate(bumps):
        tc += shift()
        h *= scale()
        c, v = path(tc)
        fields.append(_bump_field(f"quad_{kind}{k}", c, v, L, h, lat_lo, lat_hi))
        features.append({"name": kind, "t_centre": tc, "centre": [float(c[0]), float(c[1])],
                         "direction": [float(x) for x in v / np.linalg.norm(v)], "height_m": h, "length_m": L})
    end, _ = path(T_B + sum(d for d, _ in plan_segments()[0]))
    t = T._assemble("quad_rough", seed, boxes, fields, [], float(end[0]), features, [],
                    {"stair_levels_m": levels, "speed_m_s": SPEED})
    t.flat_margin = 0.0
    return t


def feature_windows(t: T.Terrain, path_times: np.ndarray, base_xy: np.ndarray, margin: float = 0.6) -> list:
    """(name, t_start, t_end) of each feature: the ticks where the planned base (base_xy, K x 2) is within
    ``margin`` plus the feature's half length of it (for plot shading)."""
    out = []
    for f in t.features:
        if f["name"] == "stairs":
            near = (base_xy[:, 0] > f["x_start"] - margin) & (base_xy[:, 0] < f["x_end"] + margin)
        else:
            near = np.linalg.norm(base_xy - np.asarray(f["centre"]), axis=1) < margin + f["length_m"] / 2
        if np.any(near):
            out.append((f["name"], float(path_times[near][0]), float(path_times[near][-1])))
    return out
