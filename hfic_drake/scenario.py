"""Scenarios: one typed description of a whole diagram, read from YAML.

A scenario names the robot and tool models, the surface (a tagged union: `!Plane` or
`!Cylinder`), the controller (a tagged union: `!HybridForceImpedance`, `!Conventional`,
`!CartesianImpedance`, `!GravityCompensation`), the desired motion (an optional approach, then a path on the surface), the
desired force, the rates and the plant/contact settings (Drake's own `MultibodyPlantConfig`).

Files are read with `pydrake.common.yaml.yaml_load_typed`; before that, `load_scenario` walks
the YAML against the dataclasses so that an unknown key, a wrong type or a missing file is
reported with the file name and the full key path. `validate_scenario` then checks ranges, so
every user error stops before a simulation starts.
"""


import copy
import dataclasses as dc
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from .torque_loop import FlexibleJointParameters


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the file, the field and what is allowed."""


def _transform(xyz, rpy_deg=(0.0, 0.0, 0.0)) -> Transform:
    return yaml_load_typed(
        schema=Transform,
        data=f"translation: {list(xyz)}\nrotation: !Rpy {{deg: {list(rpy_deg)}}}",
    )


# ---------------------------------------------------------------------------------------------
# Robot and surfaces.


@dc.dataclass
class Robot:
    """The arm, its tool, and where it starts."""

    arm_model: str = "package://hfic_drake/kuka_lwr4plus.sdf"
    tool_model: str = "package://hfic_drake/polishing_tool.sdf"
    # Initial joint angles [deg]; also the seed of the inverse kinematics that places the TCP
    # on the path start when the scenario has no approach, and the null-space preference.
    q0_deg: list[float] = dc.field(
        default_factory=lambda: [0.0, -30.0, 0.0, 90.0, 0.0, -60.0, 0.0])
    # B_theta / B: the joint torque controller shapes the motor inertia B = N^2 J_m of the
    # model file down to B_theta, which the rigid-joint plant carries as reflected inertia.
    motor_inertia_scale: float = 0.25
    # The pad's contact properties; unset (null) keeps the tool model's values.
    pad_hydroelastic_modulus: float | None = None  # [Pa]
    pad_dissipation: float | None = None  # [s/m] Hunt-Crossley dissipation


@dc.dataclass
class ControllerModel:
    """How the controllers' model of the arm differs from the simulated arm (robustness
    studies); the defaults make it exact."""

    tool_mass_scale: float = 1.0  # the model's tool mass (and inertia) / the true one


@dc.dataclass
class Plane:
    """A flat table: the plane is the top face of the model's `surface` box."""

    model: str = "package://hfic_drake/table.sdf"
    # Pose of the model frame (on the top face, z = outward normal) in the world.
    X_WS: Transform = dc.field(default_factory=lambda: _transform([0.55, 0.0, 0.25]))


@dc.dataclass
class Cylinder:
    """A horizontal cylinder: the model's `surface` cylinder; its axis is the model's x."""

    model: str = "package://hfic_drake/cylinder.sdf"
    # Pose of the model frame (on the axis at mid-length) in the world.
    X_WS: Transform = dc.field(default_factory=lambda: _transform([0.55, 0.0, 0.15]))


Surface = Plane | Cylinder


# ---------------------------------------------------------------------------------------------
# Controllers.


@dc.dataclass
class ImpedanceGains:
    """Cartesian impedance of the free directions (seed Table I, experiment column), shared
    by every controller of a scenario so that comparisons differ only in the force law."""

    translational_stiffness: float = 1500.0  # [N/m]
    rotational_stiffness: float = 300.0  # [Nm/rad]
    damping_ratio: float = 0.7  # modal damping ratio, double diagonalization
    # Null space (seed footnote 5): joint impedance of the redundant coordinate q_v.
    nullspace_joint: int = 3  # 1-based joint number that parametrizes the self-motion
    nullspace_stiffness: float = 20.0  # [Nm/rad]
    nullspace_damping: float = 5.0  # [Nm s/rad]


@dc.dataclass
class CartesianImpedance:
    """Gravity-compensated Cartesian impedance, seed eq. (3)-(4), stiff in all 6 directions.

    Closes contact by a set-point below the surface (the approach's `depth`)."""

    normal_stiffness: float = 1500.0  # [N/m] along the surface normal


@dc.dataclass
class ForcePI:
    """Optional PI force loop on the constraint force, seed eq. (20); zero gains = off."""

    kp: float = 0.0  # [-]
    ki: float = 0.0  # [1/s]
    integral_limit: float = 20.0  # [N] anti-windup clamp of ki * integral
    contact_threshold: float = 1.0  # [N] below this measured force the integrator resets
    # The stiffness used only to design the damping along the normal, which has no spring:
    # 0 is the double diagonalization of eq. (4) with the zero normal stiffness (the normal
    # mode is left undamped, the seed's "zero stiffness and superposition"); e.g. 1500 damps
    # it like a translational direction.
    normal_damping_stiffness: float = 0.0  # [N/m]


@dc.dataclass
class HybridForceImpedance:
    """The seed's hybrid force-impedance controller, eq. (15)-(19), plus (20)."""

    force_pi: ForcePI = dc.field(default_factory=ForcePI)
    # Ablations of eq. (19): the velocity coupling Lambda (J M^-1 C - Jdot) qdot, and the
    # coupling with the external forces of the free directions.
    velocity_coupling: bool = True
    external_force_coupling: bool = True


