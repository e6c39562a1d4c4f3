"""The scenario schema: one typed description of a whole diagram.

A scenario names the arm (a tagged union: `!Lwr4Plus` or `!Panda`, each entry holding its
model file, frames, q0, null-space joint and torque loop) and the tool, the surface (a tagged
union: `!Plane`, `!Cylinder` or `!Sphere`), the controller (a tagged union:
`!HybridForceImpedance`, `!Conventional`, `!CartesianImpedance`, `!GravityCompensation`), the
desired motion (an optional approach, then a path on the surface), the desired force, the
rates and the plant/contact settings.

Naming rule: a schema type is named as its YAML tag (the file format's vocabulary); what is
built from it is named for its role (`surfaces.PlaneGeometry`, `observer.MomentumObserverSystem`,
`force_pi.ForcePIController`, `control_laws.force_pi`).

This module is data only: it imports no Drake systems and no runtime module, so a tool can
read, write and check scenarios without building anything.

Every field is declared with `param`: its default, unit, one line of meaning and, for a
number, its allowed range (a bound may name a sibling field), or its choices. That one
declaration is both what `check_declared` enforces (UserError naming the field and the
allowed range) and what `hfic schema --markdown` prints as docs/scenario-reference.md.
`scenario_loader.validate_scenario` walks the tree: `check_declared`, then each dataclass's
`validate(source, where)` for what a range cannot say (list lengths, finite poses, checks
across fields), `Scenario.validate` last.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed

NUM_JOINTS = 7  # every arm of the schema: the laws have one null-space direction


class UserError(ValueError):
    """An error the user causes and can fix, before anything runs: a scenario's field, a flag,
    a file or a folder. The message names where it is written (the file, the field, the flag)
    and what is allowed; the command line prints it as one line, `hfic: error: ...`, exit 2."""


# The simulated time of one run, for the scenario's `duration` and the --duration flag.
DURATION_RANGE = (0.0, 600.0)  # [s], open at 0
SPEED_SCALE_RANGE = (0.0, 20.0)  # open at 0; also hfic speed-limit's --scales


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
    close = ")" if high == math.inf else "]"  # (a value must be finite)
    return f"'{field}' = {value!r} is out of range; allowed {bracket}{low}, {high}{close}"


def _require(source: str, field: str, value: float, low: float, high: float,
             low_open: bool = False) -> None:
    error = range_error(field, value, low, high, low_open)
    if error:
        raise UserError(f"{source}: {error}")


def param(default=dc.MISSING, *, factory=dc.MISSING, meaning: str, unit: str = "",
          range: tuple | None = None, low_open: bool = False, choices: tuple = (),
          note: str = ""):
    """A schema field: `default` (or `factory`), its `meaning` (one line), `unit`, and what
    `check_declared` allows: `range` (low, high) closed (open at low with `low_open`; a
    bound may be the name of a sibling field; a list is checked entry by entry; null is not
    checked) or `choices`. `note`: a constraint that `validate` checks in code."""
    return dc.field(default=default, default_factory=factory, metadata=dict(
        meaning=meaning, unit=unit, range=range, low_open=low_open, choices=choices,
        note=note))


def check_declared(node, source: str, where: str) -> None:
    """The declared range or choices of each field of the dataclass `node` (see `param`)."""
    for f in dc.fields(node):
        value, m = getattr(node, f.name), f.metadata
        name = f"{where}.{f.name}" if where else f.name
        if value is None or not m:
            continue
        if m["choices"]:
            _require_choice(source, name, value, m["choices"])
        if m["range"]:
            low, high = (getattr(node, b) if isinstance(b, str) else b for b in m["range"])
            if isinstance(value, list):
                for i, v in enumerate(value):
                    _require(source, f"{name}[{i}]", v, low, high, m["low_open"])
            else:
                _require(source, name, value, low, high, m["low_open"])


def _require_choice(source: str, field: str, value: str, choices) -> None:
    if value not in choices:
        raise UserError(f"{source}: '{field}' = {value!r}; allowed: "
                            + ", ".join(repr(c) for c in choices))


def _require_finite(source: str, field: str, values) -> None:
    for i, value in enumerate(values):
        if not math.isfinite(value):
            raise UserError(f"{source}: '{field}[{i}]' must be finite")


def _require_length(source: str, field: str, values, n: int, what: str = "values") -> None:
    if len(values) != n:
        raise UserError(f"{source}: '{field}' needs {n} {what}")


def _transform(xyz, rpy_deg=(0.0, 0.0, 0.0)) -> Transform:
    return yaml_load_typed(
        schema=Transform,
        data=f"translation: {list(xyz)}\nrotation: !Rpy {{deg: {list(rpy_deg)}}}",
    )


def _validate_pose(source: str, field: str, X: Transform) -> None:
    """A deterministic pose with finite values (programmatic scenarios skip the YAML walk)."""
    if X.base_frame not in (None, "world"):
        raise UserError(f"{source}: '{field}.base_frame' = {X.base_frame!r}: poses are in "
                            "the world frame")
    if not X.IsDeterministic():  # (GetDeterministicValue would abort the process)
        raise UserError(f"{source}: '{field}' is random; give a fixed pose")
    rotation = X.rotation.value
    values = list(X.translation) + list(getattr(rotation, "deg", [])) + \
        [getattr(rotation, "angle_deg", 0.0)] + list(getattr(rotation, "axis", []))
    if not all(math.isfinite(v) for v in values):
        raise UserError(f"{source}: '{field}' has a value that is not finite: "
                            f"translation {list(X.translation)}, rotation {rotation}")
    if hasattr(rotation, "axis") and not any(rotation.axis):
        raise UserError(f"{source}: '{field}.rotation.axis' must not be zero")


# ---------------------------------------------------------------------------------------------
# Robot and surfaces.


@dc.dataclass
class JointFriction:
    """Link-side friction of each joint, A1 ... A7, in the plant only (friction.py): Coulomb
    (sticks below it) and viscous, both times `scale`. The defaults are frictionless. The
    torque loop's `friction_compensation` removes its own motor-side viscous friction only."""

    coulomb: list[float] = param(factory=lambda: [0.0] * NUM_JOINTS, unit="Nm",
                                 range=(0.0, 50.0), note="7 values",
                                 meaning="Coulomb friction torque of each joint")
    viscous: list[float] = param(factory=lambda: [0.0] * NUM_JOINTS, unit="Nm s/rad",
                                 range=(0.0, 50.0), note="7 values",
                                 meaning="viscous friction of each joint")
    scale: float = param(1.0, range=(0.0, 10.0),
                         meaning="multiplies both (a sweep's one knob)")

    def validate(self, source: str, where: str) -> None:
        for name in ("coulomb", "viscous"):
            _require_length(source, f"{where}.{name}", getattr(self, name), NUM_JOINTS,
                            "joint values")

    def torques(self) -> tuple[np.ndarray, np.ndarray]:
        """(Coulomb [Nm], viscous [Nm s/rad]) per joint, scaled."""
        return (self.scale * np.asarray(self.coulomb, dtype=float),
                self.scale * np.asarray(self.viscous, dtype=float))


