"""The one description of the C interface between the runtime, the generated step and Python.

Every struct passed across ``runtime_c`` / ``NAME_wbc_step.c`` / ctypes, the enums, the ``WBC_MAX_*``
limits and the order of the 17 outputs of ``NAME_wbc_kernels`` are written here once. From this module
come:

- ``runtime_c/include/wbc_abi.h``      the C declarations (``render_header``), included by wbc_tick.h
- ``runtime_c/tests/abi_layout.c``     a program printing sizeof/offsetof of every field (``render_layout_program``)
- ``docs/abi.md``                      the reference table (``render_markdown``)
- the ctypes mirrors                   (``ctypes_struct``), used by the harness
- the generated config initializers    (designated, from ``CONFIG`` and manifest.json)
- the gains robot.toml accepts         (``gain_sizes``)

``python -m codegen.abi --write`` rewrites the three files; ``tests/generator/test_abi.py`` fails when one of them
differs from this description or when the compiled C layout differs from the ctypes mirror. Adding a
gain: one ``Field(..., gain=True)`` in ``CONFIG``, then ``python -m codegen.abi --write`` and a
regeneration of the robots.
"""
from __future__ import annotations

import argparse
import ctypes as ct
import os
import re
from dataclasses import dataclass

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEADER_PATH = os.path.join("runtime_c", "include", "wbc_abi.h")
LAYOUT_PATH = os.path.join("runtime_c", "tests", "abi_layout.c")
MARKDOWN_PATH = os.path.join("docs", "abi.md")


@dataclass(frozen=True)
class Constant:
    name: str
    value: str          # a C expression of integers and earlier constants
    doc: str


@dataclass(frozen=True)
class Member:
    name: str
    value: int
    doc: str = ""
    key: str = ""       # the name robot.toml / the command line use ("" when none)


@dataclass(frozen=True)
class Enum:
    name: str
    doc: str
    members: tuple[Member, ...]

    def keys(self) -> dict[str, int]:
        """robot.toml / command-line name → value."""
        return {m.key: m.value for m in self.members if m.key}


@dataclass(frozen=True)
class Field:
    name: str
    ctype: str          # int | wbc_real | const int * | const wbc_real * | wbc_real * (wbc_real.h: double or float)
    doc: str
    count: str = ""     # inline array length: a C expression of integers and Constant names
    gain: bool = False  # a gain of robot.toml [gains] / [gain_profiles.*]


@dataclass(frozen=True)
class Struct:
    name: str
    doc: str
    fields: tuple[Field, ...]

    def field(self, name: str) -> Field:
        return next(f for f in self.fields if f.name == name)


@dataclass(frozen=True)
class KernelOutput:
    name: str
    size: str           # rows x cols in n = nv, nc contacts, nf frame tasks
    doc: str


CONSTANTS = (
    Constant("WBC_MAX_NV", "64", "largest velocity dimension n"),
    Constant("WBC_MAX_NA", "64", "largest number of actuated joints"),
    Constant("WBC_MAX_CONTACTS", "16", "largest number of contacts"),
    Constant("WBC_MAX_TASKS", "16", "largest number of tasks (and of QP levels)"),
    Constant("WBC_MAX_FRAMES", "8", "largest number of frame tasks"),
    Constant("WBC_MOTION_MAX_N", "(WBC_MAX_NV + 6)", "largest number of motion-generator unknowns n + 6"),
    Constant("WBC_N_KERNEL_OUTPUTS", "21", "outputs of NAME_wbc_kernels (wbc_kernel_outputs)"),
)

TICK_STATUS = Enum("wbc_tick_status", "Status of a control tick: 0 ok, < 0 failure (wbc_tick.h says what "
                   "tau_out and info hold then).", (
    Member("WBC_TICK_OK", 0),
    Member("WBC_TICK_NULL_INPUT", -1, "a required pointer is NULL"),
    Member("WBC_TICK_INVALID_CONFIG", -2, "sizes out of range, bad index, levels not sorted, a gain or limit "
           "not finite or negative, min > max"),
    Member("WBC_TICK_WORK_TOO_SMALL", -3, "work_size below the work size, or work not 8-byte aligned"),
    Member("WBC_TICK_NONFINITE_INPUT", -4, "NaN/inf in q, v, the reference or a kernel output"),
    Member("WBC_TICK_SINGULAR", -5, "M or J_c M^-1 J_c' not positive definite"),
    Member("WBC_TICK_QP_FAILED", -6, "a level's QP failed (see info.qp_status)"),
    Member("WBC_TICK_NONFINITE_OUTPUT", -7, "the torque or the implied contact force came out non-finite"),
    Member("WBC_TICK_INVALID_SETTINGS", -8, "unknown controller / projector"),
    Member("WBC_TICK_KERNEL_FAILED", -9, "the generated kernel returned non-zero"),
    Member("WBC_TICK_OUT_OF_RANGE", -10, "|v_i|, |base position| or |joint| beyond the WBC_MAX_ABS_* of "
           "wbc_tick.h, or a torque beyond the actuator limit"),
    Member("WBC_TICK_BAD_QUATERNION", -11, "| |quat| - 1 | > WBC_QUAT_NORM_TOL"),
    Member("WBC_TICK_BAD_CONTACT_SET", -12, "reference.contact_active has no contact in stance, or an entry / "
           "task_active entry not 0 or 1"),
))

