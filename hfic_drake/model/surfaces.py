"""Constraint surfaces: the geometry behind the contact constraint Phi(q) = 0 (paper eq. (7)-(13)).

A surface is described implicitly by its signed distance phi(p) (metres, positive outside the
body, zero on the surface).  With p = p_TCP(q) the controller builds (task_space.py takes the
constraint along the inward normal, so that F_Phi is the force pressed into the surface)

    Phi(q)               = -phi(p_TCP(q))                                     (7)
    J_Phi                = -grad(phi)^T J_p                                   (8)
    Jdot_Phi qdot        = -(grad(phi)^T Jdot_p qdot + pdot^T Hess(phi) pdot) (13)

so every surface provides phi, its gradient (the outward unit normal, since |grad phi| = 1 for a
signed distance) and its Hessian.  It also provides a smooth contact frame R_WS = [t1, t2, n]
and its exact time derivative, in which the controller splits the end-effector motion into the
constrained normal direction and the free tangential directions, and surface coordinates
(u, v, phi) with the inverse map point(u, v) to specify trajectories on the surface.

Everything is numpy; Drake appears only in `surface_from_shape`, which turns the shape of a
scene geometry into the matching surface.  Surfaces are immutable and stateless.
"""

import abc
import math

import numpy as np
from numba import njit
import pydrake.geometry as geometry
from pydrake.math import RigidTransform

# |R^T R - I| allowed in a rotation matrix given by the caller (Drake's own are ~1e-15).
_ROTATION_TOL = 1e-9
# sin(angle) below which a direction counts as parallel to a cylinder axis.
_PARALLEL_TOL = 1e-6
# Distance (m) to a cylinder axis or sphere centre below which the normal is undefined.
_SINGULAR_DISTANCE = 1e-9
# |n . z| above which the sphere's t1 is built from world x instead of world z (about 8 deg
# from a pole), because the projection of z onto the tangent plane vanishes at the poles.
_POLE_COS = 0.99

_WORLD_X = np.array([1.0, 0.0, 0.0])
_WORLD_Z = np.array([0.0, 0.0, 1.0])


@njit(cache=True)
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs ~30 us a call in the 1 kHz loop)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _norm(v: np.ndarray) -> float:
    """|v|, as np.linalg.norm computes it (sqrt of v.v) without its ~5 us of overhead."""
    return math.sqrt(v @ v)


def _vector3(value, name: str) -> np.ndarray:
    """A float64 copy of a 3-vector; the copy is what makes stored parameters immune to callers."""
    vector = np.array(value, dtype=np.float64)
    if vector.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector, got shape {vector.shape}")
    return vector


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _angle(y: float, x: float) -> float:
    """atan2(y, x) in (-pi, pi]; atan2 itself returns -pi for y = -0 or a tiny negative y."""
    angle = float(np.arctan2(y, x))
    return np.pi if angle <= -np.pi else angle


class SurfaceGeometry(abc.ABC):
    """An implicit surface phi(p) = 0, phi the signed distance (m), positive outside."""

    #: A short label of the kind of surface ("plane", "cylinder", "sphere").
    name: str

    @abc.abstractmethod
    def phi(self, p_W: np.ndarray) -> float:
        """The signed distance of the point p_W (m): positive outside, zero on the surface."""

    @abc.abstractmethod
    def gradient(self, p_W) -> np.ndarray:
        """(3,) d phi / d p at p_W: the outward unit normal of the closest surface point."""

    @abc.abstractmethod
    def hessian(self, p_W) -> np.ndarray:
        """(3, 3) d^2 phi / d p^2 at p_W (symmetric); d/dt gradient = hessian @ pdot."""

    @abc.abstractmethod
    def frame(self, p_W) -> np.ndarray:
        """(3, 3) rotation R_WS with columns [t1, t2, n] at the closest surface point.

        t1, t2 are unit tangents and n = gradient(p_W); right-handed (t1 x t2 = n) and smooth in
        p_W wherever the surface's documentation does not say otherwise.
        """

    @abc.abstractmethod
    def frame_rate(self, p_W, pdot_W) -> np.ndarray:
        """(3, 3) exact d/dt frame(p(t)) at p(t) = p_W for the velocity pdot_W = dp/dt."""

    def local_frame(self, p_W, pdot_W) -> tuple[float, np.ndarray, np.ndarray]:
        """(phi, frame, frame_rate) at p_W moving at pdot_W: what the controllers need at
        every tick, from one evaluation of the closest point where a surface has one."""
        return self.phi(p_W), self.frame(p_W), self.frame_rate(p_W, pdot_W)

    @abc.abstractmethod
    def coordinates(self, p_W) -> np.ndarray:
        """(3,) surface coordinates (u, v, phi) of p_W; (u, v) are those of the closest point."""

    @abc.abstractmethod
    def point(self, u: float, v: float) -> np.ndarray:
        """(3,) the surface point with coordinates (u, v) (phi = 0); inverse of `coordinates`."""