@dc.dataclass
class ControllerModel:
    """How the controllers' model of the arm differs from the simulated arm (robustness
    studies); the defaults make it exact."""

    tool_mass_scale: float = param(1.0, range=(0.0, 10.0), low_open=True,
                                   meaning="the model's tool mass (and inertia) / the true one")
    link_mass_scale: float = param(1.0, range=(0.0, 10.0), low_open=True,
                                   meaning="every arm link's mass in the model / the true one "
                                   "(model_error.py)")
    link_inertia_scale: float = param(
        1.0, range=(0.0, 10.0), low_open=True,
        meaning="every link's rotational inertia about its centre of mass in the model / the "
        "true one")
    # (1 - 3 std > 0: every drawn mass stays positive)
    link_error_std: float = param(
        0.0, range=(0.0, 0.3), meaning="on top: each link's mass and inertia times 1 + std z, "
        "z standard normal clipped to +-3, drawn once from link_error_seed")
    link_error_seed: int = param(0, range=(0, 2 ** 31), meaning="of the per-link errors")
    tool_com_offset: list[float] = param(
        factory=lambda: [0.0, 0.0, 0.0], unit="m", range=(-0.2, 0.2), note="3 values",
        meaning="the model tool's centre of mass minus the true one, in the tool body frame")
    surface_offset: float = param(
        0.0, unit="m", range=(-0.05, 0.05),
        meaning="the believed surface (the laws' Phi(q), the planned path) against the real "
        "one, along the normal: positive, the real surface lies beyond the believed one in "
        "the direction the tool pushes")
    surface_tilt_deg: float = param(
        0.0, unit="deg", range=(-10.0, 10.0),
        meaning="the believed surface rotated about the real one's first tangent through its "
        "point (u, v) = (0, 0)")

    def validate(self, source: str, where: str) -> None:
        _require_length(source, f"{where}.tool_com_offset", self.tool_com_offset, 3,
                        "coordinates [m]")


class _SurfaceEntry:
    """The check every surface entry shares (the fields are each entry's own)."""

    def validate(self, source: str, where: str) -> None:
        _validate_pose(source, f"{where}.X_WS", self.X_WS)


@dc.dataclass
class Plane(_SurfaceEntry):
    """A flat table: the plane is the top face of the model's `surface` box."""

    model: str = param("package://hfic_drake/table.sdf",
                       meaning="model file with one link and a collision geometry 'surface' "
                       "(Box or HalfSpace)")
    X_WS: Transform = param(factory=lambda: _transform([0.55, 0.0, 0.25]), unit="m, deg",
                            meaning="pose of the model frame (on the top face, z the outward "
                            "normal) in the world")

    SHAPES = ("Box", "HalfSpace")  # the Drake shapes its `surface` geometry may have


@dc.dataclass
class Cylinder(_SurfaceEntry):
    """A horizontal cylinder: the model's `surface` cylinder; its axis is the model's x."""

    model: str = param("package://hfic_drake/cylinder.sdf",
                       meaning="model file with one link and a Cylinder collision geometry "
                       "'surface'")
    X_WS: Transform = param(factory=lambda: _transform([0.55, 0.0, 0.15]), unit="m, deg",
                            meaning="pose of the model frame (on the axis at mid-length) in the "
                            "world")

    SHAPES = ("Cylinder",)


@dc.dataclass
class Sphere(_SurfaceEntry):
    """A ball (a dome): the model's `surface` sphere; the path's (u, v) are its azimuth about
    world z from world x and its elevation (rad), in the upper half."""

    model: str = param("package://hfic_drake/sphere.sdf",
                       meaning="model file with one link and a Sphere collision geometry "
                       "'surface'")
    X_WS: Transform = param(factory=lambda: _transform([0.55, 0.0, 0.1]), unit="m, deg",
                            meaning="pose of the model frame (the sphere's centre) in the "
                            "world")

    SHAPES = ("Sphere",)


Surface = Plane | Cylinder | Sphere


# ---------------------------------------------------------------------------------------------
# Controllers.


@dc.dataclass
class ImpedanceGains:
    """Cartesian impedance of the free directions (seed Table I, experiment column), shared
    by every controller of a scenario so that comparisons differ only in the force law."""

    translational_stiffness: float = param(1500.0, unit="N/m", range=(0.0, 1e5), low_open=True,
                                           meaning="stiffness of the free translations")
    rotational_stiffness: float = param(300.0, unit="Nm/rad", range=(0.0, 1e4), low_open=True,
                                        meaning="stiffness of the rotations")
    damping_ratio: float = param(0.7, range=(0.0, 2.0), low_open=True,
                                 meaning="modal damping ratio (double diagonalization)")
    # Null space (seed footnote 5): joint impedance of the redundant coordinate q_v, the
    # arm's `robot.arm.nullspace_joint`.
    nullspace_stiffness: float = param(20.0, unit="Nm/rad", range=(0.0, 1e4),
                                       meaning="null-space joint stiffness of q_v")
    nullspace_damping: float = param(5.0, unit="Nm s/rad", range=(0.0, 1e3),
                                     meaning="null-space joint damping of q_v")