@dc.dataclass
class Conventional:
    """The baseline: Cartesian impedance with zero normal stiffness plus an explicit force
    PID loop, seed eq. (3)-(6); gravity compensation only."""

    kp: float = 0.0  # [-] K_fp
    ki: float = 0.0  # [1/s] K_fi
    kd: float = 0.0  # [s] K_fd, on the low-passed force error
    derivative_cutoff_hz: float = 20.0  # low-pass of the force before differentiation
    integral_limit: float = 20.0  # [N] anti-windup clamp of ki * integral
    contact_threshold: float = 1.0  # [N] below this measured force the integrator resets
    # The stiffness used only to design the damping along the normal, which has no spring:
    # 0 is the double diagonalization of eq. (4) with the zero normal stiffness (the normal
    # mode is left undamped, the seed's "zero stiffness and superposition"); e.g. 1500 damps
    # it like a translational direction.
    normal_damping_stiffness: float = 0.0  # [N/m]


@dc.dataclass
class GravityCompensation:
    """tau = g(q) only (eq. (3) with F_imp = 0): the arm floats."""


Controller = HybridForceImpedance | Conventional | CartesianImpedance | GravityCompensation


# ---------------------------------------------------------------------------------------------
# Desired motion and force.


@dc.dataclass
class Activation:
    """Smooth switch from the approach's impedance controller to the force controller."""

    threshold: float = 2.0  # [N] contact is made when the measured force exceeds this...
    dwell: float = 0.05  # [s] ...for this long
    blend_time: float = 0.2  # [s] minimum-jerk transition of the activation 0 -> 1
    loss_threshold: float = 0.5  # [N] contact is lost below this force...
    loss_timeout: float = 0.1  # [s] ...for this long (then the activation returns to 0)


@dc.dataclass
class Approach:
    """From the initial TCP pose to the path start, `depth` below the surface, minimum jerk.

    A force controller (hybrid or conventional) takes over from `controller` once contact is
    made, through the activation blending."""

    duration: float = 1.5  # [s]
    depth: float = 0.005  # [m] set-point below the surface (closes contact under impedance)
    hold: float = 0.5  # [s] dwell at the path start before the path begins
    controller: CartesianImpedance = dc.field(default_factory=CartesianImpedance)
    activation: Activation = dc.field(default_factory=Activation)


@dc.dataclass
class Hold:
    """Stay at a point of the surface."""

    uv: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])  # surface coordinates


@dc.dataclass
class Circle:
    """A circle in the surface coordinates (u, v), run at constant speed between smooth ramps;
    it starts at angle 0, (center_u + radius, center_v)."""

    center_uv: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])  # [m, m]
    radius: float = 0.08  # [m]
    peak_speed: float = 0.5  # [m/s] TCP speed at cruise (times the scenario's speed_scale)
    revolutions: float = 3.0
    ramp_time: float = 0.5  # [s] smooth speed-up and slow-down


@dc.dataclass
class Lissajous:
    """u = c_u + A_u sin(a th), v = c_v + A_v sin(b th) with th(t) rising smoothly to a
    constant rate; frequency_ratio [1, 2] is a figure-eight (the seed's Exp. 1 and 3). The
    rate is set so that the TCP's fastest point moves at peak_speed on the surface."""

    center_uv: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    amplitude_uv: list[float] = dc.field(default_factory=lambda: [0.12, 0.06])
    frequency_ratio: list[float] = dc.field(default_factory=lambda: [1.0, 2.0])
    peak_speed: float = 0.5  # [m/s] (times the scenario's speed_scale)
    revolutions: float = 3.0  # periods of th
    ramp_time: float = 0.5  # [s]


@dc.dataclass
class Arc:
    """Back-and-forth sweeps along a circular arc: the polar angle is
    center_angle + half_angle sin(th), so the TCP stops smoothly at each end (Exp. 2)."""

    center_uv: list[float] = dc.field(default_factory=lambda: [-0.1, 0.0])  # circle centre
    radius: float = 0.2  # [m]
    center_angle_deg: float = 0.0
    half_angle_deg: float = 30.0
    peak_speed: float = 0.3  # [m/s] at the middle of the arc (times speed_scale)
    revolutions: float = 2.0  # back-and-forth sweeps
    ramp_time: float = 0.5  # [s]


SurfacePath = Hold | Circle | Lissajous | Arc


@dc.dataclass
class ConstantForce:
    """A constant F^des, reached by a minimum-jerk ramp from zero at t = 0."""

    value: float = 10.0  # [N] pushed into the surface
    ramp_time: float = 0.2  # [s]


@dc.dataclass
class ForceSteps:
    """F^des(t) moving between levels: from 0 to values[0] at t = 0 (as ConstantForce), then
    to values[i] at times[i] (seconds after the path begins), each move a minimum-jerk ramp
    of ramp_time."""

    values: list[float] = dc.field(default_factory=lambda: [10.0, 5.0])  # [N]
    times: list[float] = dc.field(default_factory=lambda: [1.0])  # [s] after the path start
    ramp_time: float = 0.2  # [s]


DesiredForce = ConstantForce | ForceSteps


# ---------------------------------------------------------------------------------------------
# Sensing: what the controllers see.


