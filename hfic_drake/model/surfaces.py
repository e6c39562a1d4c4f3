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

Each geometry is the one place of its kind of surface: the scenario tag it builds (`tag`) and
the Drake shapes it is made from (`from_shape`), its compiled frame, where a path may go on it
(`path_exits`, `extent`; the preflight checks ask), how its pose may not be (`pose_problem`),
the names of its coordinates in figures (`axis_labels`) and a small instance for the
kernels' warm-up (`example`). A new surface is a tag in the schema, a `SurfaceGeometry` here
and a model file (docs/architecture.md).
"""

import abc
import inspect
import math

import numpy as np
import pydrake.geometry as geometry
from pydrake.math import RigidTransform

from ..scenario import schema as sc
from .compiled import kernel, warm_up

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


@kernel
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
    #: The scenario's surface entry (a dataclass of `schema.Surface`) this geometry builds;
    #: its `SHAPES` name the Drake shapes `from_shape` takes.
    tag: type
    #: The surface coordinates (u, v) as figures label them, and whether both are lengths
    #: (then a path view keeps equal axes).
    axis_labels: tuple[str, str] = ("u [m]", "v [m]")
    metric_coordinates: bool = True

    @classmethod
    @abc.abstractmethod
    def from_shape(cls, shape, X_WG: RigidTransform, R_WB: np.ndarray | None,
                   top: tuple[float, float] | None) -> "SurfaceGeometry":
        """The surface of the Drake shape `shape` (one of `tag.SHAPES`) posed at X_WG, on a
        body with rotation R_WB; `top`: the (width, depth) of a plane's extent when its
        shape has none (see `surface_from_shape`)."""

    @classmethod
    @abc.abstractmethod
    def example(cls) -> "SurfaceGeometry":
        """A small instance (the warm-up calls its compiled frame once)."""

    def path_exits(self, uv: np.ndarray) -> int | None:
        """The index of the first of a path's surface coordinates `uv` (N, 2) that lies
        outside where a path may go (`extent`); None if every one is inside."""
        return None

    def extent(self) -> str:
        """Where a path may go, for a message: "allowed <this>"."""
        return "anywhere"

    def pose_problem(self) -> str | None:
        """Why the arm cannot work on the surface in its pose (one sentence), or None."""
        return None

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
    tag = sc.Plane
    axis_labels = ("x [m]", "y [m]")

    def __init__(self, origin_W, R_WP, top: tuple[float, float] | None = None):
        """`top`: the (width, depth) of the plane's face centred at the origin, where a path
        may go (None: unbounded)."""
        self._origin = _frozen(_vector3(origin_W, "origin_W"))
        self._half = None if top is None else np.array(top, dtype=float) / 2.0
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

    @classmethod
    def from_shape(cls, shape, X_WG, R_WB=None, top=None):
        R_WG = X_WG.rotation().matrix()
        if isinstance(shape, geometry.Box):
            # The (infinite) plane of its +z face; a path stays inside the face.
            return cls(X_WG.multiply(np.array([0.0, 0.0, shape.height() / 2.0])), R_WG,
                       (shape.width(), shape.depth()))
        n = R_WG[:, 2]  # a HalfSpace
        x = (R_WG if R_WB is None else np.asarray(R_WB, dtype=float))[:, 0]
        t1 = x - (x @ n) * n
        if np.linalg.norm(t1) <= _PARALLEL_TOL:
            raise ValueError("surface_from_shape: the half-space normal is the body's x axis")
        t1 /= np.linalg.norm(t1)
        return cls(X_WG.translation(), np.column_stack([t1, cross(n, t1), n]), top)

    @classmethod
    def example(cls):
        return cls(np.zeros(3), np.eye(3))

    def path_exits(self, uv):
        if self._half is None:
            return None  # a plane without a top: no edges to stay inside
        outside = np.flatnonzero(np.any(np.abs(uv) > self._half, axis=1))
        return int(outside[0]) if len(outside) else None

    def extent(self) -> str:
        if self._half is None:
            return "anywhere"
        return f"|u| <= {self._half[0]} m and |v| <= {self._half[1]} m (the table's top)"

    def pose_problem(self) -> str | None:
        normal = self._R[:, 2]
        if normal[2] >= 0.0:
            return None
        return (f"turns the table upside down: its top face's normal is "
                f"{np.round(normal, 3)}; the arm works from above, so the normal must not "
                "point below the horizon (z component >= 0)")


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
    tag = sc.Cylinder
    axis_labels = ("x [m]", "beta [rad]")
    metric_coordinates = False

    def __init__(self, center_W, axis_W, radius, zero_direction_W, length: float = math.inf):
        """`length`: of the cylinder, centred at `center_W`; a path stays between its ends."""
        self._center = _frozen(_vector3(center_W, "center_W"))
        self._half_length = float(length) / 2.0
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

    @classmethod
    def from_shape(cls, shape, X_WG, R_WB=None, top=None):
        axis = X_WG.rotation().matrix()[:, 2]
        # The direction normal to the axis closest to world +z is z's projection onto that
        # normal plane; the constructor does the projection.
        vertical = np.linalg.norm(_WORLD_Z - axis[2] * axis) <= _PARALLEL_TOL
        return cls(X_WG.translation(), axis, shape.radius(),
                   _WORLD_X if vertical else _WORLD_Z, shape.length())

    @classmethod
    def example(cls):
        return cls(np.zeros(3), [1.0, 0.0, 0.0], 0.1, [0.0, 0.0, 1.0])

    def path_exits(self, uv):
        outside = np.flatnonzero(np.abs(uv[:, 0]) > self._half_length)
        return int(outside[0]) if len(outside) else None

    def extent(self) -> str:
        return f"|u| <= {self._half_length} m (between the cylinder's ends)"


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
    tag = sc.Sphere
    axis_labels = ("azimuth [rad]", "elevation [rad]")
    metric_coordinates = False
    # Above it the frame's tangent reference is world x (the pole cone, `_POLE_COS`).
    POLE_CONE_ELEVATION = math.asin(_POLE_COS)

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

    @classmethod
    def from_shape(cls, shape, X_WG, R_WB=None, top=None):
        return cls(X_WG.translation(), shape.radius())

    @classmethod
    def example(cls):
        return cls(np.zeros(3), 0.1)

    def path_exits(self, uv):
        """The arm works from above: the upper half (elevation in [0, pi/2]), and on one side
        of the pole cone, since the frame jumps where its reference switches."""
        elevation = uv[:, 1]
        in_cone = elevation > self.POLE_CONE_ELEVATION
        outside = np.flatnonzero((elevation < 0.0) | (elevation > np.pi / 2)
                                 | (in_cone != in_cone[0]))
        return int(outside[0]) if len(outside) else None

    def extent(self) -> str:
        return (f"0 <= v <= {np.pi / 2:.4f} rad (the upper half), all of the path on one side "
                f"of v = {self.POLE_CONE_ELEVATION:.4f} rad (the pole cone, where the frame's "
                "tangent reference switches)")


@kernel
def _frame_columns(a, b, c):
    """The 3x3 matrix [a, b, c] of three column vectors (C order)."""
    X = np.empty((3, 3))
    X[:, 0], X[:, 1], X[:, 2] = a, b, c
    return X


@kernel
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


@kernel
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


def geometries() -> list[type]:
    """Every concrete `SurfaceGeometry` (its subclasses, a test's own included)."""
    found, queue = [], [SurfaceGeometry]
    for cls in queue:  # (in the order of definition, breadth first)
        queue.extend(cls.__subclasses__())
        if not inspect.isabstract(cls):
            found.append(cls)
    return found


def geometry_of(tag: type) -> type:
    """The `SurfaceGeometry` that builds the scenario's surface entry `tag` (schema.Surface)."""
    for cls in geometries():
        if cls.tag is tag:
            return cls
    raise TypeError(f"no surface geometry builds !{tag.__name__}")


def surface_from_shape(shape, X_WG: RigidTransform, R_WB: np.ndarray | None = None,
                       top: tuple[float, float] | None = None) -> SurfaceGeometry:
    """The constraint surface of a Drake shape `shape` posed at X_WG in the world: the
    `from_shape` of the geometry whose tag takes the shape (its `SHAPES`).

    - `HalfSpace`: the plane of its boundary through X_WG's origin, outward normal n the z
      axis of R_WG. Drake picks a half-space frame's x and y axes itself, so the tangents
      follow R_WB (the frame of the body it belongs to, default R_WG): t1 is the x axis of
      R_WB projected onto the plane, t2 = n x t1 (R_WP = R_WB when the normal is its z). A
      half-space has no edges of its own: `top`, the (width, depth) of the face a path stays
      on (preflight reads it off the body's visual box), or unbounded.
    - `Box`: the (infinite) plane of its +z face, origin X_WG * (0, 0, height/2), R_WP = R_WG;
      a path stays inside the face.
    - `Cylinder`: the infinite cylinder about the geometry z axis through X_WG's origin; beta = 0
      faces world +z (the top of a horizontal cylinder), or world +x if the axis is vertical;
      a path stays between its ends.
    - `Sphere`: the sphere about X_WG's origin.
    """
    for cls in geometries():
        if type(shape).__name__ in cls.tag.SHAPES:
            return cls.from_shape(shape, X_WG, R_WB, top)
    *names, last = [name for cls in geometries() for name in cls.tag.SHAPES]
    raise TypeError(f"surface_from_shape: unsupported shape type {type(shape).__name__}; "
                    f"supported are {', '.join(names)} and {last}")


@warm_up
def _load_kernels(sample) -> None:
    # The frame of every kind of surface (the believed one's was loaded by the sample).
    for cls in geometries():
        cls.example().local_frame(np.array([0.0, 0.0, 0.2]), np.ones(3))
    # (The frames call it; once from Python too, as the tests do.)
    _frame_columns(np.ones(3), np.ones(3), np.ones(3))