TASK_TYPE = Enum("wbc_task_type", "Task types (robot.toml [[tasks]] type).", (
    Member("WBC_TASK_CENTROIDAL", 0, "6 rows: J_G (quadruped bodies), e = [CoM PD; -k_d k_G] (3.2)-(3.4)",
           "centroidal"),
    Member("WBC_TASK_WHEELS", 1, "nw rows: wheel joint PD (3.5)", "wheels"),
    Member("WBC_TASK_FRAME", 2, "6 rows: frame pose PD, rotation-vector error (3.6)", "frame"),
    Member("WBC_TASK_ORIENTATION", 3, "3 rows: base orientation PD in the base frame, J = [0 1 0] (the task form "
           "of (3.7a))", "orientation"),
    Member("WBC_TASK_SWING", 4, "3 rows: position PD of a contact point (swing foot), its J_c rows (3.6)",
           "swing"),
    Member("WBC_TASK_COM", 5, "3 rows: the CoM rows of the centroidal task (3.4) without its angular-momentum rows "
           "(with the altitude impedance (4.31) when the reference gives a height)",
           "com"),
    Member("WBC_TASK_LEG", 6, "3 rows: the CoM of a contact's leg relative to the base, base axes, J_p = [0 S_d J^p] "
           "(5.83), with the tendon impedance (5.84) back to its q_stand position", "leg"),
    Member("WBC_TASK_ANGMOM", 7, "3 rows: the angular-momentum rows of the centroidal task (3.4) without its CoM rows "
           "(with COM on one level: the P-HWQP split of thesis Fig. 3.6)", "angular_momentum"),
))

CONTROLLER = Enum("wbc_controller", "Controllers (--controller, robot.toml [control] controller).", (
    Member("WBC_CTRL_PINV", 0, "pseudo-inverse prioritized impedance controller (3.13)", "pinv"),
    Member("WBC_CTRL_PWQP", 1, "P-WQP (3.14)-(3.20)", "pwqp"),
    Member("WBC_CTRL_PHQP", 2, "P-HQP (3.22)-(3.40)", "phqp"),
    Member("WBC_CTRL_PHWQP", 3, "P-HWQP (Algorithm 1)", "phwqp"),
))

PROJECTOR = Enum("wbc_projector", "Null-space projectors of the pseudo-inverse controller and W of (3.31).", (
    Member("WBC_PROJ_QR", 0, "QR decomposition (2.64)-(2.67)", "qr"),
    Member("WBC_PROJ_DIRECT", 1, "direct (2.57)", "direct"),
    Member("WBC_PROJ_OSC", 2, "operational-space (2.63)", "osc"),
))

MOTION_STATUS = Enum("wbc_motion_status", "Status of a motion-generator call.", (
    Member("WBC_MOTION_OK", 0),
    Member("WBC_MOTION_NULL_INPUT", -1),
    Member("WBC_MOTION_BAD_SIZE", -2),
    Member("WBC_MOTION_WORK_TOO_SMALL", -3),
    Member("WBC_MOTION_NONFINITE_INPUT", -4, "NaN/inf in the state, the references or the system"),
    Member("WBC_MOTION_SINGULAR", -5, "the system has no unique solution (pivot below 1e-12 scale)"),
    Member("WBC_MOTION_KERNEL_FAILED", -6),
    Member("WBC_MOTION_BAD_GENERATOR", -7),
    Member("WBC_MOTION_BAD_QUATERNION", -8, "base quaternion norm beyond WBC_QUAT_NORM_TOL of 1 (wbc_tick.h)"),
    Member("WBC_MOTION_OUT_OF_RANGE", -9, "|v| or |base position| beyond the wbc_tick.h maxima"),
    Member("WBC_MOTION_NONFINITE_OUTPUT", -10, "a result overflowed: out is zeroed"),
))

MOTION_GENERATOR = Enum("wbc_motion_generator", "Which motion generator (thesis ch. 4).", (
    Member("WBC_MOTION_WHOLEBODY", 0, "whole-body generator (4.23)-(4.29)", "wholebody"),
    Member("WBC_MOTION_WHEEL", 1, "wheel generator (4.1)-(4.14)", "wheel"),
))