@dc.dataclass
class GroundTruth:
    """The contact wrench from the plant's contact results (no sensor)."""


@dc.dataclass
class MomentumObserver:
    """The generalized-momentum observer of the external joint torque (observer.py), mapped
    to the TCP wrench; from the sampled joint state and the joint torque."""

    gain: float = 100.0  # [1/s] K_O, the estimate is tau_ext low-passed at K_O
    include_coriolis: bool = True  # ablation: False drops the C^T qdot term


@dc.dataclass
class WristFTSensor:
    """A force-torque sensor between flange and tool (ft_sensor.py), tool load removed."""

    force_noise_std: float = 0.0  # [N]
    torque_noise_std: float = 0.0  # [Nm]
    cutoff_hz: float = 0.0  # first-order low-pass; 0: none


ForceSource = MomentumObserver | WristFTSensor | GroundTruth


@dc.dataclass
class Sensing:
    force_source: ForceSource = dc.field(default_factory=MomentumObserver)
    # Sample the joint state (and the observer's joint torque) at the controller rate and
    # hold it: one controller tick of measurement delay, as on the robot.
    measurement_delay: bool = True
    position_noise_std: float = 0.0  # [rad] white, per sample
    velocity_noise_std: float = 0.0  # [rad/s]
    torque_noise_std: float = 0.0  # [Nm]
    seed: int = 0


# ---------------------------------------------------------------------------------------------
# The joint torque loop.


@dc.dataclass
class IdealTorque:
    """The link-side joint torque equals the (saturated) command; the rigid joints carry the
    shaped motor inertia B_theta = robot.motor_inertia_scale * N^2 J_m."""


@dc.dataclass
class FlexibleJoint:
    """The 3 kHz torque loop of torque_loop.py: flexible joints with motors of inertia B,
    and the DLR joint torque controller shaping it to B_theta."""

    drive: FlexibleJointParameters = dc.field(default_factory=FlexibleJointParameters)


TorqueLoop = IdealTorque | FlexibleJoint


# ---------------------------------------------------------------------------------------------
# Safety reflexes at run time.


@dc.dataclass
class Safety:
    """What the safety monitor (safety.py) does when, at a controller tick, a joint moves
    faster than its velocity limit, a commanded torque exceeds its effort limit (the model
    file's limits), the contact force exceeds `max_contact_force`, or a value is not finite."""

    on_limit: str = "warn"  # warn: list every violation; stop: end the run at the first one
    max_contact_force: float = 100.0  # [N] bound on |f| of the tool's contact wrench


ON_LIMIT_CHOICES = ("warn", "stop")


# ---------------------------------------------------------------------------------------------
# The whole scenario.


@dc.dataclass
class Scenario:
    """Everything needed to build and run one diagram."""

    robot: Robot = dc.field(default_factory=Robot)
    controller_model: ControllerModel = dc.field(default_factory=ControllerModel)
    impedance: ImpedanceGains = dc.field(default_factory=ImpedanceGains)
    surface: Surface = dc.field(default_factory=Plane)
    controller: Controller = dc.field(default_factory=HybridForceImpedance)
    # None: the robot starts on the surface at the path start (inverse kinematics from q0)
    # and the path begins after `settle_time`.
    approach: Approach | None = dc.field(default_factory=Approach)
    settle_time: float = 0.3  # [s]
    path: SurfacePath = dc.field(default_factory=Hold)
    speed_scale: float = 1.0  # multiplies the path's peak_speed (hfic speed-limit varies it)
    desired_force: DesiredForce = dc.field(default_factory=ConstantForce)
    torque_loop: TorqueLoop = dc.field(default_factory=FlexibleJoint)
    sensing: Sensing = dc.field(default_factory=Sensing)
    duration: float = 3.0  # [s] simulated time
    controller_rate: float = 1000.0  # [Hz] seed Sec. IV
    torque_loop_rate: float = 3000.0  # [Hz] seed Sec. IV; also the plant's step
    log_rate: float = 1000.0  # [Hz]
    # Drake's plant settings; time_step is overwritten by 1 / torque_loop_rate.
    plant_config: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(
            discrete_contact_approximation="lagged",
            contact_model="hydroelastic_with_fallback",
        ))
    # `hfic compare` runs each variant: a name and the YAML applied on top of this scenario.
    variants: dict[str, str] = dc.field(default_factory=lambda: {
        "hybrid": "controller: !HybridForceImpedance {}",
        "conventional": "controller: !Conventional {}",
    })
    # Stop with an error when cond(J_bar) exceeds this; otherwise a damped inverse is used.
    max_jbar_condition: float = 1.0e4
    stop_on_singularity: bool = False
    safety: Safety = dc.field(default_factory=Safety)


# ---------------------------------------------------------------------------------------------
# Loading and checking.

# Input size limits (README "Limits"): far above any real scenario (the shipped ones are
# under 3 kB), low enough that a wrong file fails at once instead of after minutes.
MAX_TEXT_BYTES = 64 * 1024  # a scenario file or --scenario-text
MAX_ITEMS = 1000  # entries of one YAML list or mapping
MAX_NODES = 20000  # YAML nodes in one text, aliases counted at every use
# The simulated time of one run, for the scenario's `duration` and the --duration flag.
DURATION_RANGE = (0.0, 600.0)  # [s], open at 0
SPEED_SCALE_RANGE = (0.0, 20.0)  # open at 0; also hfic speed-limit's --low and --high