@dc.dataclass
class CartesianImpedance:
    """Gravity-compensated Cartesian impedance, seed eq. (3)-(4), stiff in all 6 directions.

    Closes contact by a set-point below the surface (the approach's `depth`)."""

    normal_stiffness: float = param(1500.0, unit="N/m", range=(0.0, 1e5), low_open=True,
                                    meaning="stiffness along the surface normal")


def _integral_limit():
    return param(20.0, unit="N", range=(0.0, 1000.0),
                 meaning="anti-windup clamp of ki * integral")


def _contact_threshold():
    return param(1.0, unit="N", range=(0.0, 100.0),
                 meaning="below this measured force the integrator resets")


@dc.dataclass
class ForcePI:
    """Optional PI force loop on the constraint force, seed eq. (20); zero gains = off."""

    kp: float = param(0.0, range=(0.0, 10.0), meaning="proportional gain of the force error")
    ki: float = param(0.0, unit="1/s", range=(0.0, 1000.0),
                      meaning="integral gain of the force error")
    integral_limit: float = _integral_limit()
    contact_threshold: float = _contact_threshold()


@dc.dataclass
class HybridForceImpedance:
    """The seed's hybrid force-impedance controller, eq. (15)-(19), plus (20)."""

    force_pi: ForcePI = param(factory=ForcePI, meaning="the PI force loop of eq. (20)")
    # Ablations of eq. (19).
    velocity_coupling: bool = param(True, meaning="keep eq. (19)'s velocity coupling "
                                    "Lambda (J M^-1 C - Jdot) qdot (false: ablation)")
    external_force_coupling: bool = param(True, meaning="keep eq. (19)'s coupling with the "
                                          "external forces of the free directions")


@dc.dataclass
class Conventional:
    """The baseline: Cartesian impedance with zero normal stiffness plus an explicit force
    PID loop, seed eq. (3)-(6); gravity compensation only."""

    kp: float = param(0.0, range=(0.0, 10.0), meaning="K_fp, proportional force gain")
    ki: float = param(0.0, unit="1/s", range=(0.0, 1000.0), meaning="K_fi, integral force gain")
    kd: float = param(0.0, unit="s", range=(0.0, 1.0),
                      meaning="K_fd, derivative gain on the low-passed force error")
    derivative_cutoff_hz: float = param(20.0, unit="Hz", range=(0.1, 1e6), low_open=True,
                                        note="<= controller_rate / 2",
                                        meaning="low-pass of the force before differentiation")
    integral_limit: float = _integral_limit()
    contact_threshold: float = _contact_threshold()
    # 0 is the double diagonalization of eq. (4) with the zero normal stiffness (the normal
    # mode is left undamped, the seed's "zero stiffness and superposition").
    normal_damping_stiffness: float = param(
        0.0, unit="N/m", range=(0.0, 1e5),
        meaning="stiffness used only to design the damping along the (springless) normal; "
        "0 leaves it undamped, 1500 damps it like a translation")


@dc.dataclass
class GravityCompensation:
    """tau = g(q) only (eq. (3) with F_imp = 0): the arm floats."""


Controller = HybridForceImpedance | Conventional | CartesianImpedance | GravityCompensation
# The controllers that regulate the contact force (they take the force loop's activation and
# hand over from an approach's impedance controller).
FORCE_CONTROLLERS = (HybridForceImpedance, Conventional)


# ---------------------------------------------------------------------------------------------
# Desired motion and force.


@dc.dataclass
class Activation:
    """Smooth switch from the approach's impedance controller to the force controller."""

    threshold: float = param(2.0, unit="N", range=(0.0, 100.0), low_open=True,
                             meaning="contact is made when the measured force exceeds this...")
    dwell: float = param(0.05, unit="s", range=(0.0, 10.0), meaning="...for this long")
    blend_time: float = param(0.2, unit="s", range=(0.001, 10.0),
                              meaning="minimum-jerk transition of the activation 0 -> 1")
    loss_threshold: float = param(0.5, unit="N", range=(0.0, "threshold"),
                                  meaning="contact is lost below this force...")
    loss_timeout: float = param(0.1, unit="s", range=(0.0, 10.0),
                                meaning="...for this long (then the activation returns to 0)")


@dc.dataclass
class Approach:
    """From the initial TCP pose to the path start, `depth` below the surface, minimum jerk.

    A force controller (hybrid or conventional) takes over from `controller` once contact is
    made, through the activation blending."""

    duration: float = param(1.5, unit="s", range=(0.05, 60.0),
                            meaning="time from the initial pose to the path start")
    depth: float = param(0.005, unit="m", range=(0.0, 0.05),
                         note="normal_stiffness * depth > activation.threshold",
                         meaning="set-point below the surface (closes contact under impedance)")
    hold: float = param(0.5, unit="s", range=(0.0, 60.0),
                        note=">= activation.dwell + activation.blend_time",
                        meaning="dwell at the path start before the path begins")
    controller: CartesianImpedance = param(factory=CartesianImpedance,
                                           meaning="the impedance controller of the approach")
    activation: Activation = param(factory=Activation,
                                   meaning="the hand-over to the force controller")

    def validate_hand_over(self, source: str, where: str) -> None:
        """With a force controller: the approach must make contact, and hand over before the
        path starts."""
        a, b = self, self.activation
        if a.controller.normal_stiffness * a.depth <= b.threshold:
            raise UserError(
                f"{source}: '{where}.depth' ({a.depth} m) times "
                f"'{where}.controller.normal_stiffness' ({a.controller.normal_stiffness} "
                f"N/m) must exceed '{where}.activation.threshold' ({b.threshold} N), or "
                "the force controller never takes over")
        if a.hold < b.dwell + b.blend_time:
            raise UserError(
                f"{source}: '{where}.hold' ({a.hold} s) must be at least "
                f"'{where}.activation.dwell' + 'blend_time' ({b.dwell + b.blend_time} s), "
                "so that the path starts under force control")