ENUMS = (TICK_STATUS, TASK_TYPE, CONTROLLER, PROJECTOR, MOTION_STATUS, MOTION_GENERATOR)

CI, CD, PI, PD, PW = "int", "wbc_real", "const int *", "const wbc_real *", "wbc_real *"

CONFIG = Struct("wbc_config", "Constant data of the robot and the controller (NAME_wbc_config of the "
                "generated step; the oracle's ControlModel). Pointers are borrowed.", (
    Field("nv", CI, "n, velocity dimension (6 + joints)"),
    Field("na", CI, "actuated joints"),
    Field("nc", CI, "contacts"),
    Field("nw", CI, "wheel joints"),
    Field("nf", CI, "frame tasks (kernel frame outputs)"),
    Field("ntask", CI, "tasks, sorted by level (stable: file order inside a level)"),
    Field("internal_forces", CI, "1: every P-HQP / P-HWQP level also chooses the internal contact forces "
          "(torques of null(P S'), which move nothing), at the cost of the regularization; 0: (3.31) as written"),
    Field("act_v", PI, "(na) v index of each actuated joint (>= 6): S"),
    Field("wheel_v", PI, "(nw) v index of each wheel joint"),
    Field("task_type", PI, "(ntask) wbc_task_type"),
    Field("task_level", PI, "(ntask) non-decreasing"),
    Field("task_weight", PD, "(ntask) > 0"),
    Field("task_frame", PI, "(ntask) kernel frame index of a FRAME task (else -1, ignored)"),
    Field("task_contact", PI, "(ntask) contact index of a SWING or LEG task (else -1, ignored)"),
    Field("q_lower", PD, "(na) position limits [rad, m], -INFINITY / +INFINITY for continuous joints"),
    Field("q_upper", PD, "(na) [rad, m]"),
    Field("v_max", PD, "(na) [rad/s, m/s]"),
    Field("tau_max", PD, "(na) [N m, N]"),
    Field("wheel_rel_nominal", PD, "(3 nc) contact frames' origins in the base frame at q_stand (3.8) [m]"),
    Field("leg_rest", PD, "(3 nc) each contact's leg CoM in the base frame at q_stand: P~^d of (5.84) [m]"),
    Field("period", CD, "dt [s]"),
    Field("regularization", CD, "epsilon of (3.14)/(3.22)"),
    Field("damping", CD, "delta: Lambda = (X + delta max diag X 1)^-1"),
    Field("friction", CD, "mu of the friction pyramid (3.19f)"),
    Field("base_pos_min", CD, "(3.19b) [m]", "3"),
    Field("base_pos_max", CD, "(3.19b) [m]", "3"),
    Field("base_rpy_min", CD, "(3.19c) [rad]", "3"),
    Field("base_rpy_max", CD, "(3.19c) [rad]", "3"),
    Field("com_kp", CD, "(3.4) CoM stiffness [N/m per kg of task inertia]", "3", True),
    Field("com_kd", CD, "(3.4) CoM damping", "3", True),
    Field("angmom_kd", CD, "(3.4) damping of the centroidal angular momentum [1/s]", "3", True),
    Field("wheel_kp", CD, "(3.5) wheel joints", "", True),
    Field("wheel_kd", CD, "(3.5) wheel joints", "", True),
    Field("base_rot_kp", CD, "(3.7a) base orientation, rotation-vector error", "3", True),
    Field("base_rot_kd", CD, "(3.7a)", "3", True),
    Field("base_pos_kp", CD, "(3.7b) base position (off when zero)", "3", True),
    Field("base_pos_kd", CD, "(3.7b)", "3", True),
    Field("wheel_rel_kp", CD, "(3.8) wheel centres relative to the base, per base axis", "3", True),
    Field("wheel_rel_kd", CD, "(3.8)", "3", True),
    Field("frame_kp", CD, "(3.6) every frame task, [linear; angular]", "6", True),
    Field("frame_kd", CD, "(3.6)", "6", True),
    Field("limit_kp", CD, "(3.9) potential field away from the joint limits", "", True),
    Field("limit_kd", CD, "(3.9)", "", True),
    Field("limit_margin", CD, "(3.9) width of the field inside the limits [rad, m]", "", True),
    Field("rel_height_kp", CD, "(4.31) CoM height above the base along z_b, own impedance of the centroidal "
          "task (of the com task, when the centroidal task is split)", "", True),
    Field("rel_height_kd", CD, "(4.31)", "", True),
    Field("level_z_kp", CD, "(4.34b) wheel centres 2..nc level with the first along z_b", "", True),
    Field("level_z_kd", CD, "(4.34b)", "", True),
    Field("orientation_kp", CD, "ORIENTATION task: base orientation stiffness per base axis [N m/rad per unit "
          "task inertia]", "3", True),
    Field("orientation_kd", CD, "ORIENTATION task damping", "3", True),
    Field("swing_kp", CD, "SWING tasks: contact-point position stiffness, world axes", "3", True),
    Field("swing_kd", CD, "SWING tasks damping", "3", True),
    Field("leg_com_kp", CD, "LEG tasks (5.83): leg-CoM stiffness, base axes [N/m per unit task inertia]", "3", True),
    Field("leg_com_kd", CD, "LEG tasks damping (5.83)", "3", True),
    Field("tendon_kp", CD, "LEG tasks (5.84): pull of the leg CoM back to leg_rest, base x and y", "2", True),
    Field("tendon_kd", CD, "LEG tasks (5.84): damping of its base x, y rate", "2", True),
    Field("leg_pair_kp", CD, "(5.85)-(5.86) trot: the swing legs against their mirror legs, per base axis "
          "(x, y: sums about leg_rest; z: the two swing legs level)", "3", True),
    Field("leg_pair_kd", CD, "(5.85)-(5.86) damping", "3", True),
))