_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


class _DuplicateKey(yaml.YAMLError):
    pass


class _TaggedLoader(yaml.SafeLoader):
    """Reads `!Tag {...}` nodes as (tag, value) pairs so the schema walk can report them, and
    rejects duplicate keys, which YAML would resolve silently (the last one winning)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or \
                    not isinstance(key_node, yaml.ScalarNode):
                continue
            if key_node.value in seen:
                raise _DuplicateKey(f"duplicate key '{key_node.value}' at line "
                                    f"{key_node.start_mark.line + 1} (first at line "
                                    f"{seen[key_node.value]}); YAML would keep the last")
            seen[key_node.value] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged(tag_suffix, value)


@dc.dataclass
class _Tagged:
    tag: str
    value: object


_TaggedLoader.add_multi_constructor("!", _construct_tagged)


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def _is_number(node) -> bool:
    return not isinstance(node, bool) and isinstance(node, (int, float))


def _short(value, width: int = 80) -> str:
    """repr of a (possibly huge) YAML value for a message."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 5] + " ...]"


def _check_numbers(node, where: str, source: str, length: int | None = None) -> None:
    """`node` is a list of `length` finite numbers (a pose's vectors)."""
    if not isinstance(node, list) or not all(_is_number(x) for x in node) or \
            (length is not None and len(node) != length):
        raise ScenarioError(f"{source}: '{where}' must be a list of {length} numbers, "
                            f"got {_short(node)}")
    for i, x in enumerate(node):
        if not math.isfinite(x):
            raise ScenarioError(f"{source}: '{where}[{i}]' = {x!r} must be finite")


# The rotations of a pose: !Rpy {deg: [r, p, y]}, !AngleAxis {angle_deg, axis}, !Identity {}.
_ROTATION_KEYS = {"Rpy": {"deg"}, "AngleAxis": {"angle_deg", "axis"}, "Identity": set()}


def _check_transform(node, where: str, source: str) -> None:
    """A deterministic pose in the world: `translation` (3 numbers) and a `rotation` tag."""
    if not isinstance(node, dict):
        raise ScenarioError(f"{source}: '{where}' must be a mapping with translation and "
                            f"rotation, got {_short(node)}")
    for key, value in node.items():
        path = f"{where}.{key}"
        if key == "base_frame":
            if value not in (None, "world"):
                raise ScenarioError(f"{source}: '{path}' = {_short(value)}: poses are in the "
                                    "world frame; omit base_frame or write 'world'")
        elif key == "translation":
            if isinstance(value, _Tagged):
                raise ScenarioError(f"{source}: '{path}' !{value.tag}: random poses are not "
                                    "supported; write [x, y, z] in metres")
            _check_numbers(value, path, source, 3)
        elif key == "rotation":
            if not isinstance(value, _Tagged) or value.tag not in _ROTATION_KEYS:
                got = f"!{value.tag}" if isinstance(value, _Tagged) else repr(value)
                raise ScenarioError(
                    f"{source}: '{path}' must be !Rpy {{deg: [roll, pitch, yaw]}}, "
                    f"!AngleAxis {{angle_deg: a, axis: [x, y, z]}} or !Identity {{}}, got {got}")
            fields = value.value or {}
            if not isinstance(fields, dict) or set(fields) != _ROTATION_KEYS[value.tag]:
                raise ScenarioError(
                    f"{source}: '{path}' !{value.tag} takes exactly: "
                    + (", ".join(sorted(_ROTATION_KEYS[value.tag])) or "nothing")
                    + f"; got {_short(fields)}")
            if "deg" in fields:
                _check_numbers(fields["deg"], f"{path}.deg", source, 3)
            if "axis" in fields:
                _check_numbers(fields["axis"], f"{path}.axis", source, 3)
                if not any(fields["axis"]):
                    raise ScenarioError(f"{source}: '{path}.axis' must not be zero")
                _check_numbers([fields["angle_deg"]], f"{path}.angle_deg", source, 1)
        else:
            raise ScenarioError(f"{source}: unknown key '{path}'; a pose takes: base_frame, "
                                "translation, rotation")