class PlaneGeometry(SurfaceGeometry):
    """The plane through `origin_W` whose outward normal is the z column of `R_WP`.

    The frame is constant: R_WP itself, so t1, t2 are its x, y columns and the coordinates
    (u, v, phi) are those of p in the plane frame P, i.e. R_WP^T (p - origin).
    """

    name = "plane"

    def __init__(self, origin_W, R_WP):
        self._origin = _frozen(_vector3(origin_W, "origin_W"))
        R = np.array(R_WP, dtype=np.float64)
        if R.shape != (3, 3):
            raise ValueError(f"R_WP must be a 3x3 matrix, got shape {R.shape}")
        if not (np.allclose(R.T @ R, np.eye(3), rtol=0.0, atol=_ROTATION_TOL)
                and np.linalg.det(R) > 0.0):
            raise ValueError("R_WP must be a rotation matrix (orthonormal with det +1)")
        self._R = _frozen(R)

    def phi(self, p_W) -> float:
        return float(self._R[:, 2] @ (_vector3(p_W, "p_W") - self._origin))

    def gradient(self, p_W) -> np.ndarray:
        _vector3(p_W, "p_W")
        return self._R[:, 2].copy()

    def hessian(self, p_W) -> np.ndarray:
        _vector3(p_W, "p_W")
        return np.zeros((3, 3))

    def frame(self, p_W) -> np.ndarray:
        _vector3(p_W, "p_W")
        return self._R.copy()

    def frame_rate(self, p_W, pdot_W) -> np.ndarray:
        _vector3(p_W, "p_W")
        _vector3(pdot_W, "pdot_W")
        return np.zeros((3, 3))

    def local_frame(self, p_W, pdot_W) -> tuple[float, np.ndarray, np.ndarray]:
        return self.phi(p_W), self._R.copy(), np.zeros((3, 3))

    def coordinates(self, p_W) -> np.ndarray:
        return self._R.T @ (_vector3(p_W, "p_W") - self._origin)

    def point(self, u: float, v: float) -> np.ndarray:
        return self._origin + float(u) * self._R[:, 0] + float(v) * self._R[:, 1]


class _RadialGeometry(SurfaceGeometry):
    """A surface at constant distance `_radius` from a centre set (a line, a point):
    phi = rho - r, grad phi = n, Hess phi = (P - n n^T) / rho with P the projector onto the
    directions in which rho varies. Subclasses provide `_radial(p) -> (., n, rho)`, P, and
    `local_frame` (a compiled kernel: the controllers call it every tick)."""

    _radius: float
    _tangent_projector: np.ndarray

    def phi(self, p_W) -> float:
        _, _, rho = self._radial(p_W)
        return rho - self._radius

    def gradient(self, p_W) -> np.ndarray:
        _, n, _ = self._radial(p_W)
        return n

    def hessian(self, p_W) -> np.ndarray:
        _, n, rho = self._radial(p_W)
        return (self._tangent_projector - np.outer(n, n)) / rho

    def frame(self, p_W) -> np.ndarray:
        return self.local_frame(p_W, np.zeros(3))[1]

    def frame_rate(self, p_W, pdot_W) -> np.ndarray:
        return self.local_frame(p_W, pdot_W)[2]