KERNEL_OUTPUTS = (
    KernelOutput("M", "n x n", "(2.29a)"),
    KernelOutput("h", "n x 1", "C + G (2.29b,c)"),
    KernelOutput("Jc", "3nc x n", "(2.17)-(2.20)"),
    KernelOutput("Jc_dot_v", "3nc x 1", "(2.17b)"),
    KernelOutput("Rc", "3 x 3nc", "contact i: columns 3i..3i+2 = [t_c, b_c, u_c] (2.16a)"),
    KernelOutput("J_G", "6 x n", "[A_lin/m ; Ibar_G^-1 A_ang] of the quadruped bodies (2.44), (3.2)-(3.3)"),
    KernelOutput("JG_dot_v", "6 x 1", "[Adot_lin v/m ; Ibar_G^-1 Adot_ang v] (2.41)"),
    KernelOutput("com", "3 x 1", "CoM of the quadruped bodies (2.37)"),
    KernelOutput("com_vel_k", "6 x 1", "[CoM velocity; centroidal angular momentum k_G] (2.30)"),
    KernelOutput("R_b", "3 x 3", "base rotation"),
    KernelOutput("p_b", "3 x 1", "base position"),
    KernelOutput("wheel_rel", "3 x nc", "contact frames' origins in the base frame (3.8)"),
    KernelOutput("J_rel", "3nc x n", "their Jacobians, base columns zero (3.8)"),
    KernelOutput("frame_p", "3 x nf", "frame task positions (3.6)"),
    KernelOutput("frame_R", "3 x 3nf", "frame task rotations"),
    KernelOutput("frame_J", "6nf x n", "frame task Jacobians, LOCAL_WORLD_ALIGNED"),
    KernelOutput("frame_Jdot_v", "6nf x 1", "their Jdot v"),
    KernelOutput("p_c", "3 x nc", "contact points in the world: wheel (2.15), point: the sphere's lowest point"),
    KernelOutput("leg_p", "3 x nl", "LEG tasks: their contacts' leg CoMs relative to the base origin, base axes "
                 "(5.12) (nl = nc with a LEG task, else 0)"),
    KernelOutput("leg_J", "3nl x n", "their Jacobians J_p = [0 S_d J^p] (base columns zero) (5.83)"),
    KernelOutput("leg_Jdot_v", "3nl x 1", "their Jdot_p v (5.28b)"),
)
KERNEL_OUTPUT_NAMES = tuple(k.name for k in KERNEL_OUTPUTS)

KERNELS = Struct("wbc_kernel_outputs", "The outputs of NAME_wbc_kernels(q, v), dense COLUMN-MAJOR, borrowed "
                 "(docs/abi.md has their order and thesis equations).",
                 tuple(Field(k.name, PD, f"({k.size}) {k.doc}") for k in KERNEL_OUTPUTS))

