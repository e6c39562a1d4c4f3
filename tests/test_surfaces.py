"""Tests of the constraint surfaces: derivatives against finite differences, frames, coordinates,
hand-computed values and the factory from Drake shapes."""

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, HalfSpace
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform, RotationMatrix

from hfic_drake.model.surfaces import (CylinderGeometry, PlaneGeometry, SphereGeometry,
                                       SurfaceGeometry, surface_from_shape)

H = 1e-6  # finite-difference step (m, or s along p0 + t pdot)
N_POINTS = 25


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def make_plane(rng):
    """A plane at a random pose and a sampler of points within 2 cm of it."""
    origin, R = rng.uniform(-1, 1, 3), random_rotation(rng)

    def sample():
        return origin + R @ np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.02, 0.02)])

    return PlaneGeometry(origin, R), sample


def make_cylinder(rng):
    """A cylinder of random axis, centre and radius 0.05..0.3, and a sampler near its surface."""
    center, axis, radius = rng.uniform(-1, 1, 3), random_unit(rng), rng.uniform(0.05, 0.3)
    zero_direction = rng.normal(size=3)  # deliberately not normal to the axis

    def sample():
        radial = rng.normal(size=3)
        radial -= (radial @ axis) * axis
        radial /= np.linalg.norm(radial)
        return center + rng.uniform(-0.5, 0.5) * axis + (radius + rng.uniform(-0.02, 0.02)) * radial

    return CylinderGeometry(center, axis, radius, zero_direction), sample


def make_sphere(rng):
    """A sphere and a sampler near its surface, away from the poles (|n_z| < 0.9)."""
    center, radius = rng.uniform(-1, 1, 3), rng.uniform(0.05, 0.3)

    def sample():
        while True:
            n = random_unit(rng)
            if abs(n[2]) < 0.9:
                return center + (radius + rng.uniform(-0.02, 0.02)) * n

    return SphereGeometry(center, radius), sample


@pytest.fixture(params=[make_plane, make_cylinder, make_sphere],
                ids=["plane", "cylinder", "sphere"])
def case(request):
    rng = np.random.default_rng(20230417)
    surface, sample = request.param(rng)
    return surface, [sample() for _ in range(N_POINTS)], rng


def central_difference(f, x: np.ndarray) -> np.ndarray:
    """d f / d x by central differences; columns are the partials, so the result is (..., 3)."""
    return np.stack([(np.asarray(f(x + H * e)) - np.asarray(f(x - H * e))) / (2 * H)
                     for e in np.eye(3)], axis=-1)


def test_gradient_matches_finite_difference(case):
    surface, points, _ = case
    for p in points:
        np.testing.assert_allclose(surface.gradient(p), central_difference(surface.phi, p),
                                   rtol=0, atol=1e-7)
        assert np.linalg.norm(surface.gradient(p)) == pytest.approx(1.0, abs=1e-12)