def _check_node(node, schema, where: str, source: str) -> None:
    """Raises ScenarioError when `node` (plain YAML data) does not fit `schema`."""
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if node is None and type(None) in args:
            return
        classes = [a for a in options if dc.is_dataclass(a)]
        if classes:
            if isinstance(node, _Tagged):
                match = [c for c in classes if c.__name__ == node.tag]
                if not match:
                    raise ScenarioError(
                        f"{source}: '{where}' has the unknown tag !{node.tag}; allowed: "
                        + ", ".join(f"!{c.__name__}" for c in classes))
                if not isinstance(node.value, dict):
                    raise ScenarioError(
                        f"{source}: '{where}' !{node.tag} needs a mapping of its fields, e.g. "
                        f"!{node.tag} {{}}; got {_short(node.value)}")
                _check_node(node.value, match[0], where, source)
                return
            if node is None:
                raise ScenarioError(
                    f"{source}: '{where}' must not be null; write one of "
                    + ", ".join(f"!{c.__name__} {{...}}" for c in classes))
            if len(classes) > 1 and node is not None:
                raise ScenarioError(
                    f"{source}: '{where}' needs a tag to choose its kind, one of "
                    + ", ".join(f"!{c.__name__}" for c in classes))
            _check_node(node, classes[0], where, source)
            return
        _check_node(node, options[0], where, source)
        return
    if schema is Transform:
        _check_transform(node, where, source)
        return
    if isinstance(node, _Tagged):
        raise ScenarioError(f"{source}: '{where}' does not take a tag (!{node.tag})")
    if isinstance(node, (dict, list)) and len(node) > MAX_ITEMS:
        raise ScenarioError(f"{source}: '{where}' has {len(node)} entries; at most {MAX_ITEMS} "
                            "are allowed")
    if dc.is_dataclass(schema) or hasattr(schema, "__fields__"):
        # Ours, or Drake's own config types (e.g. MultibodyPlantConfig).
        if not isinstance(node, dict):
            raise ScenarioError(
                f"{source}: '{where}' must be a mapping of {schema.__name__} fields, "
                f"got {_short(node)}")
        if dc.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
            fields = {f.name: hints[f.name] for f in dc.fields(schema)}
        else:
            fields = {f.name: f.type for f in schema.__fields__}
        for key, value in node.items():
            path = f"{where}.{key}" if where else str(key)
            if key not in fields:
                raise ScenarioError(
                    f"{source}: unknown key '{path}'; {schema.__name__} takes: "
                    + ", ".join(fields))
            _check_node(value, fields[key], path, source)
        return
    if origin is dict:
        if not isinstance(node, dict):
            raise ScenarioError(f"{source}: '{where}' must be a mapping, got {_short(node)}")
        for key, item in node.items():
            _check_node(key, args[0], f"{where} key", source)
            _check_node(item, args[1], f"{where}.{key}", source)
        return
    if origin is list:
        if not isinstance(node, list):
            raise ScenarioError(f"{source}: '{where}' must be a list, got {_short(node)}")
        for i, item in enumerate(node):
            _check_node(item, args[0], f"{where}[{i}]", source)
        return
    if schema is bool:
        if not isinstance(node, bool):
            raise ScenarioError(
                f"{source}: '{where}' must be true or false, got {_short(node)}")
        return
    if schema is float:
        # YAML 1.1 reads 1e5 (no dot) as a string; Drake's parser reads it as the number.
        if not (_is_number(node) or (isinstance(node, str) and _NUMBER.fullmatch(node))):
            raise ScenarioError(f"{source}: '{where}' must be a number, got {_short(node)} "
                                "(write e.g. 1.5, 1.0e5 or 100000)")
        return
    if schema is int:
        if isinstance(node, bool) or not isinstance(node, int):
            raise ScenarioError(f"{source}: '{where}' must be an integer, got {_short(node)}")
        return
    if schema is str:
        if not isinstance(node, str):
            raise ScenarioError(f"{source}: '{where}' must be a string, got {_short(node)}")
        return


def _count_nodes(data, limit: int) -> int:
    """The number of YAML nodes in `data` (a shared alias counted at each use), stopping at
    `limit` + 1 so that an alias bomb costs nothing."""
    count, stack = 0, [data]
    while stack and count <= limit:
        node = stack.pop()
        count += 1
        if isinstance(node, _Tagged):
            stack.append(node.value)
        elif isinstance(node, dict):
            stack.extend(node.keys())
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return count


def _parse_text(text: str, source: str, defaults: Scenario, empty_ok: bool = True) -> Scenario:
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_TEXT_BYTES:
        raise ScenarioError(f"{source}: {size} bytes of YAML; at most {MAX_TEXT_BYTES} are "
                            "allowed")
    if "\x00" in text:
        raise ScenarioError(f"{source}: contains NUL bytes; a scenario is YAML text")
    try:
        data = yaml.load(text, Loader=_TaggedLoader)
    except _DuplicateKey as e:
        raise ScenarioError(f"{source}: {e}") from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"{source}: not valid YAML: {e}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: the YAML is nested too deeply") from None
    if data is None:
        if not empty_ok:
            raise ScenarioError(f"{source}: the file is empty (no scenario fields); write {{}} "
                                "to run the defaults")
        return defaults
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping of Scenario fields, got "
                            f"{type(data).__name__}")
    if _count_nodes(data, MAX_NODES) > MAX_NODES:
        raise ScenarioError(f"{source}: more than {MAX_NODES} YAML nodes (aliases counted at "
                            "each use); that is not a scenario")
    _check_node(data, Scenario, "", source)
    try:
        # A file's `variants` replace the defaults instead of adding to them.
        return yaml_load_typed(schema=Scenario, data=text, defaults=defaults,
                               allow_schema_with_no_yaml=True, retain_map_defaults=False)
    except (RuntimeError, ValueError, TypeError, yaml.YAMLError) as e:
        raise ScenarioError(f"{source}: {e}") from None


def apply_scenario_text(scenario: Scenario, text: str, source: str) -> Scenario:
    """A copy of `scenario` with the YAML `text` applied on top, checked."""
    result = _parse_text(text, source, copy.deepcopy(scenario))
    validate_scenario(result, source)
    return result