# NAME_leg_com(q, v) (codegen/leg_com.py): the leg-CoM model of thesis 5.2.2-5.2.4 the legged motion generator
# reads (runtime_c/src/wbc_trot.c); L legs (one per contact here), nc contacts, n = nv
LEG_COM_OUTPUTS = (
    KernelOutput("m_leg", "L x 1", "leg masses m_i (5.15)"),
    KernelOutput("p_leg", "3 x L", "leg CoMs p~_i relative to the base origin, base axes (5.12)"),
    KernelOutput("J_leg", "6L x n", "J_i, rows [v_i; omega_i] (CoM velocity, average angular velocity), base axes (5.22)"),
    KernelOutput("Jdot_v_leg", "6L x 1", "Jdot_i v (5.26)"),
    KernelOutput("Jdot_v_rel", "6L x 1", "Jdot_i^a qdot_a: Jdot_i v with the base at rest (5.28b)"),
    KernelOutput("I_leg", "3 x 3L", "Ibar_i about the leg CoM, base axes (5.23)"),
    KernelOutput("Idot_w_leg", "3L x 1", "Ibar_i-dot omega_i, base axes (5.42a)"),
    KernelOutput("hip", "3 x L", "the legs' first joints in the base frame (5.11a)"),
    KernelOutput("foot", "3 x nc", "the contact sphere centres in the base frame (5.11)"),
    KernelOutput("J_foot", "3nc x n", "R_b' J_c: the contact points' velocities, base axes (5.30a)"),
    KernelOutput("Jdot_v_foot", "3nc x 1", "R_b' Jdot_c v (5.30b)"),
    KernelOutput("R_b", "3 x 3", "base rotation"),
    KernelOutput("p_G_base", "3 x 1", "p~_G, the CoM relative to the base origin, base axes (5.31b)"),
    KernelOutput("I_G", "3 x 3", "Ibar_G about the CoM, world axes (5.33a)"),
    KernelOutput("h_G", "6 x 1", "[l_G; k_G] about the CoM, world axes (5.35), (5.39)"),
    KernelOutput("lambda_leg", "3 x 3L", "lambda_i of the leg design (5.17), (5.18); empty without [leg_design] lambda"),
)
LEG_COM_OUTPUT_NAMES = tuple(k.name for k in LEG_COM_OUTPUTS)

LEG_KERNELS = Struct("wbc_leg_com_outputs", "The outputs of NAME_leg_com(q, v), dense COLUMN-MAJOR, borrowed.",
                     tuple(Field(k.name, PD, f"({k.size}) {k.doc}") for k in LEG_COM_OUTPUTS))

REFERENCE = Struct("wbc_reference", "The desired signals of one tick. Row-major 3x3 rotations.", (
    Field("com_pos", CD, "CoM position [m]", "3"),
    Field("com_vel", CD, "[m/s]", "3"),
    Field("com_acc", CD, "[m/s^2]", "3"),
    Field("wheel_pos", PD, "(nw) [rad]"),
    Field("wheel_vel", PD, "(nw)"),
    Field("wheel_acc", PD, "(nw)"),
    Field("base_rot", CD, "desired base rotation (row-major)", "9"),
    Field("base_omega", CD, "desired base angular velocity (base frame) [rad/s]", "3"),
    Field("has_base_pos", CI, "0: no base position impedance (3.7b)"),
    Field("base_pos", CD, "[m]", "3"),
    Field("base_vel", CD, "[m/s]", "3"),
    Field("wheel_rel", PD, "(3 nc) or NULL: config.wheel_rel_nominal"),
    Field("frame_has_pos", PI, "(nf) or NULL (frame tasks by kernel frame index; NULL / 0: current pose)"),
    Field("frame_has_rot", PI, "(nf) or NULL"),
    Field("frame_pos", PD, "(3 nf)"),
    Field("frame_rot", PD, "(9 nf) row-major per frame"),
    Field("frame_vel", PD, "(6 nf) or NULL (zero)"),
    Field("frame_acc", PD, "(6 nf) or NULL (zero)"),
    Field("com_ang_acc", CD, "feed-forward of the centroidal task's angular rows (Ibar_G^-1 kdot_G)", "3"),
    Field("has_height", CI, "1: impedance (4.31) on p~_G[z] = e_z' R_b'(p_G - p_b)"),
    Field("height", CD, "p~_G[z]^d [m]"),
    Field("height_vel", CD, "its rate [m/s]"),
    Field("contact_active", PI, "(nc) 1 in stance, 0 not; NULL: every contact in stance"),
    Field("task_active", PI, "(ntask, config order) 1 on, 0 off; NULL: every task on except the SWING and LEG "
          "tasks of contacts in stance"),
    Field("swing_pos", PD, "(3 nc) desired contact points of the SWING tasks, world [m]; NULL: the current ones"),
    Field("swing_vel", PD, "(3 nc) [m/s] or NULL (zero)"),
    Field("swing_acc", PD, "(3 nc) [m/s^2] or NULL (zero)"),
    Field("leg_pos", PD, "(3 nc) desired leg CoMs of the LEG tasks, relative to the base, base axes [m]; NULL: the "
          "current ones"),
    Field("leg_vel", PD, "(3 nc) their rates in the base frame [m/s] or NULL (zero)"),
    Field("leg_acc", PD, "(3 nc) [m/s^2] or NULL (zero)"),
))