def _peak_speed(default: float, where: str = "at cruise"):
    return param(default, unit="m/s", range=(0.0, 5.0), low_open=True,
                 meaning=f"TCP speed {where} (times the scenario's speed_scale)")


def _revolutions(default: float, what: str):
    return param(default, range=(0.0, 1000.0), low_open=True, meaning=what)


def _ramp_time():
    return param(0.5, unit="s", range=(0.01, 60.0), meaning="smooth speed-up and slow-down")


def _center_uv(default, what: str = "centre in the surface coordinates"):
    return param(factory=lambda: list(default), unit="m", note="2 finite values", meaning=what)


@dc.dataclass
class Hold:
    """Stay at a point of the surface."""

    uv: list[float] = _center_uv([0.0, 0.0], "the point, in the surface coordinates")

    def validate(self, source: str, where: str) -> None:
        _require_finite(source, f"{where}.uv", self.uv)
        _require_length(source, f"{where}.uv", self.uv, 2, "surface coordinates")


@dc.dataclass
class Circle:
    """A circle in the surface coordinates (u, v), run at constant speed between smooth ramps;
    it starts at angle 0, (center_u + radius, center_v)."""

    center_uv: list[float] = _center_uv([0.0, 0.0])
    radius: float = param(0.08, unit="m", range=(0.0, 0.5), low_open=True, meaning="radius")
    peak_speed: float = _peak_speed(0.5)
    revolutions: float = _revolutions(3.0, "turns")
    ramp_time: float = _ramp_time()

    def validate(self, source: str, where: str) -> None:
        _require_finite(source, f"{where}.center_uv", self.center_uv)
        _require_length(source, f"{where}.center_uv", self.center_uv, 2)


@dc.dataclass
class Lissajous:
    """u = c_u + A_u sin(a th), v = c_v + A_v sin(b th) with th(t) rising smoothly to a
    constant rate; frequency_ratio [1, 2] is a figure-eight (the seed's Exp. 1 and 3). The
    rate is set so that the TCP's fastest point moves at peak_speed on the surface."""

    center_uv: list[float] = _center_uv([0.0, 0.0])
    amplitude_uv: list[float] = param(factory=lambda: [0.12, 0.06], unit="m",
                                      range=(0.0, 2.0), note="2 values, not both zero",
                                      meaning="amplitudes A_u, A_v")
    frequency_ratio: list[float] = param(factory=lambda: [1.0, 2.0], range=(0.0, 10.0),
                                         low_open=True, note="2 values",
                                         meaning="a, b: [1, 2] is a figure-eight")
    peak_speed: float = _peak_speed(0.5, "at the fastest point")
    revolutions: float = _revolutions(3.0, "periods of th")
    ramp_time: float = _ramp_time()

    def validate(self, source: str, where: str) -> None:
        for name in ("center_uv", "amplitude_uv", "frequency_ratio"):
            _require_finite(source, f"{where}.{name}", getattr(self, name))
        for name in ("center_uv", "amplitude_uv", "frequency_ratio"):
            _require_length(source, f"{where}.{name}", getattr(self, name), 2)
        if not any(self.amplitude_uv):
            raise UserError(f"{source}: '{where}.amplitude_uv' must not be all zero")


@dc.dataclass
class Arc:
    """Back-and-forth sweeps along a circular arc: the polar angle is
    center_angle + half_angle sin(th), so the TCP stops smoothly at each end (Exp. 2)."""

    center_uv: list[float] = _center_uv([-0.1, 0.0], "the circle's centre")
    radius: float = param(0.2, unit="m", range=(0.0, 0.5), low_open=True,
                          meaning="the circle's radius")
    center_angle_deg: float = param(0.0, unit="deg", range=(-360.0, 360.0),
                                    meaning="polar angle of the arc's middle")
    half_angle_deg: float = param(30.0, unit="deg", range=(0.0, 180.0), low_open=True,
                                  meaning="half the arc's opening")
    peak_speed: float = _peak_speed(0.3, "at the middle of the arc")
    revolutions: float = _revolutions(2.0, "back-and-forth sweeps")
    ramp_time: float = _ramp_time()

    def validate(self, source: str, where: str) -> None:
        _require_finite(source, f"{where}.center_uv", self.center_uv)
        _require_length(source, f"{where}.center_uv", self.center_uv, 2)


SurfacePath = Hold | Circle | Lissajous | Arc


@dc.dataclass
class ConstantForce:
    """A constant F^des, reached by a minimum-jerk ramp from zero at t = 0."""

    value: float = param(10.0, unit="N", range=(0.0, 200.0),
                         note="< safety.max_contact_force", meaning="pushed into the surface")
    ramp_time: float = param(0.2, unit="s", range=(0.0, 60.0), meaning="the ramp from zero")

    def highest(self) -> float:
        return self.value