class CylinderGeometry(_RadialGeometry):
    """An infinite circular cylinder (the controller never reaches its ends).

    Coordinates (u, v, phi) = (x, beta, rho - radius): x = a.(p - c) the axial position (m),
    beta (rad) the angle about a (right-handed) from `zero_direction_W`, in (-pi, pi], and rho the
    distance to the axis.  The frame is [t1, t2, n] = [a, n x a, n] with n the radial outward
    unit vector.  Note that t2 = -d n / d beta: t2 points toward DECREASING beta, so a tangential
    velocity +s along t2 changes beta at the rate -s / rho.

    Everything except `point` raises ValueError on the axis (rho < 1e-9), where n is undefined.
    """

    name = "cylinder"

    def __init__(self, center_W, axis_W, radius, zero_direction_W):
        self._center = _frozen(_vector3(center_W, "center_W"))
        axis = _vector3(axis_W, "axis_W")
        axis_norm = np.linalg.norm(axis)
        if not axis_norm > 0.0:
            raise ValueError("axis_W must be a non-zero vector")
        self._a = _frozen(axis / axis_norm)
        self._radius = float(radius)
        if not self._radius > 0.0:
            raise ValueError(f"radius must be positive, got {radius}")
        zero = _vector3(zero_direction_W, "zero_direction_W")
        e1 = zero - (self._a @ zero) * self._a
        e1_norm = np.linalg.norm(e1)
        if not e1_norm > _PARALLEL_TOL * np.linalg.norm(zero):
            raise ValueError("zero_direction_W must be a direction not parallel to axis_W")
        self._e1 = _frozen(e1 / e1_norm)
        self._e2 = _frozen(cross(self._a, self._e1))
        # I - a a^T projects onto the plane normal to the axis; every query needs it.
        self._radial_projector = _frozen(np.eye(3) - np.outer(self._a, self._a))
        self._tangent_projector = self._radial_projector

    def _radial(self, p_W) -> tuple[float, np.ndarray, float]:
        """(x, n, rho): axial position, radial outward unit vector and distance to the axis."""
        d = _vector3(p_W, "p_W") - self._center
        radial = self._radial_projector @ d
        rho = _norm(radial)
        if rho < _SINGULAR_DISTANCE:
            raise ValueError(f"p_W = {p_W} lies on the cylinder axis, "
                             "where the normal is undefined")
        return float(self._a @ d), radial / rho, rho

    def local_frame(self, p_W, pdot_W) -> tuple[float, np.ndarray, np.ndarray]:
        return _cylinder_frame(self._center, self._a, self._radius, self._radial_projector,
                               _vector3(p_W, "p_W"), _vector3(pdot_W, "pdot_W"))

    def coordinates(self, p_W) -> np.ndarray:
        x, n, rho = self._radial(p_W)
        return np.array([x, _angle(self._e2 @ n, self._e1 @ n), rho - self._radius])

    def point(self, u: float, v: float) -> np.ndarray:
        beta = float(v)
        return (self._center + float(u) * self._a
                + self._radius * (np.cos(beta) * self._e1 + np.sin(beta) * self._e2))


class SphereGeometry(_RadialGeometry):
    """A sphere; phi = |p - c| - radius.

    Coordinates (u, v, phi) = (azimuth, elevation, phi) (rad, rad, m) of p - c in the world frame:
    azimuth about world z from world x in (-pi, pi], elevation from the xy plane in
    [-pi/2, pi/2].  The frame is [t1, t2, n] with n radial, t1 the normalised projection of world
    z onto the tangent plane (it points toward increasing elevation) and t2 = n x t1 (it points
    toward DECREASING azimuth).

    Pole limitation: the projection of world z vanishes at the poles, so within about 8 degrees
    of them (|n_z| > 0.99) t1 is built from world x instead.  The frame jumps where the reference
    switches and is smooth only on either side of that cone; at the poles the azimuth is
    arbitrary (0 at the pole itself).  Everything except `point` raises ValueError at the centre.
    """

    name = "sphere"

    def __init__(self, center_W, radius):
        self._center = _frozen(_vector3(center_W, "center_W"))
        self._tangent_projector = _frozen(np.eye(3))
        self._radius = float(radius)
        if not self._radius > 0.0:
            raise ValueError(f"radius must be positive, got {radius}")

    def _radial(self, p_W) -> tuple[np.ndarray, np.ndarray, float]:
        """(d, n, rho): offset from the centre, radial outward unit vector and its length."""
        d = _vector3(p_W, "p_W") - self._center
        rho = _norm(d)
        if rho < _SINGULAR_DISTANCE:
            raise ValueError(f"p_W = {p_W} is the sphere centre, where the normal is undefined")
        return d, d / rho, rho

    def local_frame(self, p_W, pdot_W) -> tuple[float, np.ndarray, np.ndarray]:
        return _sphere_frame(self._center, self._radius, _vector3(p_W, "p_W"),
                             _vector3(pdot_W, "pdot_W"))

    def coordinates(self, p_W) -> np.ndarray:
        d, _, rho = self._radial(p_W)
        azimuth = _angle(d[1], d[0])
        elevation = float(np.arctan2(d[2], np.hypot(d[0], d[1])))
        return np.array([azimuth, elevation, rho - self._radius])

    def point(self, u: float, v: float) -> np.ndarray:
        azimuth, elevation = float(u), float(v)
        return self._center + self._radius * np.array([
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ])


@njit(cache=True)
def _frame_columns(a, b, c):
    """The 3x3 matrix [a, b, c] of three column vectors (C order)."""
    X = np.empty((3, 3))
    X[:, 0], X[:, 1], X[:, 2] = a, b, c
    return X