SETTINGS = Struct("wbc_tick_settings", "Per-call choices of the tick.", (
    Field("controller", CI, "wbc_controller"),
    Field("projector", CI, "wbc_projector (pinv, and W of (3.31))"),
    Field("qp_max_iter", CI, "0: wbc_qp default"),
    Field("warm_start", CI, "1: warm-start each level from the previous tick"),
))

INFO = Struct("wbc_tick_info", "What a tick did.", (
    Field("status", CI, "wbc_tick_status"),
    Field("n_qp", CI, "QPs solved"),
    Field("qp_status", CI, "wbc_qp_status per level", "WBC_MAX_TASKS"),
    Field("qp_iterations", CI, "per level", "WBC_MAX_TASKS"),
    Field("contact_forces", CD, "(3nc) F_c implied by tau [N], contact order; zero for contacts not in stance",
          "3 * WBC_MAX_CONTACTS"),
    Field("n_stance", CI, "contacts in stance this tick"),
))

VIEWS = Struct("wbc_tick_views", "Pointers into the work buffer of the intermediate results of the last tick "
               "(for tests). wbc_tick_views_get also forms Jbar_c, N_c and N_pre there.", (
    Field("Minv", PW, "(n x n) row-major"),
    Field("Lc", PW, "(k x k)"),
    Field("Jbar_c", PW, "(n x k)"),
    Field("N_c", PW, "(n x n)"),
    Field("h_c", PW, "(k)"),
    Field("mtot", CI, "sum of task rows"),
    Field("row0", CI, "first row of each task in the stacked arrays", "WBC_MAX_TASKS + 1"),
    Field("J", PW, "(mtot x n) task Jacobians"),
    Field("xdd", PW, "(mtot)"),
    Field("tau_im", PW, "(ntask x n)"),
    Field("J_pre", PW, "(mtot x n)"),
    Field("Lam", PW, "(ntask blocks of m_t x m_t, see lam0)"),
    Field("lam0", CI, "offset of each task's Lambda in Lam", "WBC_MAX_TASKS"),
    Field("JbarT", PW, "(mtot x n)"),
    Field("h_pre", PW, "(mtot)"),
    Field("N_pre", PW, "(ntask x n x n)"),
    Field("tau_ind", PW, "(n)"),
    Field("Gamma", PW, "(n)"),
    Field("W", PW, "(na x n)"),
))

MOTION_REFERENCE = Struct("wbc_motion_reference", "References of one motion-generator tick (thesis Fig. 4.1 / "
                          "4.2).", (
    Field("com_vel", CD, "pdot_G^ref along world x, y [m/s]", "2"),
    Field("com_acc", CD, "pddot_G^ref [m/s^2]", "2"),
    Field("height_vel", CD, "rate of p~_G[z] (CoM above the base, z_b) [m/s]"),
    Field("height_acc", CD, "its acceleration [m/s^2]"),
    Field("base_omega", CD, "omega_b^ref (base frame) [rad/s]", "3"),
    Field("base_omega_dot", CD, "its rate [rad/s^2]", "3"),
    Field("joint_vel", PD, "(n - 6) joint rate references, NULL: zero (the thesis)"),
    Field("joint_acc", PD, "(n - 6) or NULL: zero"),
))

MOTION_OUTPUT = Struct("wbc_motion_output", "The desired whole-body motion.", (
    Field("status", CI, "wbc_motion_status"),
    Field("generator", CI, "wbc_motion_generator"),
    Field("upsilon", CD, "Y = [pdot_G, omega_G, v^d] (n + 6)", "WBC_MOTION_MAX_N"),
    Field("upsilon_dot", CD, "[pddot_G, omegadot_G, vdot^d] (n + 6)", "WBC_MOTION_MAX_N"),
    Field("wheel_vel", CD, "(nw) qdot_w^d, config.wheel_v order", "WBC_MAX_CONTACTS"),
    Field("wheel_acc", CD, "(nw) qddot_w^d", "WBC_MAX_CONTACTS"),
    Field("wheel_pos_next", CD, "(nw) (4.15): q_w + dt qdot_w^d + dt^2/2 qddot_w^d", "WBC_MAX_CONTACTS"),
    Field("com_rel", CD, "actual p~_G = R_b'(p_G - p_b) (base frame)", "3"),
    Field("com_rel_vel", CD, "its rate", "3"),
    Field("residual_vel", CD, "max |row Y - rhs| over the exactly-imposed rows"),
    Field("residual_acc", CD, "the same at the acceleration level"),
))

STRUCTS = (CONFIG, KERNELS, LEG_KERNELS, REFERENCE, SETTINGS, INFO, VIEWS, MOTION_REFERENCE, MOTION_OUTPUT)


def constant_values() -> dict[str, int]:
    """Each Constant evaluated (its value may use the constants above it)."""
    values: dict[str, int] = {}
    for c in CONSTANTS:
        values[c.name] = evaluate(c.value, values)
    return values