@dc.dataclass
class ForceSteps:
    """F^des(t) moving between levels: from 0 to values[0] at t = 0 (as ConstantForce), then
    to values[i] at times[i] (seconds after the path begins), each move a minimum-jerk ramp
    of ramp_time."""

    values: list[float] = param(factory=lambda: [10.0, 5.0], unit="N", range=(0.0, 200.0),
                                note="one more than times", meaning="the levels")
    times: list[float] = param(factory=lambda: [1.0], unit="s",
                               note=">= 0, at least ramp_time apart",
                               meaning="when each move begins, after the path start")
    ramp_time: float = param(0.2, unit="s", range=(0.0, 60.0), meaning="of each move")

    def validate(self, source: str, where: str) -> None:
        if len(self.values) != len(self.times) + 1:
            raise UserError(f"{source}: '{where}' needs one more value than times, got "
                                f"{len(self.values)} values and {len(self.times)} times")
        if any(b - a < self.ramp_time for a, b in zip(self.times, self.times[1:])) or \
                any(t < 0.0 for t in self.times):
            raise UserError(f"{source}: '{where}.times' must be >= 0 and at least "
                                f"ramp_time ({self.ramp_time} s) apart, got {self.times}")

    def highest(self) -> float:
        return max(self.values, default=0.0)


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

    gain: float = param(100.0, unit="1/s", range=(0.0, 1e5), low_open=True,
                        meaning="K_O: the estimate is tau_ext low-passed at K_O")
    include_coriolis: bool = param(True, meaning="false drops the C^T qdot term (ablation)")


@dc.dataclass
class WristFTSensor:
    """A force-torque sensor between flange and tool (ft_sensor.py), tool load removed."""

    force_noise_std: float = param(0.0, unit="N", range=(0.0, 100.0),
                                   meaning="white noise on each force component")
    torque_noise_std: float = param(0.0, unit="Nm", range=(0.0, 10.0),
                                    meaning="white noise on each torque component")
    cutoff_hz: float = param(0.0, unit="Hz", range=(0.0, 1e6), note="<= controller_rate / 2",
                             meaning="first-order low-pass; 0: none")


ForceSource = MomentumObserver | WristFTSensor | GroundTruth


@dc.dataclass
class Sensing:
    """What the controllers measure: the contact wrench's source and the joint sensors."""

    force_source: ForceSource = param(
        factory=MomentumObserver, meaning="where the controllers' contact wrench comes from")
    measurement_delay: bool = param(
        True, meaning="sample the joint state (and the observer's torque) at the controller "
        "rate and hold it: one tick of delay, as on the robot")
    position_noise_std: float = param(0.0, unit="rad", range=(0.0, 10.0),
                                      meaning="white noise per sample of each joint angle")
    velocity_noise_std: float = param(0.0, unit="rad/s", range=(0.0, 10.0),
                                      meaning="white noise per sample of each joint speed")
    torque_noise_std: float = param(0.0, unit="Nm", range=(0.0, 10.0),
                                    meaning="white noise per sample of each joint torque")
    seed: int = param(0, range=(0, 2 ** 31), meaning="of the noise generators")
    command_delay_ticks: int = param(
        0, unit="ticks", range=(0, 100),
        meaning="whole controller ticks between the command and the torque loop, on top of "
        "the measurement delay")
    force_bias: float = param(
        0.0, unit="N", range=(-100.0, 100.0),
        meaning="added to the measured force along the surface normal at the path start, for "
        "every force source: positive, the controllers read a larger push than the true one")

    def validate(self, source: str, where: str) -> None:
        if (self.position_noise_std or self.velocity_noise_std or self.torque_noise_std) and \
                not self.measurement_delay:
            raise UserError(f"{source}: sensing noise needs '{where}.measurement_delay: "
                                "true' (the noise is added by the sampling sensors)")


# ---------------------------------------------------------------------------------------------
# The joint torque loop.


@dc.dataclass
class FlexibleJointParameters:
    """The joint drives and their torque controller, per joint 1 ... 7 (the defaults are the
    LWR IV+'s, `Lwr4Plus`), in link-side units (torque_loop.py documents every value and
    where it comes from; the shaped motor inertia B_theta / B is `robot.motor_inertia_scale`,
    one value for both torque loops)."""

    # (Checked by `check`, which the torque loop's builder also runs: the declared ranges
    # and the lengths.)
    gear_ratio: list[float] = param(factory=lambda: [160.0] * NUM_JOINTS,
                                    range=(0.0, math.inf), low_open=True, note="7 values",
                                    meaning="N, motor to link")
    rotor_inertia: list[float] = param(
        factory=lambda: [1.7e-4, 1.7e-4, 1.2e-4, 1.2e-4, 1.2e-4, 7.2e-5, 7.2e-5],
        unit="kg m^2", range=(0.0, math.inf), low_open=True, note="7 values",
        meaning="J_m, motor side")
    stiffness: list[float] = param(
        factory=lambda: [1.0e4, 1.0e4, 6.0e3, 6.0e3, 6.0e3, 2.0e3, 2.0e3], unit="Nm/rad",
        range=(0.0, math.inf), low_open=True, note="7 values",
        meaning="K, of the joint (gear and torque sensor)")
    damping: list[float] = param(factory=lambda: [10.0, 10.0, 5.0, 5.0, 1.0, 0.5, 0.1],
                                 unit="Nm s/rad", range=(0.0, math.inf), note="7 values",
                                 meaning="D, of the joint")
    motor_friction: list[float] = param(factory=lambda: [0.5] * NUM_JOINTS, unit="Nm s/rad",
                                        range=(0.0, math.inf), note="7 values",
                                        meaning="F, viscous, motor side")
    friction_compensation: float = param(0.0, range=(0.0, 1.0),
                                         meaning="c: the share of F the controller cancels")
    torque_damping_ratio: float = param(0.7, range=(0.0, math.inf), meaning="of the torque "
                                        "loop against a blocked link")
    torque_limit: list[float] | None = param(
        factory=lambda: [176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0], unit="Nm",
        range=(0.0, math.inf), low_open=True, note="7 values, or null",
        meaning="limit of the command u; null: none")
    motor_torque_limit: list[float] | None = param(
        factory=lambda: [176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0], unit="Nm",
        range=(0.0, math.inf), low_open=True, note="7 values, or null",
        meaning="limit of the motor torque tau_m; null: none")

    _VECTORS = ("gear_ratio", "rotor_inertia", "stiffness", "damping", "motor_friction",
                "torque_limit", "motor_torque_limit")

    def __post_init__(self):
        self.check()

    def vector(self, name: str) -> np.ndarray:
        """Field `name` as a 7-vector; ValueError naming the field if it is not one."""
        v = np.asarray(getattr(self, name), dtype=float).reshape(-1)
        if v.shape != (NUM_JOINTS,):
            raise ValueError(f"FlexibleJointParameters.{name}: expected {NUM_JOINTS} values, "
                             f"got {v.size}")
        return v

    def check(self) -> None:
        """Raises ValueError on a malformed field, a list of the wrong length or a value out
        of its declared range (also run by the torque loop's builder, since yaml_load_typed
        sets fields after construction)."""
        for name in self._VECTORS:
            if getattr(self, name) is not None:
                self.vector(name)
        try:
            check_declared(self, "FlexibleJointParameters", "")
        except UserError as e:
            raise ValueError(str(e)) from None

    def validate(self, source: str, where: str) -> None:
        try:
            self.check()
        except ValueError as e:
            raise UserError(f"{source}: '{where}': {e}") from None