def dump_scenario(s: Scenario) -> str:
    """The YAML of `s` that `apply_scenario_text(Scenario(), text)` reads back into an equal
    scenario (yaml_dump_typed leaves out a null field, which would then load as its
    default)."""
    text = yaml_dump_typed(s)
    nulls = [f.name for f in dc.fields(s) if getattr(s, f.name) is None]
    return text + "".join(f"{name}: null\n" for name in nulls)


def read_scenario_file(path: Path) -> str:
    """The text of a scenario file, or a ScenarioError saying why it is not one."""
    if path.is_dir():
        raise ScenarioError(f"{path}: is a folder, not a scenario file")
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    size = path.stat().st_size
    if size > MAX_TEXT_BYTES:
        raise ScenarioError(f"{path}: {size} bytes; a scenario file may have at most "
                            f"{MAX_TEXT_BYTES}")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path}: not a text file (not UTF-8 at byte {e.start})") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot be read: {e.strerror}") from None
    return text


def load_scenario(path: str | Path | None = None, scenario_text: str = "") -> Scenario:
    """Reads a scenario file (or the defaults when `path` is None), then applies
    `scenario_text` (YAML) on top, and checks the result: ranges (`validate_scenario`), then
    against the model files (`preflight.check_models`), for every variant too.

    The file must be valid on its own, so that an error is blamed on where it is written:
    the file, or --scenario-text."""
    from .preflight import check_models  # (loads Drake's multibody only here)

    scenario = Scenario()
    source = "scenario"
    if path is not None:
        path = Path(path)
        source = str(path)
        scenario = _parse_text(read_scenario_file(path), source, scenario, empty_ok=False)
        validate_scenario(scenario, source)
    if scenario_text:
        scenario = _parse_text(scenario_text, "--scenario-text", scenario)
        source = "--scenario-text" if path is None else f"{path} with --scenario-text"
        validate_scenario(scenario, "--scenario-text")
    if path is None and not scenario_text:
        validate_scenario(scenario, source)
    check_models(scenario, source)
    for name, text in scenario.variants.items():  # fail now, not after other variants ran
        if not name.strip() or "," in name:
            raise ScenarioError(f"{source}: variant name {name!r} must be non-empty and have "
                                "no comma (--variants takes a comma-separated list)")
        variant_source = f"{source}: variants.{name}"
        check_models(apply_scenario_text(scenario, text, variant_source), variant_source)
    return scenario


def range_error(field: str, value, low: float, high: float, low_open: bool = False) -> str | None:
    """Why `value` is not a finite number in [low, high] (or (low, high]); None if it is."""
    try:
        ok = (low < value if low_open else low <= value) and value <= high and \
            math.isfinite(value)
    except TypeError:
        ok = False
    if ok:
        return None
    bracket = "(" if low_open else "["
    return f"'{field}' = {value!r} is out of range; allowed {bracket}{low}, {high}]"


def _require(source: str, field: str, value: float, low: float, high: float,
             low_open: bool = False) -> None:
    error = range_error(field, value, low, high, low_open)
    if error:
        raise ScenarioError(f"{source}: {error}")


def _require_choice(source: str, field: str, value: str, choices) -> None:
    if value not in choices:
        raise ScenarioError(f"{source}: '{field}' = {value!r}; allowed: "
                            + ", ".join(repr(c) for c in choices))


def _validate_gains(source: str, where: str, g: ImpedanceGains) -> None:
    _require(source, f"{where}.translational_stiffness", g.translational_stiffness, 0.0, 1e5, True)
    _require(source, f"{where}.rotational_stiffness", g.rotational_stiffness, 0.0, 1e4, True)
    _require(source, f"{where}.damping_ratio", g.damping_ratio, 0.0, 2.0, True)
    _require(source, f"{where}.nullspace_joint", g.nullspace_joint, 1, 7)
    _require(source, f"{where}.nullspace_stiffness", g.nullspace_stiffness, 0.0, 1e4)
    _require(source, f"{where}.nullspace_damping", g.nullspace_damping, 0.0, 1e3)


# Drake's MultibodyPlantConfig: the strings it knows, and ranges of its numbers (Drake
# aborts the process, uncatchable, on a stiction_tolerance <= 0).
_PLANT_CHOICES = {
    "contact_model": ("point", "hydroelastic", "hydroelastic_with_fallback"),
    "discrete_contact_approximation": ("", "tamsi", "sap", "similar", "lagged"),
    "contact_surface_representation": ("triangle", "polygon"),
}
_PLANT_RANGES = {"penetration_allowance": (0.0, 1.0), "stiction_tolerance": (0.0, 1.0),
                 "sap_near_rigid_threshold": (0.0, 1e3)}


def _validate_pose(source: str, field: str, X: Transform) -> None:
    """A deterministic pose with finite values (programmatic scenarios skip the YAML walk)."""
    if X.base_frame not in (None, "world"):
        raise ScenarioError(f"{source}: '{field}.base_frame' = {X.base_frame!r}: poses are in "
                            "the world frame")
    if not X.IsDeterministic():  # (GetDeterministicValue would abort the process)
        raise ScenarioError(f"{source}: '{field}' is random; give a fixed pose")
    rotation = X.rotation.value
    values = list(X.translation) + list(getattr(rotation, "deg", [])) + \
        [getattr(rotation, "angle_deg", 0.0)] + list(getattr(rotation, "axis", []))
    if not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"{source}: '{field}' has a value that is not finite: "
                            f"translation {list(X.translation)}, rotation {rotation}")
    if hasattr(rotation, "axis") and not any(rotation.axis):
        raise ScenarioError(f"{source}: '{field}.rotation.axis' must not be zero")