def evaluate(expr: str, values: dict[str, int] | None = None) -> int:
    """An integer C expression of literals, + and *, and constant names."""
    values = constant_values() if values is None else values
    names = re.findall(r"[A-Za-z_]\w*", expr)
    unknown = [n for n in names if n not in values]
    if unknown:
        raise ValueError(f"unknown constant {unknown[0]!r} in {expr!r}")
    text = re.sub(r"[A-Za-z_]\w*", lambda m: str(values[m.group(0)]), expr)
    if not re.fullmatch(r"[0-9+* ()]+", text):
        raise ValueError(f"not an integer expression of constants: {expr!r}")
    return int(eval(text, {"__builtins__": {}}))  # noqa: S307 - digits, + * ( ) only


def gain_sizes() -> dict[str, int]:
    """robot.toml gain name → number of values (1 for a scalar), in config order."""
    return {f.name: evaluate(f.count) if f.count else 1 for f in CONFIG.fields if f.gain}


def controllers() -> tuple[str, ...]:
    return tuple(CONTROLLER.keys())


def task_types() -> tuple[str, ...]:
    return tuple(TASK_TYPE.keys())


# ---- C --------------------------------------------------------------------------------------------

def _comment(text: str, indent: str = "") -> str:
    return f"{indent}/* {text} */"


def _c_field(f: Field) -> str:
    star = f.ctype.endswith("*")
    decl = f"{f.ctype}{f.name}" if star else f"{f.ctype} {f.name}"
    if f.count:
        decl += f"[{f.count}]"
    return f"    {decl};"


def _c_struct(s: Struct) -> list[str]:
    lines = [_comment(s.doc), "typedef struct {"]
    width = max(len(_c_field(f)) for f in s.fields) + 1
    for f in s.fields:
        lines.append(f"{_c_field(f):<{width}}/* {f.doc} */")
    lines.append(f"}} {s.name};")
    return lines


def _c_enum(e: Enum) -> list[str]:
    lines = [_comment(e.doc), "typedef enum {"]
    for k, m in enumerate(e.members):
        sep = "," if k + 1 < len(e.members) else ""
        item = f"    {m.name} = {m.value}{sep}"
        lines.append(f"{item:<40}/* {m.doc} */" if m.doc else item)
    lines.append(f"}} {e.name};")
    return lines


def render_header() -> str:
    """runtime_c/include/wbc_abi.h."""
    out = ["/* wbc_abi.h - generated by `python -m codegen.abi --write` from codegen/abi.py. Do not edit.",
           " * The structs, enums and limits shared by runtime_c, the generated NAME_wbc_step.c and the",
           " * ctypes mirrors of the harness (docs/abi.md). Included by wbc_tick.h. */",
           "#ifndef WBC_ABI_H", "#define WBC_ABI_H", "", '#include "wbc_real.h"', "", "#ifdef __cplusplus", 'extern "C" {', "#endif", ""]
    for c in CONSTANTS:
        out.append(f"#define {c.name} {c.value}  /* {c.doc} */")
    out.append("")
    for e in ENUMS:
        out += _c_enum(e) + [""]
    for s in STRUCTS:
        out += _c_struct(s) + [""]
    gains = [f"    X({f.name}, {f.count or 1})" for f in CONFIG.fields if f.gain]
    out += ["/* X-macro over the gains of wbc_config: X(name, number of values). */",
            "#define WBC_CONFIG_GAINS(X) \\"] + [g + " \\" for g in gains[:-1]] + [gains[-1], ""]
    outs = [f"    X({k.name})" for k in KERNEL_OUTPUTS]
    out += ["/* X-macro over the outputs of NAME_wbc_kernels in their order: X(name). */",
            "#define WBC_KERNEL_OUTPUT_LIST(X) \\"] + [o + " \\" for o in outs[:-1]] + [outs[-1], ""]
    out += ["#ifdef __cplusplus", "}", "#endif", "", "#endif /* WBC_ABI_H */"]
    return "\n".join(out) + "\n"