@dc.dataclass
class IdealTorque:
    """The link-side joint torque equals the (saturated) command; the rigid joints carry the
    shaped motor inertia B_theta = robot.motor_inertia_scale * N^2 J_m."""


@dc.dataclass
class FlexibleJoint:
    """The 3 kHz torque loop of torque_loop.py: flexible joints with motors of inertia B,
    and the DLR joint torque controller shaping it to B_theta."""

    drive: FlexibleJointParameters = param(factory=FlexibleJointParameters,
                                           meaning="the joint drives and their controller")


TorqueLoop = IdealTorque | FlexibleJoint


# ---------------------------------------------------------------------------------------------
# The arms. An entry holds everything particular to one arm; its joint position, velocity and
# torque limits are its model file's (arm.joint_limits reads them), never restated here. A new
# arm is a model file and one more entry of `Arm`.


def _arm_model(url: str):
    return param(url, meaning="the arm's model file (SDFormat/URDF, package:// URL)")


def _base_frame(name: str):
    return param(name, meaning="the model's frame welded to the world origin")


def _flange_frame(name: str):
    return param(name, meaning="the model's frame the tool is welded to (tool_body on it)")


def _tool_mount(deg: float):
    return param(deg, unit="deg", range=(-180.0, 180.0),
                 meaning="the tool's rotation about the flange's z axis (its adapter plate)")


def _q0(deg):
    return param(factory=lambda: list(deg), unit="deg", range=(-180.0, 180.0),
                 note="7 values, within the model's joint limits",
                 meaning="initial joint angles; also the inverse kinematics' seed (no "
                 "approach) and the null-space preference")


def _nullspace_joint(joint: int):
    return param(joint, range=(1, NUM_JOINTS), note="a joint that moves the self-motion",
                 meaning="1-based joint number that parametrizes the self-motion q_v (seed "
                 "footnote 5)")


def _arm_torque_loop(factory, why: str):
    return param(factory=factory, meaning="how the commanded joint torque reaches the links, "
                 f"unless the scenario's torque_loop is set: {why}")


class _ArmEntry:
    """The checks every arm entry shares (the fields are each entry's own)."""

    def validate(self, source: str, where: str) -> None:
        if len(self.q0_deg) != NUM_JOINTS:
            raise UserError(f"{source}: '{where}.q0_deg' needs {NUM_JOINTS} joint angles, "
                                f"got {len(self.q0_deg)}")
        # A named arm's entry refuses another named arm's model and frames (a file dumped
        # with one arm and retagged would otherwise simulate the first arm under the
        # second's name); a model of one's own is an !ArmFromFile.
        others = [a for a in NAMED_ARMS if a is not type(self)] if type(self) in NAMED_ARMS \
            else []
        for other in others:
            theirs = other()
            foreign = [f for f in ("model", "base_frame", "flange_frame")
                       if getattr(self, f) == getattr(theirs, f)]
            if foreign:
                raise UserError(
                    f"{source}: '{where}' is !{type(self).__name__} but its "
                    f"{foreign[0]} {getattr(self, foreign[0])!r} is !{other.__name__}'s; write "
                    f"!{type(self).__name__} {{}} for the {type(self).__name__}'s own model, "
                    f"frames, q0 and drives, !{other.__name__} {{}} for the {other.__name__}, "
                    "or !ArmFromFile {...} for a model of your own")


@dc.dataclass
class Lwr4Plus(_ArmEntry):
    """The KUKA LWR IV+ of the seed (models/kuka_lwr4plus.sdf): its drives are the 3 kHz
    flexible joints of torque_loop.py, the defaults of FlexibleJointParameters."""

    model: str = _arm_model("package://hfic_drake/kuka_lwr4plus.sdf")
    base_frame: str = _base_frame("lwr_link_0")
    flange_frame: str = _flange_frame("lwr_flange")
    tool_mount_deg: float = _tool_mount(0.0)
    q0_deg: list[float] = _q0([0.0, -30.0, 0.0, 90.0, 0.0, -60.0, 0.0])
    nullspace_joint: int = _nullspace_joint(3)
    torque_loop: TorqueLoop = _arm_torque_loop(
        FlexibleJoint, "the flexible joints and DLR torque controller of torque_loop.py")