def test_hessian_matches_finite_difference_and_is_symmetric(case):
    surface, points, _ = case
    for p in points:
        hessian = surface.hessian(p)
        np.testing.assert_allclose(hessian, central_difference(surface.gradient, p),
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(hessian, hessian.T)


def test_frame_is_a_rotation_with_the_normal_last(case):
    surface, points, _ = case
    for p in points:
        R = surface.frame(p)
        np.testing.assert_allclose(R.T @ R, np.eye(3), rtol=0, atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(R[:, 2], surface.gradient(p), rtol=0, atol=1e-15)


def test_frame_rate_matches_finite_difference(case):
    surface, points, rng = case
    for p0 in points:
        pdot = rng.uniform(-2, 2, 3)
        expected = (surface.frame(p0 + H * pdot) - surface.frame(p0 - H * pdot)) / (2 * H)
        np.testing.assert_allclose(surface.frame_rate(p0, pdot), expected, rtol=0, atol=1e-6)


def test_point_of_coordinates_is_the_closest_surface_point(case):
    surface, points, _ = case
    for p in points:
        u, v, phi = surface.coordinates(p)
        assert phi == pytest.approx(surface.phi(p), abs=1e-15)
        q = surface.point(u, v)
        assert abs(surface.phi(q)) < 1e-12
        np.testing.assert_allclose(p - q, phi * surface.gradient(p), rtol=0, atol=1e-12)


def test_coordinates_of_point_round_trip(case):
    surface, _, rng = case
    for _ in range(N_POINTS):
        # Angles stay clear of the +-pi cut and the sphere's poles, where they are not unique.
        u, v = rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 1.0)
        np.testing.assert_allclose(surface.coordinates(surface.point(u, v)), [u, v, 0.0],
                                   rtol=0, atol=1e-12)


def test_methods_accept_lists_and_return_float64(case):
    surface, points, _ = case
    p = [float(x) for x in points[0]]
    assert isinstance(surface.phi(p), float)
    for value, shape in [(surface.gradient(p), (3,)), (surface.hessian(p), (3, 3)),
                         (surface.frame(p), (3, 3)),
                         (surface.frame_rate(p, [0.1, 0.2, 0.3]), (3, 3)),
                         (surface.coordinates(p), (3,)), (surface.point(0.1, 0.2), (3,))]:
        assert value.dtype == np.float64 and value.shape == shape
    assert isinstance(surface, SurfaceGeometry) and surface.name in ("plane", "cylinder", "sphere")


def test_plane_known_values():
    rng = np.random.default_rng(1)
    origin, R = rng.uniform(-1, 1, 3), random_rotation(rng)
    plane = PlaneGeometry(origin, R)
    p = origin + 0.4 * R[:, 0] - 0.2 * R[:, 1] + 0.003 * R[:, 2]
    assert plane.phi(p) == pytest.approx(0.003, abs=1e-15)
    np.testing.assert_allclose(plane.coordinates(p), [0.4, -0.2, 0.003], rtol=0, atol=1e-15)
    np.testing.assert_allclose(plane.frame(p), R, rtol=0, atol=0)
    np.testing.assert_array_equal(plane.frame_rate(p, [1.0, 2.0, 3.0]), np.zeros((3, 3)))


def test_cylinder_known_values():
    c = np.array([0.5, -0.1, 0.3])
    cylinder = CylinderGeometry(c, [1.0, 0.0, 0.0], 0.1, [0.0, 0.0, 1.0])
    top = cylinder.point(0.2, 0.0)
    np.testing.assert_allclose(top, c + [0.2, 0.0, 0.1], rtol=0, atol=1e-15)
    # At the top t1 = a = x, n = z and t2 = n x a = z x x = y.
    np.testing.assert_allclose(cylinder.frame(top), np.eye(3), rtol=0, atol=1e-15)
    # e2 = a x e1 = x x z = -y, so beta = +pi/2 is on the -y side, and t2 (= +y at the top)
    # points toward decreasing beta.
    np.testing.assert_allclose(cylinder.point(0.0, np.pi / 2), c + [0.0, -0.1, 0.0],
                               rtol=0, atol=1e-15)
    assert cylinder.coordinates(top + 1e-3 * np.array([0.0, 1.0, 0.0]))[1] < 0.0
    # 2 cm outside at beta = -pi/2 (the +y side): rho = 0.12, n = +y.
    p = c + [0.7, 0.12, 0.0]
    np.testing.assert_allclose(cylinder.coordinates(p), [0.7, -np.pi / 2, 0.02], rtol=0, atol=1e-15)
    eigenvalues, eigenvectors = np.linalg.eigh(cylinder.hessian(p))
    np.testing.assert_allclose(eigenvalues, [0.0, 0.0, 1 / 0.12], rtol=0, atol=1e-12)
    # The curved direction is the circumferential one, +-z here.
    assert abs(eigenvectors[:, 2] @ [0.0, 0.0, 1.0]) == pytest.approx(1.0, abs=1e-12)
    # t1 = a = x, n = y, t2 = n x a = y x x = -z (toward decreasing beta: beta = 0 is at +z).
    np.testing.assert_allclose(cylinder.frame(p),
                               np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
                               rtol=0, atol=1e-15)


def test_cylinder_angle_is_in_half_open_interval():
    cylinder = CylinderGeometry([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.1, [0.0, 0.0, 1.0])
    # The bottom seen from an infinitesimally negative beta: atan2 alone would give -pi here.
    assert cylinder.coordinates([0.0, 1e-300, -0.1])[1] == np.pi
    assert cylinder.coordinates([0.0, 0.0, -0.1])[1] == np.pi


def test_sphere_known_values():
    c = np.array([0.1, 0.2, 0.3])
    sphere = SphereGeometry(c, 0.2)
    p = c + [0.0, 0.25, 0.0]  # 5 cm outside on the +y equator
    np.testing.assert_allclose(sphere.coordinates(p), [np.pi / 2, 0.0, 0.05], rtol=0, atol=1e-15)
    # n = y, t1 = world z projected = z, t2 = n x t1 = y x z = x (toward decreasing azimuth).
    np.testing.assert_allclose(sphere.frame(p), np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]]),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.eigvalsh(sphere.hessian(p)), [0.0, 4.0, 4.0],
                               rtol=0, atol=1e-12)
    # Near the pole the reference switches to world x: the frame stays a proper rotation.
    R = sphere.frame(c + [0.0, 0.0, 0.2])
    np.testing.assert_allclose(R, np.column_stack([[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
                               rtol=0, atol=1e-15)


def test_sphere_frame_rate_inside_the_pole_cone():
    rng = np.random.default_rng(7)
    c, radius = np.array([0.1, 0.2, 0.3]), 0.15
    sphere = SphereGeometry(c, radius)
    for n_z in (0.995, -0.995):  # inside the cone where t1 comes from world x
        azimuth = rng.uniform(-np.pi, np.pi)
        n = np.array([*(np.sqrt(1 - n_z**2) * np.array([np.cos(azimuth), np.sin(azimuth)])), n_z])
        p0, pdot = c + (radius + 0.01) * n, rng.uniform(-1, 1, 3)
        t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n  # world x projected onto the tangent plane
        np.testing.assert_allclose(sphere.frame(p0)[:, 0], t1 / np.linalg.norm(t1),
                                   rtol=0, atol=1e-12)
        expected = (sphere.frame(p0 + H * pdot) - sphere.frame(p0 - H * pdot)) / (2 * H)
        np.testing.assert_allclose(sphere.frame_rate(p0, pdot), expected, rtol=0, atol=1e-6)


def test_surfaces_store_copies():
    origin, R, center, axis = np.zeros(3), np.eye(3), np.zeros(3), np.array([0.0, 0.0, 1.0])
    plane = PlaneGeometry(origin, R)
    cylinder = CylinderGeometry(center, axis, 0.1, [1.0, 0.0, 0.0])
    sphere = SphereGeometry(center, 0.1)
    origin[:] = 1.0
    R[:] = 0.0
    center[:] = 5.0
    axis[:] = [1.0, 0.0, 0.0]
    assert plane.phi([0.0, 0.0, 0.01]) == pytest.approx(0.01)
    assert cylinder.phi([0.2, 0.0, 3.0]) == pytest.approx(0.1)
    assert sphere.phi([0.0, 0.0, 0.3]) == pytest.approx(0.2)
    # Returned arrays are the caller's to modify.
    plane.frame([0.0, 0.0, 0.0])[:] = 0.0
    assert plane.phi([0.0, 0.0, 0.01]) == pytest.approx(0.01)


@pytest.mark.parametrize("make, match", [
    (lambda: PlaneGeometry([0, 0, 0], np.diag([1.0, 1.0, -1.0])), "R_WP"),
    (lambda: PlaneGeometry([0, 0, 0], 2 * np.eye(3)), "R_WP"),
    (lambda: PlaneGeometry([0, 0], np.eye(3)), "origin_W"),
    (lambda: CylinderGeometry([0, 0, 0], [0, 0, 1], 0.0, [1, 0, 0]), "radius"),
    (lambda: CylinderGeometry([0, 0, 0], [0, 0, 1], -0.1, [1, 0, 0]), "radius"),
    (lambda: CylinderGeometry([0, 0, 0], [0, 0, 1], 0.1, [0, 0, -2]), "zero_direction_W"),
    (lambda: CylinderGeometry([0, 0, 0], [0, 0, 1], 0.1, [0, 0, 0]), "zero_direction_W"),
    (lambda: CylinderGeometry([0, 0, 0], [0, 0, 0], 0.1, [1, 0, 0]), "axis_W"),
    (lambda: SphereGeometry([0, 0, 0], 0.0), "radius"),
])
def test_bad_constructor_arguments_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_singular_points_raise():
    cylinder = CylinderGeometry([0, 0, 0], [0, 0, 1], 0.1, [1, 0, 0])
    with pytest.raises(ValueError, match="axis"):
        cylinder.gradient([0.0, 0.0, 0.4])
    with pytest.raises(ValueError, match="centre"):
        SphereGeometry([1, 2, 3], 0.1).frame([1, 2, 3])


def test_factory_box_gives_its_top_face():
    X_WG = RigidTransform(RotationMatrix.MakeXRotation(0.3) @ RotationMatrix.MakeZRotation(1.1),
                          [0.4, -0.2, 0.1])
    plane = surface_from_shape(Box(1.0, 1.0, 0.05), X_WG)
    assert isinstance(plane, PlaneGeometry)
    R = X_WG.rotation().matrix()
    top_centre = X_WG.translation() + 0.025 * R[:, 2]
    np.testing.assert_allclose(plane.coordinates(top_centre), np.zeros(3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(plane.frame(top_centre), R, rtol=0, atol=0)


def test_factory_half_space_takes_its_tangents_from_the_body():
    """Drake orients a half-space frame about its normal arbitrarily (HalfSpace.MakePose);
    the plane's t1, t2 are the body's x, y, so the surface coordinates and the tool's
    desired yaw are those of the model frame, as with a box."""
    R_WB = RotationMatrix.MakeXRotation(0.3) @ RotationMatrix.MakeZRotation(1.1)
    X_WG = RigidTransform(R_WB, [0.4, -0.2, 0.1]) @ HalfSpace.MakePose([0, 0, 1], [0, 0, 0])
    assert np.abs(X_WG.rotation().matrix() - R_WB.matrix()).max() > 0.5  # Drake's own x, y
    plane = surface_from_shape(HalfSpace(), X_WG, R_WB.matrix())
    np.testing.assert_allclose(plane.frame(X_WG.translation()), R_WB.matrix(), atol=1e-15)
    np.testing.assert_allclose(plane.coordinates(X_WG.translation()), np.zeros(3),
                               atol=1e-15)


def test_factory_horizontal_cylinder_has_beta_zero_on_top():
    center = np.array([0.5, 0.0, 0.2])
    X_WG = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), center)  # geometry z -> world x
    cylinder = surface_from_shape(DrakeCylinder(0.1, 0.6), X_WG)
    assert isinstance(cylinder, CylinderGeometry)
    top = center + [0.0, 0.0, 0.1]
    np.testing.assert_allclose(cylinder.point(0.0, 0.0), top, rtol=0, atol=1e-15)
    assert abs(cylinder.frame(top)[:, 0] @ [1.0, 0.0, 0.0]) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(cylinder.coordinates(top + [0.05, 0.0, 0.01]), [0.05, 0.0, 0.01],
                               rtol=0, atol=1e-15)


def test_factory_vertical_cylinder_has_beta_zero_along_world_x():
    cylinder = surface_from_shape(DrakeCylinder(0.1, 0.6), RigidTransform([0.0, 0.0, 0.3]))
    np.testing.assert_allclose(cylinder.point(0.0, 0.0), [0.1, 0.0, 0.3], rtol=0, atol=1e-15)


def test_factory_sphere():
    sphere = surface_from_shape(DrakeSphere(0.2), RigidTransform([0.1, 0.2, 0.3]))
    assert isinstance(sphere, SphereGeometry)
    assert sphere.phi([0.1, 0.2, 0.51]) == pytest.approx(0.01, abs=1e-15)


def test_factory_rejects_other_shapes():
    with pytest.raises(TypeError, match="Capsule.*Box, HalfSpace, Cylinder and Sphere"):
        surface_from_shape(Capsule(0.1, 0.2), RigidTransform())
