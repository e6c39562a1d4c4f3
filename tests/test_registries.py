"""The registries the code keeps itself (docs/architecture.md, "Where to add a feature"): a
controller and a surface defined here, in the test module only, reach the builder, the
preflight checks, the figures and the kernels' warm-up without an edit of the package."""

import dataclasses as dc
import gc

import numpy as np
import pytest
from pydrake.geometry import Box, Ellipsoid
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from hfic_drake.control import controllers
from hfic_drake.control.controllers import TaskSpaceController, controller_for
from hfic_drake.model import surfaces
from hfic_drake.model.arm import NUM_JOINTS
from hfic_drake.model.compiled import WarmUpSample
from hfic_drake.model.surfaces import PlaneGeometry, geometries, geometry_of, surface_from_shape
from hfic_drake.scenario import schema as sc
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station import preflight
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario


@dc.dataclass
class JointDamping:
    """A toy controller entry: gravity compensation and joint damping (the arm floats)."""

    damping: float = 5.0  # [Nm s/rad]


def test_a_controller_of_the_test_module_is_built_and_wired_by_the_builder():
    @controller_for(JointDamping)
    class JointDampingController(TaskSpaceController):
        def __init__(self, settings, period, damping: float):
            super().__init__(settings, period)
            self._damping = damping

        def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
            return terms.g - self._damping * terms.qdot, np.zeros(NUM_JOINTS)

    try:
        scenario = dc.replace(load_scenario(diagrams_dir() / "approach_flat.yaml"),
                              controller=JointDamping(damping=5.0))
        station = build_diagram(scenario)
        assert isinstance(station.controller, JointDampingController)
        assert station.diagram.get_name() == "hfic_JointDamping"
        simulator = Simulator(station.diagram)
        simulator.AdvanceTo(0.5)
        log = station.loggers["state"].FindLog(simulator.get_context()).data().T
        q, qdot = log[:, :NUM_JOINTS], log[:, NUM_JOINTS:]
        # Its own law ran: the arm floats where it started (no approach: not a force
        # controller, so the builder wires no force loop and no blending).
        assert np.abs(q - station.q0).max() < 2e-3 and np.abs(qdot).max() < 0.02
        assert not any(station.diagram.HasSubsystemNamed(n)
                       for n in ("force_pi", "activation_blender", "approach_controller"))
    finally:
        controllers._SYSTEMS.pop(JointDamping)


@dc.dataclass
class Dome:
    """A toy surface entry: its `surface` geometry is a Drake Ellipsoid (here a sphere)."""

    model: str = "package://hfic_drake/sphere.sdf"
    SHAPES = ("Ellipsoid",)


def test_a_surface_of_the_test_module_reaches_every_registry():
    class DomeGeometry(surfaces.SphereGeometry):
        """The upper cap only, within 30 deg of the pole."""

        name, tag = "dome", Dome
        axis_labels = ("azimuth [rad]", "elevation [rad]")

        @classmethod
        def from_shape(cls, shape, X_WG, R_WB=None, top=None):
            return cls(X_WG.translation(), shape.a())

        @classmethod
        def example(cls):
            return cls(np.zeros(3), 0.2)

        def path_exits(self, uv):
            outside = np.flatnonzero(uv[:, 1] < np.pi / 3)
            return int(outside[0]) if len(outside) else None

        def extent(self):
            return "v >= pi/3 (the cap)"

    try:
        assert geometry_of(Dome) is DomeGeometry and DomeGeometry in geometries()
        dome = surface_from_shape(Ellipsoid(0.2, 0.2, 0.2), RigidTransform([0.5, 0.0, 0.1]))
        assert isinstance(dome, DomeGeometry)
        np.testing.assert_allclose(dome.point(0.0, np.pi / 2), [0.5, 0.0, 0.3])
        # The preflight path check asks the geometry where a path may go.
        on_cap = dc.replace(sc.Scenario(), path=sc.Hold(uv=[0.0, 1.2]))
        preflight._check_path(on_cap, dome, "test")
        with pytest.raises(sc.UserError, match=r"leaves the surface.*v >= pi/3 \(the cap\)"):
            preflight._check_path(dc.replace(on_cap, path=sc.Hold(uv=[0.0, 0.9])), dome,
                                  "test")
        # The kernels' warm-up loads the frame of every geometry, this one's included.
        called = []
        DomeGeometry.local_frame = lambda self, p, pdot: called.append(self.name)
        surfaces._load_kernels(WarmUpSample(None, None, 0, None, None, None, None))
        assert called == ["dome"]
        del dome
    finally:
        del DomeGeometry  # (gone from the registry with its last reference)
        gc.collect()
    assert Dome not in [g.tag for g in geometries()]
    assert geometry_of(sc.Sphere).axis_labels == ("azimuth [rad]", "elevation [rad]")
    assert isinstance(surface_from_shape(Box(1.0, 1.0, 0.05), RigidTransform()), PlaneGeometry)