@dc.dataclass
class Panda(_ArmEntry):
    """The Franka Emika Panda (models/franka_panda.sdf: Franka's kinematics and limits, the
    link inertials identified by Gaz et al., RA-L 2019). Franka publishes no joint stiffness
    or motor inertia, so its torque loop is ideal. Its q0 puts the tool where the LWR's q0
    does, pointing down 3 cm above the default table's centre (within 7 mm and 1 deg, whole
    degrees; cond(J) = 9.4, every joint >= 52 deg from its limits)."""

    model: str = _arm_model("package://hfic_drake/franka_panda.sdf")
    base_frame: str = _base_frame("panda_link0")
    flange_frame: str = _flange_frame("panda_flange")
    # The tool frame of a path, [-t1, t2, -n] (trajectories.tool_orientation), has its x axis
    # toward the base: the LWR reaches it at A7 = 0, the Panda with its flange's x axis away
    # from the base (as in Franka's ready pose) only with the tool turned half a turn (its
    # wrist turns +-166 deg, not 180).
    tool_mount_deg: float = _tool_mount(180.0)
    q0_deg: list[float] = _q0([0.0, 1.0, 0.0, -124.0, 0.0, 126.0, 0.0])
    nullspace_joint: int = _nullspace_joint(3)
    torque_loop: TorqueLoop = _arm_torque_loop(
        IdealTorque, "no drive parameters (joint stiffness, motor inertia) are published")


@dc.dataclass
class ArmFromFile(_ArmEntry):
    """An arm of one's own: any 7-joint model file with an actuator per joint, its frames,
    q0, null-space joint and torque loop, each written out (nothing is taken from a named
    arm). Its joint limits are the model file's."""

    model: str = param("", note="required", meaning="the arm's model file (SDFormat/URDF, "
                       "package:// URL or a path)")
    base_frame: str = param("", note="required",
                            meaning="the model's frame welded to the world origin")
    flange_frame: str = param("", note="required", meaning="the model's frame the tool is "
                              "welded to (tool_body on it)")
    tool_mount_deg: float = _tool_mount(0.0)
    q0_deg: list[float] = _q0([])
    nullspace_joint: int = _nullspace_joint(3)
    torque_loop: TorqueLoop = _arm_torque_loop(
        IdealTorque, "ideal unless given (a model file carries no drive parameters)")

    def validate(self, source: str, where: str) -> None:
        for name in ("model", "base_frame", "flange_frame"):
            if not getattr(self, name):
                raise UserError(f"{source}: '{where}.{name}' is required for "
                                    "!ArmFromFile (an arm of one's own names its model and "
                                    "frames)")
        super().validate(source, where)


NAMED_ARMS = (Lwr4Plus, Panda)  # the shipped arms, whose entries hold their own models
Arm = Lwr4Plus | Panda | ArmFromFile


@dc.dataclass
class Robot:
    """The arm, its tool and pad, and the joints' friction."""

    arm: Arm = param(factory=Lwr4Plus, meaning="which arm (!Lwr4Plus, !Panda, or "
                     "!ArmFromFile: a model of one's own): its model, frames, q0, null-space "
                     "joint and torque loop")
    tool_model: str = param("package://hfic_drake/polishing_tool.sdf",
                            meaning="the tool's model file, welded to the flange; has the pad "
                            "sphere")
    motor_inertia_scale: float = param(
        0.25, range=(0.0, 1.0), note="> 0 with torque_loop !FlexibleJoint",
        meaning="B_theta / B: the torque controller shapes the motor inertia B = N^2 J_m down "
        "to B_theta, carried by the rigid-joint plant as reflected inertia")
    pad_hydroelastic_modulus: float | None = param(
        None, unit="Pa", range=(1e5, 1e9),
        meaning="the pad's hydroelastic modulus; null keeps the tool model's")
    pad_dissipation: float | None = param(
        None, unit="s/m", range=(0.0, 1e3),
        meaning="the pad's Hunt-Crossley dissipation; null keeps the tool model's")
    joint_friction: JointFriction = param(
        factory=JointFriction, meaning="link-side joint friction in the plant (friction.py); "
        "the controllers do not know it")


# ---------------------------------------------------------------------------------------------
# The plant, and safety reflexes at run time.


@dc.dataclass
class PlantConfig:
    """Drake's `MultibodyPlantConfig` fields that a scenario may set (the builder converts;
    the time step is always 1 / torque_loop_rate). The defaults are Drake's, except the
    contact model and approximation."""

    penetration_allowance: float = param(0.001, unit="m", range=(0.0, 1.0), low_open=True,
                                         meaning="of point contact")
    # (Drake aborts the process, uncatchable, on a stiction_tolerance <= 0.)
    stiction_tolerance: float = param(0.0001, unit="m/s", range=(0.0, 1.0), low_open=True,
                                      meaning="slip speed of the regularized friction")
    contact_model: str = param("hydroelastic_with_fallback",
                               choices=("point", "hydroelastic", "hydroelastic_with_fallback"),
                               meaning="Drake's contact model")
    discrete_contact_approximation: str = param(
        "lagged", choices=("", "tamsi", "sap", "similar", "lagged"),
        meaning="Drake's discrete contact solver")
    sap_near_rigid_threshold: float = param(1.0, range=(0.0, 1e3), low_open=True,
                                            meaning="SAP's near-rigid regime threshold")
    contact_surface_representation: str = param("polygon", choices=("triangle", "polygon"),
                                                meaning="hydroelastic contact surfaces' mesh")
    adjacent_bodies_collision_filters: bool = param(
        True, meaning="no contact between bodies joined by a joint")
    use_sampled_output_ports: bool = param(True, meaning="the plant's outputs are sampled "
                                           "at its step (Drake's default)")


# The discrete approximations solved by SAP, which holds the PD-controlled actuators of the
# joints' Coulomb friction (friction.py).
SAP_APPROXIMATIONS = ("sap", "similar", "lagged")


@dc.dataclass
class Safety:
    """What the safety monitor (safety.py) does when, at a controller tick, a joint moves
    faster than its velocity limit, a commanded torque exceeds its effort limit (the model
    file's limits), the contact force exceeds `max_contact_force`, or a value is not finite."""

    on_limit: str = param("warn", choices=("warn", "stop"), meaning="warn: list every "
                          "violation; stop: end the run at the first one")
    max_contact_force: float = param(100.0, unit="N", range=(0.0, 1e4), low_open=True,
                                     note="> the desired force",
                                     meaning="bound on |f| of the tool's contact wrench")


