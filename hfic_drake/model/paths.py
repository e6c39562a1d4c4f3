"""Desired TCP motion and desired force: pure math (their source systems are sources.py).

A desired trajectory is an optional approach (minimum-jerk from the initial TCP pose to the
path start, `depth` below the surface), a dwell, then a path given in the surface
coordinates (u, v) of `surfaces.Surface`. The tool is kept normal to the surface: its z axis
points into the surface, R_des = [-t1, t2, -n] of the surface frame. Velocities and
accelerations are central differences of the analytic pose over three poses (smooth profiles
make them accurate to ~1e-7), so any path is one `uv(t)` function.
"""

import numpy as np

from ..scenario.schema import Arc, Circle, ConstantForce, ForceSteps, Hold, Lissajous
from .motion import DesiredMotion, exp_so3, min_jerk, min_jerk_integral, orientation_error

_FD_STEP = 1e-4  # [s] central-difference step for velocities and accelerations


class HoldPath:
    """Stay at one point of the surface."""

    def __init__(self, spec: Hold):
        self._uv = np.array(spec.uv, dtype=float)
        self.duration = 0.0

    def uv(self, t: float) -> np.ndarray:
        return self._uv


class CurvePath:
    """A closed or back-and-forth curve (u, v) = shape(th) on the surface, with th(t) rising
    by a minimum-jerk ramp to a constant rate, cruising, and falling smoothly to rest after
    `cycles` periods of 2 pi. The rate makes the fastest point of the curve move at
    `peak_speed` [m/s] on the surface (its metric is measured through surface.point)."""

    _SAMPLES_PER_CYCLE = 720

    def __init__(self, shape, surface, peak_speed: float, cycles: float, ramp_time: float,
                 name: str = "path"):
        self._shape = shape
        self._ramp = ramp_time
        self._angle = 2.0 * np.pi * cycles
        # The whole traversed curve (a non-integer frequency ratio repeats after > 2 pi).
        th = np.linspace(0.0, self._angle,
                         int(np.ceil(self._SAMPLES_PER_CYCLE * max(cycles, 1.0))) + 1)
        points = np.array([surface.point(*shape(a)) for a in th])
        max_metric = (np.linalg.norm(np.diff(points, axis=0), axis=1) / np.diff(th)).max()
        self._rate = peak_speed / max_metric
        cruise_angle = self._angle - self._rate * self._ramp
        if cruise_angle < 0.0:
            raise ValueError(
                f"{name}: {cycles} revolutions are too few to reach peak_speed {peak_speed} m/s "
                f"within ramp_time {ramp_time} s; need at least "
                f"{self._rate * self._ramp / (2 * np.pi):.3f}")
        self._cruise = cruise_angle / self._rate
        self.duration = 2.0 * self._ramp + self._cruise

    def angle(self, t: float) -> float:
        ramp, rate = self._ramp, self._rate
        t = min(max(t, 0.0), self.duration)
        if t < ramp:
            return rate * ramp * min_jerk_integral(t / ramp)
        if t <= ramp + self._cruise:
            return rate * ramp / 2.0 + rate * (t - ramp)
        return self._angle - rate * ramp * min_jerk_integral((self.duration - t) / ramp)

    def uv(self, t: float) -> np.ndarray:
        return self._shape(self.angle(t))


def _circle(spec: Circle):
    c, r = np.array(spec.center_uv, dtype=float), spec.radius
    return lambda th: c + r * np.array([np.cos(th), np.sin(th)])


def _lissajous(spec: Lissajous):
    c, A = np.array(spec.center_uv, dtype=float), np.array(spec.amplitude_uv, dtype=float)
    a, b = spec.frequency_ratio
    return lambda th: c + A * np.array([np.sin(a * th), np.sin(b * th)])


def _arc(spec: Arc):
    c, r = np.array(spec.center_uv, dtype=float), spec.radius
    mid, half = np.deg2rad(spec.center_angle_deg), np.deg2rad(spec.half_angle_deg)

    def shape(th):
        phi = mid + half * np.sin(th)
        return c + r * np.array([np.cos(phi), np.sin(phi)])
    return shape