def render_layout_program() -> str:
    """runtime_c/tests/abi_layout.c: prints 'struct field offset size' for every field, then
    'struct - 0 sizeof' per struct, then 'constant NAME value' and 'enum NAME value'."""
    out = ["/* abi_layout.c - generated by `python -m codegen.abi --write` from codegen/abi.py. Do not edit.",
           " * Prints the compiled layout of every struct of wbc_abi.h; tests/generator/test_abi.py compares it with the",
           " * ctypes mirrors. */",
           "#include <stddef.h>", "#include <stdio.h>", "", '#include "wbc_abi.h"', "",
           "#define FIELD(s, f) printf(\"%s %s %lu %lu\\n\", #s, #f, (unsigned long)offsetof(s, f), "
           "(unsigned long)sizeof(((s *)0)->f))",
           "", "int main(void)", "{"]
    for s in STRUCTS:
        for f in s.fields:
            out.append(f"    FIELD({s.name}, {f.name});")
        out.append(f'    printf("%s - 0 %lu\\n", "{s.name}", (unsigned long)sizeof({s.name}));')
    for c in CONSTANTS:
        out.append(f'    printf("constant {c.name} %ld\\n", (long)({c.name}));')
    for e in ENUMS:
        for m in e.members:
            out.append(f'    printf("enum {m.name} %d\\n", (int){m.name});')
    out += ["    return 0;", "}"]
    return "\n".join(out) + "\n"


def render_markdown() -> str:
    """docs/abi.md."""
    out = ["# The C interface (ABI)", "",
           "Generated by `python -m codegen.abi --write` from `codegen/abi.py`; do not edit. The C declarations",
           "are `runtime_c/include/wbc_abi.h`, the ctypes mirrors `codegen.abi.ctypes_struct`. `wbc_real` is `double`,",
           "or `float` in a `-DWBC_REAL=float` build (`runtime_c/include/wbc_real.h`; the library's `wbc_real_size` "
           "says which).", "",
           "## Limits", "", "| constant | value | meaning |", "|---|---|---|"]
    out += [f"| `{c.name}` | {evaluate(c.value)} | {c.doc} |" for c in CONSTANTS]
    out += ["", "## Kernel outputs", "",
            "`NAME_wbc_kernels(q, v)` returns, in this order, dense column-major (n = nv, nc contacts, nf frame "
            "tasks):", "", "| # | name | size | what, thesis |", "|---|---|---|---|"]
    out += [f"| {k} | `{o.name}` | {o.size} | {o.doc} |" for k, o in enumerate(KERNEL_OUTPUTS)]
    for e in ENUMS:
        out += ["", f"## `{e.name}`", "", e.doc, "", "| name | value | key | meaning |", "|---|---|---|---|"]
        out += [f"| `{m.name}` | {m.value} | {m.key and '`' + m.key + '`'} | {m.doc} |" for m in e.members]
    for s in STRUCTS:
        out += ["", f"## `{s.name}`", "", s.doc, "", "| field | C type | meaning |", "|---|---|---|"]
        for f in s.fields:
            ctype = f"{f.ctype}[{f.count}]" if f.count else f.ctype
            gain = " (gain of robot.toml)" if f.gain else ""
            out.append(f"| `{f.name}` | `{ctype}` | {f.doc}{gain} |")
    return "\n".join(out) + "\n"


# ---- ctypes ---------------------------------------------------------------------------------------

def _ctypes(ctype: str, real: type) -> type:
    base = ct.c_int if "int" in ctype else real
    return ct.POINTER(base) if ctype.endswith("*") else base


_MIRRORS: dict[tuple[str, type], type] = {}


def ctypes_struct(name: str, structs: tuple[Struct, ...] = STRUCTS, real: type = ct.c_double) -> type:
    """The ctypes.Structure of a struct of this description (one class per struct name and real type);
    ``real``: ct.c_double, or ct.c_float for a library built with WBC_REAL=float."""
    if structs is STRUCTS and (name, real) in _MIRRORS:
        return _MIRRORS[(name, real)]
    s = next(x for x in structs if x.name == name)
    values = constant_values()
    fields = []
    for f in s.fields:
        t = _ctypes(f.ctype, real)
        fields.append((f.name, t * evaluate(f.count, values) if f.count else t))
    cls = type(name, (ct.Structure,), {"_fields_": fields, "__doc__": s.doc})
    if structs is STRUCTS:
        _MIRRORS[(name, real)] = cls
    return cls


# ---- files ----------------------------------------------------------------------------------------

def rendered_files() -> dict[str, str]:
    """Repository-relative path → the text this description gives it."""
    return {HEADER_PATH: render_header(), LAYOUT_PATH: render_layout_program(), MARKDOWN_PATH: render_markdown()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.abi",
                                 description="Write (or check) the files generated from codegen/abi.py.")
    ap.add_argument("--write", action="store_true", help="rewrite the files (default: check only)")
    args = ap.parse_args(argv)
    stale = []
    for rel, text in rendered_files().items():
        path = os.path.join(REPO, rel)
        current = open(path).read() if os.path.exists(path) else None
        if current != text:
            stale.append(rel)
            if args.write:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                with open(path, "w") as fh:
                    fh.write(text)
    for rel in stale:
        print(f"{'wrote' if args.write else 'stale'}: {rel}")
    return 0 if args.write or not stale else 1


if __name__ == "__main__":
    raise SystemExit(main())