def validate_scenario(s: Scenario, source: str = "scenario") -> None:
    """Range checks of every number a user sets; raises ScenarioError naming the field."""
    _validate_pose(source, "surface.X_WS", s.surface.X_WS)
    for name, choices in _PLANT_CHOICES.items():
        _require_choice(source, f"plant_config.{name}", getattr(s.plant_config, name), choices)
    for name, (low, high) in _PLANT_RANGES.items():
        _require(source, f"plant_config.{name}", getattr(s.plant_config, name), low, high,
                 True)
    _require_choice(source, "safety.on_limit", s.safety.on_limit, ON_LIMIT_CHOICES)
    _require(source, "safety.max_contact_force", s.safety.max_contact_force, 0.0, 1e4, True)
    if len(s.robot.q0_deg) != 7:
        raise ScenarioError(f"{source}: 'robot.q0_deg' needs 7 joint angles, got "
                            f"{len(s.robot.q0_deg)}")
    for i, q in enumerate(s.robot.q0_deg):
        _require(source, f"robot.q0_deg[{i}]", q, -180.0, 180.0)
    for name in ("uv", "center_uv", "amplitude_uv", "frequency_ratio"):
        for i, value in enumerate(getattr(s.path, name, [])):
            if not math.isfinite(value):
                raise ScenarioError(f"{source}: 'path.{name}[{i}]' must be finite")
    _require(source, "robot.motor_inertia_scale", s.robot.motor_inertia_scale, 0.0, 1.0)
    if s.robot.pad_hydroelastic_modulus is not None:
        _require(source, "robot.pad_hydroelastic_modulus", s.robot.pad_hydroelastic_modulus,
                 1e5, 1e9)
    if s.robot.pad_dissipation is not None:
        _require(source, "robot.pad_dissipation", s.robot.pad_dissipation, 0.0, 1e3)
    _require(source, "duration", s.duration, *DURATION_RANGE, True)
    _require(source, "controller_rate", s.controller_rate, 100.0, 10000.0)
    _require(source, "torque_loop_rate", s.torque_loop_rate, 100.0, 20000.0)
    ratio = s.torque_loop_rate / s.controller_rate
    if abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(
            f"{source}: 'torque_loop_rate' ({s.torque_loop_rate}) must be an integer multiple "
            f"of 'controller_rate' ({s.controller_rate})")
    _require(source, "log_rate", s.log_rate, 1.0, s.torque_loop_rate)
    _require(source, "max_jbar_condition", s.max_jbar_condition, 10.0, 1e12)
    _require(source, "controller_model.tool_mass_scale", s.controller_model.tool_mass_scale,
             0.0, 10.0, True)
    _validate_gains(source, "impedance", s.impedance)
    c = s.controller
    if isinstance(c, CartesianImpedance):
        _require(source, "controller.normal_stiffness", c.normal_stiffness, 0.0, 1e5, True)
    elif isinstance(c, HybridForceImpedance):
        _require(source, "controller.force_pi.kp", c.force_pi.kp, 0.0, 10.0)
        _require(source, "controller.force_pi.ki", c.force_pi.ki, 0.0, 1000.0)
        _require(source, "controller.force_pi.integral_limit", c.force_pi.integral_limit,
                 0.0, 1000.0)
        _require(source, "controller.force_pi.contact_threshold",
                 c.force_pi.contact_threshold, 0.0, 100.0)
    elif isinstance(c, Conventional):
        _require(source, "controller.kp", c.kp, 0.0, 10.0)
        _require(source, "controller.ki", c.ki, 0.0, 1000.0)
        _require(source, "controller.kd", c.kd, 0.0, 1.0)
        _require(source, "controller.derivative_cutoff_hz", c.derivative_cutoff_hz,
                 0.1, s.controller_rate / 2, True)
        _require(source, "controller.integral_limit", c.integral_limit, 0.0, 1000.0)
        _require(source, "controller.contact_threshold", c.contact_threshold, 0.0, 100.0)
        _require(source, "controller.normal_damping_stiffness", c.normal_damping_stiffness,
                 0.0, 1e5)
    if s.approach is not None:
        a = s.approach
        _require(source, "approach.duration", a.duration, 0.05, 60.0)
        _require(source, "approach.depth", a.depth, 0.0, 0.05)
        _require(source, "approach.hold", a.hold, 0.0, 60.0)
        _require(source, "approach.controller.normal_stiffness", a.controller.normal_stiffness,
                 0.0, 1e5, True)
        b = a.activation
        _require(source, "approach.activation.threshold", b.threshold, 0.0, 100.0, True)
        _require(source, "approach.activation.dwell", b.dwell, 0.0, 10.0)
        _require(source, "approach.activation.blend_time", b.blend_time, 0.001, 10.0)
        _require(source, "approach.activation.loss_threshold", b.loss_threshold, 0.0,
                 b.threshold)
        _require(source, "approach.activation.loss_timeout", b.loss_timeout, 0.0, 10.0)
        if isinstance(s.controller, (HybridForceImpedance, Conventional)):
            if a.controller.normal_stiffness * a.depth <= b.threshold:
                raise ScenarioError(
                    f"{source}: 'approach.depth' ({a.depth} m) times "
                    f"'approach.controller.normal_stiffness' ({a.controller.normal_stiffness} "
                    f"N/m) must exceed 'approach.activation.threshold' ({b.threshold} N), or "
                    "the force controller never takes over")
            if a.hold < b.dwell + b.blend_time:
                raise ScenarioError(
                    f"{source}: 'approach.hold' ({a.hold} s) must be at least "
                    f"'approach.activation.dwell' + 'blend_time' ({b.dwell + b.blend_time} s), "
                    "so that the path starts under force control")
    p = s.path
    if isinstance(p, Hold):
        if len(p.uv) != 2:
            raise ScenarioError(f"{source}: 'path.uv' needs 2 surface coordinates")
    else:
        for name in ("center_uv", "amplitude_uv", "frequency_ratio"):
            if hasattr(p, name) and len(getattr(p, name)) != 2:
                raise ScenarioError(f"{source}: 'path.{name}' needs 2 values")
        for name, low, high in (("radius", 0.0, 0.5), ("half_angle_deg", 0.0, 180.0)):
            if hasattr(p, name):
                _require(source, f"path.{name}", getattr(p, name), low, high, True)
        if isinstance(p, Arc):
            _require(source, "path.center_angle_deg", p.center_angle_deg, -360.0, 360.0)
        if isinstance(p, Lissajous):
            if not any(p.amplitude_uv):
                raise ScenarioError(f"{source}: 'path.amplitude_uv' must not be all zero")
            for i in range(2):
                _require(source, f"path.amplitude_uv[{i}]", p.amplitude_uv[i], 0.0, 2.0)
                _require(source, f"path.frequency_ratio[{i}]", p.frequency_ratio[i], 0.0, 10.0,
                         True)
        _require(source, "path.peak_speed", p.peak_speed, 0.0, 5.0, True)
        _require(source, "path.revolutions", p.revolutions, 0.0, 1000.0, True)
        _require(source, "path.ramp_time", p.ramp_time, 0.01, 60.0)
    _require(source, "speed_scale", s.speed_scale, *SPEED_SCALE_RANGE, True)
    _require(source, "settle_time", s.settle_time, 0.0, 60.0)
    z = s.sensing
    for name in ("position_noise_std", "velocity_noise_std", "torque_noise_std"):
        _require(source, f"sensing.{name}", getattr(z, name), 0.0, 10.0)
    _require(source, "sensing.seed", z.seed, 0, 2 ** 31)
    if (z.position_noise_std or z.velocity_noise_std or z.torque_noise_std) and \
            not z.measurement_delay:
        raise ScenarioError(f"{source}: sensing noise needs 'sensing.measurement_delay: "
                            "true' (the noise is added by the sampling sensors)")
    f = z.force_source
    if isinstance(f, MomentumObserver):
        _require(source, "sensing.force_source.gain", f.gain, 0.0, 1e5, True)
    elif isinstance(f, WristFTSensor):
        _require(source, "sensing.force_source.force_noise_std", f.force_noise_std, 0.0, 100.0)
        _require(source, "sensing.force_source.torque_noise_std", f.torque_noise_std, 0.0,
                 10.0)
        _require(source, "sensing.force_source.cutoff_hz", f.cutoff_hz, 0.0,
                 s.controller_rate / 2)
    if isinstance(s.torque_loop, FlexibleJoint):
        drive = s.torque_loop.drive
        try:
            drive.validate()
        except ValueError as e:
            raise ScenarioError(f"{source}: 'torque_loop.drive': {e}") from None
        if drive.inertia_scale != s.robot.motor_inertia_scale:
            raise ScenarioError(
                f"{source}: 'torque_loop.drive.inertia_scale' ({drive.inertia_scale}) must "
                f"equal 'robot.motor_inertia_scale' ({s.robot.motor_inertia_scale}): the "
                "controllers' model carries the shaped motor inertia B_theta")
    f = s.desired_force
    _require(source, "desired_force.ramp_time", f.ramp_time, 0.0, 60.0)
    if isinstance(f, ConstantForce):
        _require(source, "desired_force.value", f.value, 0.0, 200.0)
    else:
        if len(f.values) != len(f.times) + 1:
            raise ScenarioError(f"{source}: 'desired_force' needs one more value than times, "
                                f"got {len(f.values)} values and {len(f.times)} times")
        for i, value in enumerate(f.values):
            _require(source, f"desired_force.values[{i}]", value, 0.0, 200.0)
        if any(b - a < f.ramp_time for a, b in zip(f.times, f.times[1:])) or \
                any(t < 0.0 for t in f.times):
            raise ScenarioError(f"{source}: 'desired_force.times' must be >= 0 and at least "
                                f"ramp_time ({f.ramp_time} s) apart, got {f.times}")
    highest = f.value if isinstance(f, ConstantForce) else max(f.values, default=0.0)
    if not highest < s.safety.max_contact_force:
        raise ScenarioError(f"{source}: 'safety.max_contact_force' ({s.safety.max_contact_force}"
                            f" N) must exceed the desired force ({highest} N)")


def path_start_time(s: Scenario) -> float:
    """When the path (the fast phase) begins [s]: after the approach and its hold, or after
    `settle_time` when the scenario has no approach."""
    return s.settle_time if s.approach is None else s.approach.duration + s.approach.hold