_SHAPES = {Circle: _circle, Lissajous: _lissajous, Arc: _arc}


def make_path(spec, surface, speed_scale: float = 1.0):
    """The runtime path of a scenario's `path` spec on `surface`."""
    if isinstance(spec, Hold):
        return HoldPath(spec)
    if type(spec) in _SHAPES:
        return CurvePath(_SHAPES[type(spec)](spec), surface, spec.peak_speed * speed_scale,
                         spec.revolutions, spec.ramp_time, name=f"path !{type(spec).__name__}")
    raise TypeError(f"unsupported path {type(spec).__name__}")


_TOOL_AXES = np.array([-1.0, 1.0, -1.0])  # the signs of the columns of R_WT in R_WS


def tool_orientation(surface_frame: np.ndarray) -> np.ndarray:
    """R_WT with the tool z axis along the inward normal: [-t1, t2, -n]."""
    return surface_frame * _TOOL_AXES


class DesiredTrajectory:
    """The whole desired TCP motion of a scenario (pure math; see module docstring)."""

    def __init__(self, surface, path, path_start_time: float, depth: float = 0.0,
                 X_start: tuple[np.ndarray, np.ndarray] | None = None,
                 approach_duration: float = 0.0):
        self.surface = surface
        self.path = path
        self.path_start_time = path_start_time
        self.depth = depth
        self._X_start = X_start
        self._approach = approach_duration
        if X_start is not None and approach_duration <= 0.0:
            raise ValueError("an approach needs a positive duration")

    @property
    def end_time(self) -> float:
        return self.path_start_time + self.path.duration

    def surface_pose(self, uv) -> tuple[np.ndarray, np.ndarray]:
        """The set-point at surface coordinates uv: `depth` below the surface, tool normal."""
        on_surface = self.surface.point(*uv)
        S = self.surface.frame(on_surface)
        return on_surface - self.depth * S[:, 2], tool_orientation(S)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self._X_start is not None and t < self._approach:
            p0, R0 = self._X_start
            p1, R1 = self.surface_pose(self.path.uv(0.0))
            s = min_jerk(t / self._approach)
            return p0 + s * (p1 - p0), exp_so3(s * orientation_error(R1, R0)) @ R0
        return self.surface_pose(self.path.uv(t - self.path_start_time))

    def motion(self, t: float) -> DesiredMotion:
        """The pose at t and its rates from three poses, at t and t +- h: central first and
        second differences of p, and of the rotation vectors between neighbouring poses.
        With R(t + s) = exp([phi(s)]) R(t), phi(0) = 0: omega = phi'(0) and the angular
        acceleration is phi''(0) (the left Jacobian's rate term omega x omega vanishes),
        and phi(h) = e(R+, R0), -phi(-h) = e(R0, R-) for the orientation error e."""
        h = _FD_STEP
        (pm, Rm), (p0, R0), (pp, Rp) = self.pose(t - h), self.pose(t), self.pose(t + h)
        ahead, behind = orientation_error(Rp, R0), orientation_error(R0, Rm)
        return DesiredMotion(p=p0, R=R0, v=(pp - pm) / (2 * h), w=(ahead + behind) / (2 * h),
                             a=(pp - 2 * p0 + pm) / h ** 2, alpha=(ahead - behind) / h ** 2)


class ForceProfile:
    """F^des(t): levels joined by minimum-jerk ramps. It rises from zero to the first level
    from `start` on, and moves to level i + 1 at `path_start + times[i]` (ForceSteps)."""

    def __init__(self, spec: ConstantForce | ForceSteps, start: float, path_start: float):
        if isinstance(spec, ConstantForce):
            values, times = [spec.value], []
        else:
            values, times = list(spec.values), [path_start + t for t in spec.times]
        self._levels = [0.0] + values
        self._times = [start] + times
        self._ramp = spec.ramp_time

    def value(self, t: float) -> float:
        F = self._levels[0]
        for t_i, before, after in zip(self._times, self._levels, self._levels[1:]):
            s = (1.0 if t >= t_i else 0.0) if self._ramp <= 0.0 else \
                min_jerk((t - t_i) / self._ramp)
            F += s * (after - before)
        return F