# ---------------------------------------------------------------------------------------------
# The whole scenario.


@dc.dataclass
class Scenario:
    """Everything needed to build and run one diagram."""

    robot: Robot = param(factory=Robot, meaning="the arm, its tool, where it starts")
    controller_model: ControllerModel = param(
        factory=ControllerModel, meaning="how the controllers' arm model differs from the arm")
    impedance: ImpedanceGains = param(factory=ImpedanceGains,
                                      meaning="impedance of the free directions")
    surface: Surface = param(factory=Plane, meaning="what the tool works on")
    controller: Controller = param(
        factory=HybridForceImpedance, meaning="the controller under test (after the "
        "approach's, if any)")
    approach: Approach | None = param(
        factory=Approach, meaning="null: the robot starts on the surface at the path start "
        "(inverse kinematics from q0) and the path begins after settle_time")
    settle_time: float = param(0.3, unit="s", range=(0.0, 60.0),
                               meaning="wait before the path when there is no approach")
    path: SurfacePath = param(factory=Hold, meaning="the TCP's path on the surface")
    speed_scale: float = param(1.0, range=SPEED_SCALE_RANGE, low_open=True,
                               meaning="multiplies the path's peak_speed (hfic speed-limit "
                               "varies it)")
    desired_force: DesiredForce = param(factory=ConstantForce, meaning="F^des(t)")
    torque_loop: TorqueLoop | None = param(
        None, meaning="how the commanded joint torque reaches the links; null: the arm's own "
        "(robot.arm.torque_loop, `torque_loop_of`)")
    sensing: Sensing = param(factory=Sensing, meaning="what the controllers measure")
    duration: float = param(3.0, unit="s", range=DURATION_RANGE, low_open=True,
                            meaning="simulated time")
    controller_rate: float = param(1000.0, unit="Hz", range=(100.0, 10000.0),
                                   meaning="of the controllers (seed Sec. IV)")
    torque_loop_rate: float = param(
        3000.0, unit="Hz", range=(100.0, 20000.0), note="an integer multiple of "
        "controller_rate", meaning="of the torque loop and the plant's step (seed Sec. IV)")
    log_rate: float = param(1000.0, unit="Hz", range=(1.0, "torque_loop_rate"),
                            meaning="of the logs")
    plant_config: PlantConfig = param(factory=PlantConfig,
                                      meaning="Drake's MultibodyPlantConfig settings")
    variants: dict[str, str] = param(
        factory=lambda: {"hybrid": "controller: !HybridForceImpedance {}",
                         "conventional": "controller: !Conventional {}"},
        note="names non-empty, without commas", meaning="hfic compare's runs: a name and "
        "the YAML applied on top of this scenario")
    max_jbar_condition: float = param(1.0e4, range=(10.0, 1e12),
                                      meaning="above this cond(J_bar) a damped inverse is "
                                      "used (or the run stops, stop_on_singularity)")
    stop_on_singularity: bool = param(False, meaning="stop with an error when cond(J_bar) "
                                      "exceeds max_jbar_condition")
    safety: Safety = param(factory=Safety, meaning="the safety monitor's limits")

    def validate(self, source: str, where: str = "") -> None:
        """The checks that span several fields."""
        ratio = self.torque_loop_rate / self.controller_rate
        if abs(ratio - round(ratio)) > 1e-9:
            raise UserError(
                f"{source}: 'torque_loop_rate' ({self.torque_loop_rate}) must be an integer "
                f"multiple of 'controller_rate' ({self.controller_rate})")
        if isinstance(torque_loop_of(self), FlexibleJoint):  # (B_theta / B divides the law)
            _require(source, "robot.motor_inertia_scale", self.robot.motor_inertia_scale, 0.0,
                     1.0, True)
        nyquist = self.controller_rate / 2  # (the filters run at the controller rate)
        if isinstance(self.controller, Conventional):
            _require(source, "controller.derivative_cutoff_hz",
                     self.controller.derivative_cutoff_hz, 0.1, nyquist, True)
        if isinstance(self.sensing.force_source, WristFTSensor):
            _require(source, "sensing.force_source.cutoff_hz",
                     self.sensing.force_source.cutoff_hz, 0.0, nyquist)
        coulomb, _ = self.robot.joint_friction.torques()
        if np.any(coulomb > 0.0) and self.plant_config.discrete_contact_approximation not in \
                SAP_APPROXIMATIONS:
            raise UserError(
                f"{source}: 'robot.joint_friction.coulomb' needs a SAP solver (its stiction is "
                "a SAP constraint): 'plant_config.discrete_contact_approximation' must be one "
                f"of {', '.join(repr(a) for a in SAP_APPROXIMATIONS)}, got "
                f"{self.plant_config.discrete_contact_approximation!r}")
        if self.approach is not None and isinstance(self.controller, FORCE_CONTROLLERS):
            self.approach.validate_hand_over(source, "approach")
        highest = self.desired_force.highest()
        if not highest < self.safety.max_contact_force:
            raise UserError(f"{source}: 'safety.max_contact_force' "
                                f"({self.safety.max_contact_force} N) must exceed the desired "
                                f"force ({highest} N)")


def path_start_time(s: Scenario) -> float:
    """When the path (the fast phase) begins [s]: after the approach and its hold, or after
    `settle_time` when the scenario has no approach."""
    return s.settle_time if s.approach is None else s.approach.duration + s.approach.hold


def torque_loop_of(s: Scenario) -> TorqueLoop:
    """The torque loop `s` runs: its own `torque_loop`, or else its arm's."""
    return s.robot.arm.torque_loop if s.torque_loop is None else s.torque_loop