@njit(cache=True)
def _cylinder_frame(center, a, radius, radial_projector, p, pdot):
    """(phi, [t1, t2, n], d/dt [t1, t2, n]) of the cylinder: t1 = a, t2 = n x a, n radial;
    n = grad phi, so ndot = Hess(phi) pdot, and the axis a is constant."""
    radial = radial_projector @ (p - center)
    rho = math.sqrt(radial @ radial)
    if rho < _SINGULAR_DISTANCE:
        raise ValueError("the point lies on the cylinder axis, where the normal is undefined")
    n = radial / rho
    ndot = (radial_projector @ pdot - (n @ pdot) * n) / rho
    return (rho - radius, _frame_columns(a, cross(n, a), n),
            _frame_columns(np.zeros(3), cross(ndot, a), ndot))


@njit(cache=True)
def _sphere_frame(center, radius, p, pdot):
    """(phi, [t1, t2, n], d/dt [t1, t2, n]) of the sphere: n radial, t1 the normalised
    projection of the reference k (world z, world x near the poles) onto the tangent plane,
    t2 = n x t1."""
    d = p - center
    rho = math.sqrt(d @ d)
    if rho < _SINGULAR_DISTANCE:
        raise ValueError("the point is the sphere centre, where the normal is undefined")
    n = d / rho
    k = _WORLD_Z if abs(n[2]) <= _POLE_COS else _WORLD_X
    w = k - (k @ n) * n
    w_norm = math.sqrt(w @ w)
    t1 = w / w_norm
    ndot = (pdot - (n @ pdot) * n) / rho  # Hess(phi) pdot
    # t1 = w / |w| with w = k - (k.n) n; differentiate w, then the normalisation.
    wdot = -(k @ ndot) * n - (k @ n) * ndot
    t1dot = (wdot - (t1 @ wdot) * t1) / w_norm
    t2dot = cross(ndot, t1) + cross(n, t1dot)
    return (rho - radius, _frame_columns(t1, cross(n, t1), n),
            _frame_columns(t1dot, t2dot, ndot))


def surface_from_shape(shape, X_WG: RigidTransform,
                       R_WB: np.ndarray | None = None) -> SurfaceGeometry:
    """The constraint surface of a Drake shape `shape` posed at X_WG in the world.

    - `HalfSpace`: the plane of its boundary through X_WG's origin, outward normal n the z
      axis of R_WG. Drake picks a half-space frame's x and y axes itself, so the tangents
      follow R_WB (the frame of the body it belongs to, default R_WG): t1 is the x axis of
      R_WB projected onto the plane, t2 = n x t1 (R_WP = R_WB when the normal is its z).
    - `Box`: the (infinite) plane of its +z face, origin X_WG * (0, 0, height/2), R_WP = R_WG;
      the box's lateral extent is ignored, as the controller never leaves the face.
    - `Cylinder`: the infinite cylinder about the geometry z axis through X_WG's origin; beta = 0
      faces world +z (the top of a horizontal cylinder), or world +x if the axis is vertical.
    - `Sphere`: the sphere about X_WG's origin.
    """
    R_WG = X_WG.rotation().matrix()
    if isinstance(shape, geometry.HalfSpace):
        n = R_WG[:, 2]
        x = (R_WG if R_WB is None else np.asarray(R_WB, dtype=float))[:, 0]
        t1 = x - (x @ n) * n
        if np.linalg.norm(t1) <= _PARALLEL_TOL:
            raise ValueError("surface_from_shape: the half-space normal is the body's x axis")
        t1 /= np.linalg.norm(t1)
        return PlaneGeometry(X_WG.translation(), np.column_stack([t1, cross(n, t1), n]))
    if isinstance(shape, geometry.Box):
        return PlaneGeometry(X_WG.multiply(np.array([0.0, 0.0, shape.height() / 2.0])), R_WG)
    if isinstance(shape, geometry.Cylinder):
        axis = R_WG[:, 2]
        # The direction normal to the axis closest to world +z is z's projection onto that
        # normal plane; the CylinderGeometry constructor does the projection.
        vertical = np.linalg.norm(_WORLD_Z - axis[2] * axis) <= _PARALLEL_TOL
        return CylinderGeometry(X_WG.translation(), axis, shape.radius(),
                        _WORLD_X if vertical else _WORLD_Z)
    if isinstance(shape, geometry.Sphere):
        return SphereGeometry(X_WG.translation(), shape.radius())
    raise TypeError(f"surface_from_shape: unsupported shape type {type(shape).__name__}; "
                    "supported are HalfSpace, Box, Cylinder and Sphere")
