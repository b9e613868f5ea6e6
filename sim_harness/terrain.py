"""Rough terrains of thesis ch. 4.5 for MuJoCo (Fig. 4.4, 4.6, 4.8, 4.10), built in Python.

    t = terrain.build("towr_artificial", seed=None)      # None = the canonical layout
    MujocoRobot("towr_isir", terrain=t)                  # loads the MJCF with t's geoms inserted
    t.height(x, y)   ground height of the drivable surface (exact for the geometry built here)
    t.flat(x)        CoM forward position x is on a flat, level stretch >= FLAT_MARGIN from any feature
    t.squat_zones    [(x_start, x_end, clearance_z_rel)]: obstacles the planner knows (bar, desk)
    t.length         x where the course ends (the robot should stop there)
    t.features       [{"name", "x_start", "x_end"}] for plot shading

The controller is never told the terrain (contacts are estimated); only `squat_zones` are given to the
planner, as in the thesis ("only the door-like horizontal bar position is known").

Conventions. The robot starts at x = 0 facing +x on the floor plane (z = 0) of the robot MJCF; every
course keeps x in [-2, 0.9] free, so the stand keyframe is unchanged. The track is centred on y = 0:
the courses are sized for TowrISIR, whose wheel centres (x = +-WHEEL_X) and base collision box (half
length BASE_HALF_LENGTH) come from its robot.toml and MJCF (mujoco_robot.stand_geometry). Left = +y,
right = -y.

Geometry primitives, chosen so that `height()` is exact (tests compare it with mj_ray):
  * boxes rotated about y only (a pitch): the cross-section in the x-z plane is a rotated rectangle, so
    the upper envelope is the upper hull of its 4 corners (top face + at most one end face); height is
    the max over boxes covering (x, y) of that envelope, and of the floor (0). Ramps, bumps, hollows
    (cosine polylines, one box per segment), stairs, platforms and stones are such boxes;
  * MuJoCo heightfields, whose surface is the two triangles per cell that MuJoCo uses (diagonal from
    vertex (r, c) to (r + 1, c + 1); checked against mj_ray); the data are stored as float32, as MuJoCo
    does, so the interpolation is of the very same numbers.
Obstacles (door-like bars, posts, the desk) live in the static body "terrain_obstacles" so a ray cast
can exclude them (bodyexclude) and height() ignores them (they are not drivable).

All terrain geoms: friction "1 0.005 0.0001" and condim 3 (= the MJCF floor), contype = conaffinity = 1
(the wheels and the base box have contype 1, conaffinity 0, so they collide with every terrain geom),
group 2 (visible by default).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .mujoco_robot import stand_geometry

NAMES = ["flat", "towr_artificial", "towr_slopes3d", "towr_altitude", "towr_asymmetric"]

FRICTION = "1 0.005 0.0001"   # = the floor geom of robots/*/ *.xml
FLAT_MARGIN = 0.6             # flat(x): no feature within this distance of the CoM (> WHEEL_X + wheel radius)
TRACK_HALF_WIDTH = 1.0        # platforms / heightfields span |y| <= 1.0: wheels at |y| <= 0.275 leave
                              # 0.7 m each side for the lateral push (180 N x 0.2 s) and drift
POST_Y = 0.70                 # bar / desk supports: centre |y| = 0.70, half width 0.025 -> |y| in [0.675, 0.725]
CANONICAL_SEED = 2020         # internal RNG seed of the canonical (seed None) stones / bumps
# The base box top above the ground at the stand posture, rounded to the mm: squat_info's required
# squats are quoted against it (the planner uses the exact top, stand_geometry base height + half height).
BASE_TOP_NOMINAL = 0.541
_TOWR = stand_geometry("towr_isir")
WHEEL_X = _TOWR.wheel_x                  # wheel centres at x_base +- WHEEL_X (stand posture)
BASE_HALF_LENGTH = _TOWR.base_half_size[0]
# Obstacle undersides above the local ground. Deeper squats (0.08-0.12 m) would allow lower
# obstacles, but TowrISIR's legs (thigh up, shank down, knee above the hip) lower the base by at most
# ~0.075 m with the wheels kept under the hips (leg IK of sim_harness.course_planner.squat_height_table
# fails at 0.08 m; its table, and hence the planner, stops at 0.065 m, which includes a 0.015 m
# margin). So the bars and the desk ask for squats of 0.03-0.04 m, bump lift included (squat_info
# "required_squat_m", computed with the base pitched like its axles; "base_lift_level" is the lift of a
# level base): a collision without it.
BAR_CLEARANCE_ART = 0.53      # towr_artificial bar over a 3 cm bump: squat ~0.03 m (P-HQP hit its friction
                              # limits on 4.5 cm bumps at 1 m/s: the wheels are launched off the crest)
BAR_CLEARANCE_ALT = 0.51      # towr_altitude bar on the floor: squat 0.031 m
DESK_CLEARANCE = 0.53         # towr_altitude desk over a 3 cm bump: squat ~0.039 m (rigid lift 0.028),
                              # more than the bar, as in the thesis ("squats down more", stage 5)

_SURF = f'contype="1" conaffinity="1" condim="3" friction="{FRICTION}" group="2"'


# --------------------------------------------------------------------------------------- primitives
@dataclass
class Box:
    """Box rotated about world y by `pitch` (> 0: its local +x axis rises toward +x)."""
    name: str
    c: tuple[float, float, float]   # centre
    h: tuple[float, float, float]   # half sizes (local x, y, z)
    pitch: float = 0.0
    material: str = "terrain_ground"
    kind: str = "surface"            # surface (drivable) | obstacle | stone

    def corners_xz(self) -> np.ndarray:
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        u, n = np.array([cp, sp]), np.array([-sp, cp])   # local x, local z in the x-z plane
        c = np.array([self.c[0], self.c[2]])
        return np.array([c + a * self.h[0] * u + b * self.h[2] * n for a in (-1, 1) for b in (-1, 1)])

    def envelope(self) -> list[tuple[float, float, float, float]]:
        """Upper hull of the x-z cross-section: segments (xa, za, xb, zb), xa < xb."""
        pts = sorted(map(tuple, self.corners_xz()))
        hull: list[tuple[float, float]] = []
        for p in pts:   # monotone chain, upper hull (keep clockwise turns)
            while len(hull) >= 2:
                (x1, z1), (x2, z2) = hull[-2], hull[-1]
                if (x2 - x1) * (p[1] - z1) - (z2 - z1) * (p[0] - x1) >= 0:
                    hull.pop()
                else:
                    break
            hull.append(p)
        return [(a[0], a[1], b[0], b[1]) for a, b in zip(hull, hull[1:]) if b[0] - a[0] > 1e-12]

    def xml(self, rgba: str | None = None) -> str:
        # MuJoCo quat (w, x, y, z) of a rotation by phi about +y maps local +x to (cos phi, 0, -sin phi):
        # phi = -pitch makes local +x rise toward +x
        phi = -self.pitch
        q = f"{math.cos(phi / 2):.17g} 0 {math.sin(phi / 2):.17g} 0"
        return (f'<geom name="{self.name}" type="box" pos="{self.c[0]:.17g} {self.c[1]:.17g} {self.c[2]:.17g}" '
                f'size="{self.h[0]:.17g} {self.h[1]:.17g} {self.h[2]:.17g}" quat="{q}" '
                f'material="{self.material}" {_SURF}/>')

    @property
    def y_range(self) -> tuple[float, float]:
        return self.c[1] - self.h[1], self.c[1] + self.h[1]


def slab(name, x0, x1, z_top, y0=-TRACK_HALF_WIDTH, y1=TRACK_HALF_WIDTH, z_bot=-0.05, **kw) -> Box:
    """Axis-aligned box with its top face at z_top over x in [x0, x1], y in [y0, y1]."""
    return Box(name, ((x0 + x1) / 2, (y0 + y1) / 2, (z_top + z_bot) / 2),
               ((x1 - x0) / 2, (y1 - y0) / 2, (z_top - z_bot) / 2), 0.0, **kw)


def segment(name, x0, z0, x1, z1, y0=-TRACK_HALF_WIDTH, y1=TRACK_HALF_WIDTH, thickness=None, **kw) -> Box:
    """Box whose top face runs from (x0, z0) to (x1, z1) (any slope); flat -> slab down to z = -0.05."""
    if abs(z1 - z0) < 1e-15:
        if thickness is None:
            return slab(name, x0, x1, z0, y0, y1, **kw)
        return slab(name, x0, x1, z0, y0, y1, z_bot=z0 - thickness, **kw)
    th = math.atan2(z1 - z0, x1 - x0)
    L = math.hypot(x1 - x0, z1 - z0)
    # thick enough that the bottom edge is under the floor (nothing hangs in the air, for the video)
    T = thickness if thickness is not None else max(z0, z1) + 0.05
    n = np.array([-math.sin(th), math.cos(th)])
    mx, mz = np.array([(x0 + x1) / 2, (z0 + z1) / 2]) - T / 2 * n
    return Box(name, (float(mx), (y0 + y1) / 2, float(mz)), (L / 2, (y1 - y0) / 2, T / 2), th, **kw)


@dataclass
class HField:
    """MuJoCo heightfield over x in [x0, x1], y in [y0, y1]; z (nrow x ncol, rows along y from y0,
    columns along x from x0) in metres above z_base, z >= 0, max(z) > 0."""
    name: str
    x0: float
    x1: float
    y0: float
    y1: float
    z: np.ndarray
    z_base: float = 0.0

    def __post_init__(self):
        z = np.asarray(self.z, float)
        self.elev = float(z.max())
        # what MuJoCo stores: float32 data normalised to [0, 1] (ours already spans [0, 1] exactly)
        self.data = (np.clip(z, 0.0, None) / self.elev).astype(np.float32)
        self.data[np.unravel_index(np.argmax(z), z.shape)] = np.float32(1.0)
        self.data[np.unravel_index(np.argmin(z), z.shape)] = np.float32(0.0)
        self.nrow, self.ncol = self.data.shape

    def asset_xml(self) -> str:
        # the elevation attribute lists rows from the +y edge down (image order): flip
        vals = " ".join(repr(float(v)) for v in self.data[::-1].ravel())
        rx, ry = (self.x1 - self.x0) / 2, (self.y1 - self.y0) / 2
        return (f'<hfield name="{self.name}" nrow="{self.nrow}" ncol="{self.ncol}" '
                f'size="{rx:.17g} {ry:.17g} {self.elev:.17g} 0.1" elevation="{vals}"/>')

    def geom_xml(self) -> str:
        cx, cy = (self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2
        return (f'<geom name="{self.name}" type="hfield" hfield="{self.name}" pos="{cx:.17g} {cy:.17g} '
                f'{self.z_base:.17g}" material="terrain_hfield" {_SURF}/>')

    def top(self, x: float, y: float) -> float:
        if not (self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1):
            return -math.inf
        u = (x - self.x0) / (self.x1 - self.x0) * (self.ncol - 1)
        v = (y - self.y0) / (self.y1 - self.y0) * (self.nrow - 1)
        c, r = min(int(u), self.ncol - 2), min(int(v), self.nrow - 2)
        fu, fv = u - c, v - r
        H = self.data.astype(float) * self.elev
        h00, h10, h01, h11 = H[r, c], H[r, c + 1], H[r + 1, c], H[r + 1, c + 1]
        if fu >= fv:   # triangle (r,c) (r,c+1) (r+1,c+1)
            z = h00 + fu * (h10 - h00) + fv * (h11 - h10)
        else:          # triangle (r,c) (r+1,c) (r+1,c+1)
            z = h00 + fv * (h01 - h00) + fu * (h11 - h01)
        return self.z_base + z

    def max_slope_deg(self, y_lo=-math.inf, y_hi=math.inf) -> float:
        """Steepest triangle of the cells whose y range lies in [y_lo, y_hi]."""
        H = self.data.astype(float) * self.elev
        dx = (self.x1 - self.x0) / (self.ncol - 1)
        dy = (self.y1 - self.y0) / (self.nrow - 1)
        ys = self.y0 + dy * np.arange(self.nrow)
        rows = [r for r in range(self.nrow - 1) if ys[r] >= y_lo - 1e-9 and ys[r + 1] <= y_hi + 1e-9]
        best = 0.0
        for r in rows:
            a, b, c_, d = H[r, :-1], H[r, 1:], H[r + 1, :-1], H[r + 1, 1:]
            g1 = np.hypot((b - a) / dx, (d - b) / dy)   # lower triangle
            g2 = np.hypot((d - c_) / dx, (c_ - a) / dy)  # upper triangle
            best = max(best, float(np.max(g1)), float(np.max(g2)))
        return math.degrees(math.atan(best))


# --------------------------------------------------------------------------------------- terrain
@dataclass
class Terrain:
    name: str
    seed: int | None
    assets_xml: str
    worldbody_xml: str
    squat_zones: list[tuple[float, float, float]]
    length: float
    features: list[dict]
    boxes: list[Box] = field(default_factory=list)
    hfields: list[HField] = field(default_factory=list)
    squat_info: list[dict] = field(default_factory=list)   # per zone: name, underside_z, ground_z, ...
    stones: list[dict] = field(default_factory=list)        # per stone: name, x0, x1, y0, y1, rise, limit
    params: dict = field(default_factory=dict)              # the dimensions used (after seeded jitter)
    flat_margin: float = FLAT_MARGIN
    extra_qpos: tuple = ()       # qpos0 of the joints worldbody_xml adds (a door hinge), appended to keyframes

    def __post_init__(self):
        segs = []
        for b in self.boxes:
            if b.kind == "obstacle":
                continue
            y0, y1 = b.y_range
            for xa, za, xb, zb in b.envelope():
                segs.append((y0, y1, xa, za, xb, zb))
        self._segs = np.array(segs, float).reshape(-1, 6)

    def height(self, x: float, y: float) -> float:
        """Ground height of the drivable surface at (x, y) (floor z = 0 where nothing is built)."""
        z = 0.0
        S = self._segs
        if S.size:
            m = (S[:, 0] <= y) & (y <= S[:, 1]) & (S[:, 2] <= x) & (x <= S[:, 4])
            if np.any(m):
                s = S[m]
                zz = s[:, 3] + (x - s[:, 2]) * (s[:, 5] - s[:, 3]) / (s[:, 4] - s[:, 2])
                z = max(z, float(np.max(zz)))
        for hf in self.hfields:
            z = max(z, hf.top(x, y))
        return z

    def flat(self, x: float) -> bool:
        """The CoM forward position x is on a flat, level stretch at least flat_margin from any feature."""
        m = self.flat_margin
        return all(f["x_end"] < x - m or f["x_start"] > x + m for f in self.features)

    def __repr__(self) -> str:
        return (f"Terrain({self.name!r}, seed={self.seed}, length={self.length}, "
                f"features={[f['name'] for f in self.features]})")


def _assets() -> str:
    return ('<texture name="terrain_tex" type="2d" builtin="checker" rgb1="0.55 0.52 0.45" '
            'rgb2="0.62 0.6 0.53" width="256" height="256"/>'
            '<material name="terrain_ground" texture="terrain_tex" texrepeat="2 2" texuniform="true"/>'
            '<material name="terrain_stone" rgba="0.45 0.4 0.35 1"/>'
            '<material name="terrain_stone2" rgba="0.6 0.55 0.48 1"/>'
            '<material name="terrain_obstacle" rgba="0.85 0.55 0.1 1"/>'
            '<texture name="terrain_htex" type="2d" builtin="checker" rgb1="0.4 0.5 0.35" '
            'rgb2="0.5 0.6 0.42" width="256" height="256"/>'
            '<material name="terrain_hfield" texture="terrain_htex" texrepeat="8 8" texuniform="true"/>')


def _assemble(name, seed, boxes, hfields, squat_info, length, features, stones, params) -> Terrain:
    surf = [b.xml() for b in boxes if b.kind != "obstacle"]
    obst = [b.xml() for b in boxes if b.kind == "obstacle"]
    wb = "".join(hf.geom_xml() for hf in hfields) + "".join(surf)
    if obst:
        wb += '<body name="terrain_obstacles">' + "".join(obst) + "</body>"
    assets = _assets() + "".join(hf.asset_xml() for hf in hfields)
    zones = [(z["x_start"], z["x_end"], z["clearance_z_rel"]) for z in squat_info]
    t = Terrain(name, seed, assets, wb, zones, length, features, boxes, hfields, squat_info, stones, params)
    for z in squat_info:
        z.update(_squat_need(t, z))
    return t


def _squat_need(t: Terrain, z: dict) -> dict:
    """How far the base top must come down under obstacle z. The base rides on its wheels (both tracks,
    y = +-0.25, averaged): base_lift_level = the highest mean wheel height (a level base) while the base
    box overlaps the obstacle, base_lift_rigid = the highest point of the base top under the obstacle
    with the base pitched like its axles (rigid legs: the front wheels on a bump lift the nose);
    required_squat_m = 0.541 (nominal top) + base_lift_rigid - clearance (no margin)."""
    def wheels(xw):
        return 0.5 * (t.height(xw, 0.25) + t.height(xw, -0.25))
    rigid = level = -math.inf
    for xb in np.linspace(z["x_start"] - BASE_HALF_LENGTH, z["x_end"] + BASE_HALF_LENGTH, 240):
        hf, hr = wheels(xb + WHEEL_X), wheels(xb - WHEEL_X)
        lo, hi = max(z["x_start"], xb - BASE_HALF_LENGTH), min(z["x_end"], xb + BASE_HALF_LENGTH)
        if lo > hi:
            continue
        level = max(level, 0.5 * (hf + hr))
        for x in (lo, hi):
            rigid = max(rigid, 0.5 * (hf + hr) + (x - xb) * (hf - hr) / (2 * WHEEL_X))
    return {"base_lift_level": float(level - z["ground_z"]), "base_lift_rigid": float(rigid - z["ground_z"]),
            "required_squat_m": float(BASE_TOP_NOMINAL + rigid - z["ground_z"] - z["clearance_z_rel"])}


def _rng(seed):
    return np.random.default_rng(CANONICAL_SEED if seed is None else seed)


def _jit(rng, seed, amp):
    """Uniform jitter in [-amp, amp] for a seeded build, 0 for the canonical one (rng still advances)."""
    r = float(rng.uniform(-amp, amp))
    return 0.0 if seed is None else r


def _cosine(x0, L, z_base, amp, n) -> list[tuple[float, float]]:
    """Polyline of z_base + amp (1 - cos(2 pi s / L)) / 2 over [x0, x0 + L] (amp < 0: a hollow)."""
    return [(x0 + L * i / n, z_base + amp * (1 - math.cos(2 * math.pi * i / n)) / 2) for i in range(n + 1)]


def _profile(prefix, pts, **kw) -> list[Box]:
    """One box per polyline segment; two consecutive points at the same x are a vertical step."""
    out = []
    for i, ((xa, za), (xb, zb)) in enumerate(zip(pts, pts[1:])):
        if xb - xa > 1e-12:
            out.append(segment(f"{prefix}_{i}", xa, za, xb, zb, **kw))
    return out


def _steps(pts, x, h, t, n) -> float:
    """Append n vertical steps of height h (< 0: down) at x, x + t, ..., x + (n - 1) t to the polyline
    `pts` (whose last point is (x, z)); returns the x of the last step. The caller adds the next point."""
    z = pts[-1][1]
    for i in range(n):
        xi = x + i * t
        if i:
            pts.append((xi, z))
        z += h
        pts.append((xi, z))
    return x + (n - 1) * t


def _stone_rows(rng, seed) -> list[tuple[float, float]]:
    # 5 rows 0.3 m wide: the wheels (|y| 0.225..0.275) run in the middle of rows +-[0.15, 0.45], so
    # left and right wheels meet different stones; a seed shifts the row boundaries by up to 4 cm.
    edges = np.array([-0.75, -0.45, -0.15, 0.15, 0.45, 0.75])
    edges = edges + np.array([_jit(rng, seed, 0.04) for _ in edges]) * np.array([0, 1, 1, 1, 1, 0])
    return list(zip(edges[:-1], edges[1:]))


STONE_SEGMENTS = 8    # a stone is a cosine bump (8 boxes): flat rounded stones. Stones with vertical
                      # 2 cm edges, or with 1:3 / 1:6 straight chamfers, launched the wheels at 1 m/s at
                      # every kink (3-11 ticks off the ground, 150-340 ticks over the field): the torque
                      # controller models no terrain, so only a smooth profile keeps the tyres down


def _stone_field(prefix, rng, seed, x0, x1, z0, slope, rise_lo, rise_hi) -> tuple[list[Box], list[dict]]:
    """Stones over x in [x0, x1] on the base surface z = z0 + slope (x - x0): 0.3-0.6 m long per row,
    each a cosine bump rising `rise` in [rise_lo, rise_hi] above the base (vertical offset), one after
    the other; its own slope pi rise / L is kept <= 10 deg."""
    boxes, info = [], []
    base = lambda x: z0 + slope * (x - x0)   # noqa: E731
    for j, (ya, yb) in enumerate(_stone_rows(rng, seed)):
        xa = x0
        k = 0
        while xa < x1 - 1e-9:
            L = float(rng.uniform(0.3, 0.6))
            xb = min(xa + L, x1)
            if x1 - xb < 0.15:     # no sliver at the end of a row
                xb = x1
            # at most 10 deg of the stone's own slope (pi rise / L), also for the shorter last stone
            rise = min(float(rng.uniform(rise_lo, rise_hi)), (xb - xa) * math.tan(math.radians(10.0)) / math.pi)
            nm = f"{prefix}_{j}_{k}"
            mat = "terrain_stone" if (j + k) % 2 else "terrain_stone2"
            pts = [(x, z + base(x)) for x, z in _cosine(xa, xb - xa, 0.0, rise, STONE_SEGMENTS)]
            for p, ((pa, za), (pb, zb)) in enumerate(zip(pts, pts[1:])):
                # thickness: reaches 2 cm into the base surface (no gap under the stone)
                boxes.append(segment(f"{nm}_{p}", pa, za, pb, zb, ya, yb, thickness=rise + 0.02,
                                     material=mat, kind="stone"))
            info.append({"name": nm, "x0": xa, "x1": xb, "y0": ya, "y1": yb, "rise": rise,
                         "base_z0": z0, "base_slope": slope, "field_x0": x0, "limit": rise_hi})
            xa = xb
            k += 1
    return boxes, info


def _bar(prefix, x, ground_z, clearance) -> tuple[list[Box], dict]:
    """Door-like horizontal bar: 5 cm x 5 cm section along y over |y| <= 0.725, underside `clearance`
    above ground_z, on two posts at |y| = POST_Y (outside the track)."""
    under = ground_z + clearance
    hb = 0.025
    boxes = [Box(f"{prefix}_bar", (x, 0.0, under + hb), (hb, POST_Y + hb, hb), 0.0, "terrain_obstacle", "obstacle")]
    for s, side in ((1, "l"), (-1, "r")):
        boxes.append(Box(f"{prefix}_post_{side}", (x, s * POST_Y, (ground_z + under) / 2),
                         (hb, hb, (under - ground_z) / 2), 0.0, "terrain_obstacle", "obstacle"))
    info = {"name": prefix, "x_start": x - hb, "x_end": x + hb, "clearance_z_rel": clearance,
            "underside_z": under, "ground_z": ground_z,
            "required_squat_m": None}
    return boxes, info


def _desk(prefix, x0, x1, ground_z, clearance) -> tuple[list[Box], dict]:
    """Desk: a 4 cm top over x in [x0, x1], |y| <= 0.725, underside `clearance` above ground_z, four legs
    at |y| = POST_Y."""
    under = ground_z + clearance
    boxes = [Box(f"{prefix}_top", ((x0 + x1) / 2, 0.0, under + 0.02), ((x1 - x0) / 2, POST_Y + 0.025, 0.02),
                 0.0, "terrain_obstacle", "obstacle")]
    for xl in (x0 + 0.025, x1 - 0.025):
        for s, side in ((1, "l"), (-1, "r")):
            boxes.append(Box(f"{prefix}_leg_{side}{len(boxes)}", (xl, s * POST_Y, (ground_z + under) / 2),
                             (0.025, 0.025, (under - ground_z) / 2), 0.0, "terrain_obstacle", "obstacle"))
    info = {"name": prefix, "x_start": x0, "x_end": x1, "clearance_z_rel": clearance,
            "underside_z": under, "ground_z": ground_z,
            "required_squat_m": None}
    return boxes, info


# --------------------------------------------------------------------------------------- courses
def _flat(seed) -> Terrain:
    return _assemble("flat", seed, [], [], [], 6.0, [], [], {})


LANDING = 1.4   # m between the last rise and the first drop of a stair (artificial course)


def _artificial(seed) -> Terrain:
    """Fig. 4.4: a 15.2 m platform, 0.15 m high, with ramps up to it and down from it, carrying
    (stage 2) a bump under a door-like bar, (3) a stone field, (4) a continuous hollow, (5, 6) two kinds
    of stairs. Robot starts on the floor at x = 0 (the keyframe stays valid); ~1 m/s from t ~ 1 s."""
    rng = _rng(seed)
    j = lambda a: _jit(rng, seed, a)   # noqa: E731
    P = 0.15                        # thesis platform height
    x_up = 0.9                      # ramp foot: front wheels (x = WHEEL_X + r) clear of it at the start
    ramp = 1.0                      # 0.15 over 1.0 m = 8.5 deg (<= 12 deg, rollable at 1 m/s)
    x_top0 = x_up + ramp            # 1.9: platform top starts
    x_top1 = x_top0 + 15.2          # 17.1: the thesis' 15.2 m platform (top length)
    # stage 2: cosine bump 3 cm x 1.0 m (max slope 5.4 deg), the bar above its crest
    bump_x0, bump_L, bump_h = 3.0 + j(0.1), 1.0, 0.03 + j(0.003)
    bar_x = bump_x0 + bump_L / 2
    # bar underside BAR_CLEARANCE_ART above the platform: the base top (0.541 nominal) must drop by
    # 0.541 - 0.54 plus the lift the bump gives the base while the front axle is on it (thesis stage 2);
    # a seed only raises it (<= 1 cm) so the squat stays within the legs' reach
    bar_clear = BAR_CLEARANCE_ART + abs(j(0.01))
    # stage 3: stones over 5.5..8.0 (the CoM is at ~7.5 m at t = 9 s, the push); rise 2..20 mm above
    # the platform, so stones differ by <= 2 cm from each other and from the platform (thesis: 0.02 max)
    st_x0, st_x1 = 5.5 + j(0.1), 8.0 + j(0.1)
    # stage 4: cosine hollow 6.5 cm deep over 1.5 m (max slope 7.8 deg)
    ho_x0, ho_L, ho_d = 8.4 + j(0.1), 1.5, 0.065 + j(0.015)
    # stage 5: short stairs: 3 steps of 1.5 cm (r / 5) every 0.3 m up, a LANDING, 3 down. Vertical
    # edges (the thesis' discontinuous stairs); low enough that a wheel the controller knows nothing of
    # climbs them at the 1 m/s the scenario climbs at (course_planner.SLOW_SPEED is for the drops)
    sa_x0, sa_h, sa_t = 10.4 + j(0.05), 0.015 + j(0.002), 0.3
    # stage 6: long stairs: 2 steps of 2 cm every 0.5 m up, a LANDING, 2 down
    sb_x0, sb_h, sb_t = 14.5 + j(0.05), 0.02 - abs(j(0.002)), 0.5
    x_end = x_top1 + ramp            # 18.1: back on the floor
    length = x_end + 1.4             # 19.5: stop on the floor, CoM >= FLAT_MARGIN past the ramp foot

    pts = [(x_up, 0.0), (x_top0, P), (bump_x0, P)]
    pts += _cosine(bump_x0, bump_L, P, bump_h, 12)[1:]
    pts += [(ho_x0, P)] + _cosine(ho_x0, ho_L, P, -ho_d, 16)[1:]
    pts.append((sa_x0, P))
    sa_up = _steps(pts, sa_x0, sa_h, sa_t, 3)          # rises at 10.4, 10.7, 11.0
    # landings of 1.4 m: both axles (0.91 m apart) are on it, and the robot has slowed for the drops
    # (course_planner.SLOW_SPEED), before the first drop
    pts.append((sa_up + LANDING, P + 3 * sa_h))
    sa_x1 = _steps(pts, sa_up + LANDING, -sa_h, sa_t, 3)   # drops at 12.4, 12.7, 13.0
    pts.append((sb_x0, P))
    sb_up = _steps(pts, sb_x0, sb_h, sb_t, 2)          # rises at 14.5, 15.0
    pts.append((sb_up + LANDING, P + 2 * sb_h))
    sb_x1 = _steps(pts, sb_up + LANDING, -sb_h, sb_t, 2)   # drops at 16.4, 16.9
    pts += [(x_top1, P), (x_end, 0.0)]
    boxes = _profile("terrain_art", pts)
    st_boxes, stones = _stone_field("terrain_stone", rng, seed, st_x0, st_x1, P, 0.0, 0.002, 0.02)
    bar_boxes, bar = _bar("terrain_door", bar_x, P, bar_clear)
    feats = [
        {"name": "ramp up", "x_start": x_up, "x_end": x_top0},
        {"name": "bump + bar", "x_start": bump_x0, "x_end": bump_x0 + bump_L},
        {"name": "stones", "x_start": st_x0, "x_end": st_x1},
        {"name": "hollow", "x_start": ho_x0, "x_end": ho_x0 + ho_L},
        {"name": "short stairs up", "x_start": sa_x0, "x_end": sa_up},
        {"name": "short stairs down", "x_start": sa_up + LANDING, "x_end": sa_x1},
        {"name": "long stairs up", "x_start": sb_x0, "x_end": sb_up},
        {"name": "long stairs down", "x_start": sb_up + LANDING, "x_end": sb_x1},
        {"name": "ramp down", "x_start": x_top1, "x_end": x_end},
    ]
    params = dict(platform_height=P, platform_x=(x_top0, x_top1), ramp_len=ramp, bump=(bump_x0, bump_L, bump_h),
                  bar_x=bar_x, bar_clearance=bar_clear, stones_x=(st_x0, st_x1), stone_rise_max=0.02,
                  hollow=(ho_x0, ho_L, ho_d), stairs_short=(sa_x0, sa_h, sa_t, 3), stairs_long=(sb_x0, sb_h, sb_t, 2))
    return _assemble("towr_artificial", seed, boxes + st_boxes + bar_boxes, [], [bar], length, feats, stones, params)


def _slopes3d(seed) -> Terrain:
    """Fig. 4.6: continuous 3-D terrain of slopes up and down (heightfield 14 m x 3 m, 5 cm x 10 cm
    cells), varying laterally; slopes <= 12 deg on the track (the tests check the triangles)."""
    rng = _rng(seed)
    j = lambda a: _jit(rng, seed, a)   # noqa: E731
    x0, x1, y0, y1 = 1.0, 15.0, -1.5, 1.5
    dx, dy = 0.05, 0.1
    xs = np.linspace(x0, x1, int(round((x1 - x0) / dx)) + 1)
    ys = np.linspace(y0, y1, int(round((y1 - y0) / dy)) + 1)
    # centre-line knots (x, z): up 8.5 deg, down 9.5, up 10, down 8.5 ... the thesis robot runs down a
    # slope, prepares and climbs up (Fig. 4.6 b-d); a seed moves knots by 0.15 m and heights by 4 cm
    knots = [(x0, 0.0), (2.0, 0.0), (4.0, 0.30), (5.0, 0.30), (6.5, 0.05), (7.5, 0.05), (9.5, 0.40),
             (10.5, 0.40), (12.5, 0.10), (13.5, 0.10), (14.3, 0.0), (x1, 0.0)]
    knots = [(kx + (j(0.15) if 0 < i < len(knots) - 2 else 0.0),
              kz + (j(0.04) if 1 < i < len(knots) - 2 else 0.0)) for i, (kx, kz) in enumerate(knots)]
    zc = np.interp(xs, [k[0] for k in knots], [k[1] for k in knots])
    # round the knots: moving average over 0.6 m (keeps the gradients, smooths the corners)
    w = int(round(0.6 / dx)) | 1
    zc = np.convolve(np.pad(zc, w // 2, mode="edge"), np.ones(w) / w, mode="valid")
    # taper: 0 at both ends (continuous with the floor), 1 from 1 m inside
    taper = np.clip(np.minimum(xs - x0, x1 - xs) / 1.0, 0.0, 1.0)
    taper = taper * taper * (3 - 2 * taper)
    # lateral gradient: 0.06 sin(...) (<= 3.4 deg), phase and wavelength seeded
    lam, ph = 5.0 + j(1.0), float(rng.uniform(0, 2 * np.pi)) if seed is not None else 0.7
    g_lat = 0.06 * np.sin(2 * np.pi * (xs - x0) / lam + ph)
    # small bumps: 14 Gaussian bumps, +-2 cm, sigma 0.35-0.6 m (slope each <= ~2 deg)
    X, Y = np.meshgrid(xs, ys)
    Z = zc[None, :] + g_lat[None, :] * Y
    for _ in range(14):
        bx, by = rng.uniform(x0 + 1.0, x1 - 1.0), rng.uniform(-1.2, 1.2)
        a, s = rng.uniform(-0.02, 0.02), rng.uniform(0.35, 0.6)
        Z = Z + a * np.exp(-((X - bx) ** 2 + (Y - by) ** 2) / (2 * s * s))
    Z = np.clip(Z * taper[None, :], 0.0, None)
    Z[0, 0] = 0.0
    hf = HField("terrain_slopes", x0, x1, y0, y1, Z)
    # guarantee the 12 deg bound (a seed may stack a bump on the steepest knot): scale to <= 11.5 deg
    steep = math.tan(math.radians(hf.max_slope_deg()))
    if steep > math.tan(math.radians(11.5)):
        hf = HField("terrain_slopes", x0, x1, y0, y1, Z * math.tan(math.radians(11.5)) / steep)
    feats = [{"name": "3-D slopes", "x_start": x0, "x_end": x1}]
    params = dict(hfield_x=(x0, x1), hfield_y=(y0, y1), cell=(dx, dy), knots=knots, lateral_wavelength=lam)
    return _assemble("towr_slopes3d", seed, [], [hf], [], x1 + 1.0, feats, [], params)


def _altitude(seed) -> Terrain:
    """Fig. 4.8: 0.8 m altitude difference, read as: the floor (start) -> up 0.8 m -> back down to the
    floor (stop). The 0.8 m climb = a 10 deg slope with stones (0.74 m) + a stair of 3 x 2 cm; at the top
    a desk with a bump under it; then the mirror: a stair down and a slope down with stones. A door-like
    bar on the floor before the slope (thesis stage 2)."""
    rng = _rng(seed)
    j = lambda a: _jit(rng, seed, a)   # noqa: E731
    top = 0.80                      # thesis: max altitude difference 0.8 m
    st_h, st_n, st_t = 0.02, 3, 0.4  # stairs: 3 steps of 2 cm (r / 4) with 0.4 m treads
    z_land = top - st_n * st_h      # 0.68: the slopes' rise
    sl = math.radians(10.0 + j(1.5))  # slope angle (<= 12 deg)
    sl_len = z_land / math.tan(sl)  # ~3.86 m
    bar_x = 2.0 + j(0.1)            # stage 2 bar on the floor
    bar_clear = BAR_CLEARANCE_ALT + abs(j(0.01))
    s1_x0 = 3.0 + j(0.1)            # slope up
    s1_x1 = s1_x0 + sl_len
    land = 0.75                     # landings between slopes and stairs: > the half wheelbase WHEEL_X
    up_x0 = s1_x1 + land
    top_x0 = up_x0 + (st_n - 1) * st_t  # last rise: the top level starts
    # stage 5: desk 1.2 m deep (> the 0.76 m base: the robot stays squatted under it) with a cosine bump
    # of 3 cm x 0.8 m under it (< the 0.91 m wheelbase: one axle on it at a time); underside
    # DESK_CLEARANCE above the top: the deepest squat of the course (bump lift included)
    desk_x0 = top_x0 + 1.8 + j(0.1)   # the squat (entered over 1 m) starts after the rear wheels leave the stair
    desk_L, desk_clear = 1.2, DESK_CLEARANCE + abs(j(0.005))
    bump_x0, bump_L, bump_h = desk_x0 + 0.2, 0.8, 0.03 + j(0.005)
    top_x1 = desk_x0 + desk_L + 1.3
    s2_x0 = top_x1 + (st_n - 1) * st_t + land
    s2_x1 = s2_x0 + sl_len
    length = s2_x1 + 1.6             # stop on the floor (stage 8)
    pts = [(s1_x0, 0.0), (s1_x1, z_land), (up_x0, z_land)]
    _steps(pts, up_x0, st_h, st_t, st_n)
    pts.append((bump_x0, top))
    pts += _cosine(bump_x0, bump_L, top, bump_h, 10)[1:]
    pts.append((top_x1, top))
    dn_x1 = _steps(pts, top_x1, -st_h, st_t, st_n)
    pts += [(s2_x0, z_land), (s2_x1, 0.0)]
    boxes = _profile("terrain_alt", pts)
    # stones on both slopes: rise 2..10 mm above the slope (thesis: 0.01 m max), 0.3 m margin at the ends
    tn = math.tan(sl)
    sb1, si1 = _stone_field("terrain_stone_up", rng, seed, s1_x0 + 0.3, s1_x1 - 0.3, 0.3 * tn, tn, 0.002, 0.01)
    sb2, si2 = _stone_field("terrain_stone_dn", rng, seed, s2_x0 + 0.3, s2_x1 - 0.3, z_land - 0.3 * tn, -tn,
                            0.002, 0.01)
    bar_boxes, bar = _bar("terrain_door", bar_x, 0.0, bar_clear)
    desk_boxes, desk = _desk("terrain_desk", desk_x0, desk_x0 + desk_L, top, desk_clear)
    feats = [
        {"name": "bar", "x_start": bar["x_start"], "x_end": bar["x_end"]},
        {"name": "slope up + stones", "x_start": s1_x0, "x_end": s1_x1},
        {"name": "stair up", "x_start": up_x0, "x_end": top_x0},
        {"name": "desk + bump", "x_start": desk_x0, "x_end": desk_x0 + desk_L},
        {"name": "stair down", "x_start": top_x1, "x_end": dn_x1},
        {"name": "slope down + stones", "x_start": s2_x0, "x_end": s2_x1},
    ]
    params = dict(top=top, slope_deg=math.degrees(sl), slope_len=sl_len, stairs=(st_n, st_h, st_t),
                  bar_x=bar_x, bar_clearance=bar_clear, desk=(desk_x0, desk_L, desk_clear),
                  bump=(bump_x0, bump_L, bump_h), stone_rise_max=0.01)
    return _assemble("towr_altitude", seed, boxes + sb1 + sb2 + bar_boxes + desk_boxes, [], [bar, desk],
                     length, feats, si1 + si2, params)


def _asymmetric(seed) -> Terrain:
    """Fig. 4.10: (1) a slope rising forward and sideways, left edge 0.3 m above the right edge over its
    2 m width; (2) a 0.2 m platform under the right half of the track only, with ramps.

    (1) is a heightfield over x in [1, 8], |y| <= 1: an entry (2.5 m) whose surface z = s (0.15 + 0.15 y)
    with s = 0 -> 1 rises forward and twists sideways (steepest 11 deg at the left edge), a 2 m tilted
    stretch z = 0.15 + 0.15 y (right edge y = -1 at 0, left edge y = +1 at 0.3, 8.5 deg sideways; the
    wheels see 0.15 +- 0.0375), then the mirror exit (2.5 m). (2) is a platform over y in [-1, 0] (right
    wheels at y = -0.25 on it, left wheels at +0.25 on the floor), 0.2 m high, 2 m long, with 1.5 m ramps
    (7.6 deg) so the wheels roll onto it and off it."""
    rng = _rng(seed)
    j = lambda a: _jit(rng, seed, a)   # noqa: E731
    x0, L_in, L_mid = 1.0 + j(0.1), 2.5, 2.0 + j(0.3)
    x1 = x0 + 2 * L_in + L_mid
    W, lat = 1.0, 0.30              # thesis: left edge 0.3 m higher than the right edge
    dx, dy = 0.05, 0.1
    xs = np.linspace(x0, x1, int(round((x1 - x0) / dx)) + 1)
    xs[-1] = x1
    ys = np.linspace(-W, W, int(round(2 * W / dy)) + 1)
    s = np.clip(np.minimum(xs - x0, x1 - xs) / L_in, 0.0, 1.0)
    Z = s[None, :] * (lat / 2 + lat / (2 * W) * ys[:, None])
    hf = HField("terrain_asym_slope", x0, x1, -W, W, Z)
    p_h = 0.20                      # thesis: platform height 0.2 m
    p_ramp, p_len = 1.5, 2.0 + j(0.3)
    p_x0 = x1 + 1.5 + j(0.2)        # floor between (1) and (2): the robot levels out again
    py0, py1 = -W, 0.0              # right half of the road only
    pts = [(p_x0, 0.0), (p_x0 + p_ramp, p_h), (p_x0 + p_ramp + p_len, p_h), (p_x0 + 2 * p_ramp + p_len, 0.0)]
    boxes = _profile("terrain_asym_plat", pts, y0=py0, y1=py1)
    p_x1 = pts[-1][0]
    length = p_x1 + 1.5
    feats = [{"name": "forward + lateral slope", "x_start": x0, "x_end": x1},
             {"name": "right-half platform", "x_start": p_x0, "x_end": p_x1}]
    params = dict(slope_x=(x0, x1), slope_entry=L_in, slope_mid=(x0 + L_in, x0 + L_in + L_mid), slope_width=2 * W,
                  lateral_rise=lat, platform=(p_x0, p_ramp, p_len, p_h), platform_y=(py0, py1))
    return _assemble("towr_asymmetric", seed, boxes, [hf], [], length, feats, [], params)


_BUILDERS = {"flat": _flat, "towr_artificial": _artificial, "towr_slopes3d": _slopes3d,
             "towr_altitude": _altitude, "towr_asymmetric": _asymmetric}


def build(name: str, seed: int | None = None) -> Terrain:
    """Terrain `name` (see NAMES); seed None = the canonical layout, an int = seeded stones, heightfield
    details and small dimension jitter (same seed, same terrain)."""
    try:
        fn = _BUILDERS[name]
    except KeyError:
        raise ValueError(f"unknown terrain {name!r} (one of {', '.join(NAMES)})") from None
    return fn(None if seed is None else int(seed))
