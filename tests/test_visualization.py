"""The Meshcat helpers alone: the desired path line, the force arrow system, recording."""

import base64
import re

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hfic_drake.model.motion import DesiredMotion
from hfic_drake.systems import visualization as vis

TABLE_TOP = np.array([0.55, 0.0, 0.25])
TOOL_DOWN = np.diag([-1.0, 1.0, -1.0])  # tool z axis into the table: [-t1, t2, -n]


class LineTrajectory:
    """What the helpers read of a `trajectories.DesiredTrajectory`: a straight stroke on
    the table, pressed `depth` below it."""

    depth = 0.005
    end_time = 1.0

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return TABLE_TOP + [0.1 * t, 0.05 * t, -self.depth], TOOL_DOWN

    def motion(self, t: float) -> DesiredMotion:
        p, R = self.pose(t)
        zero = np.zeros(3)
        return DesiredMotion(p=p, R=R, v=np.array([0.1, 0.05, 0.0]), w=zero, a=zero,
                             alpha=zero)


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat(MeshcatParams(host="127.0.0.1", port=0))


@pytest.fixture(scope="module")
def trajectory():
    return LineTrajectory()


class FakeMeshcat:
    """Records the calls a system makes (no server)."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args: self.calls.append((name, args))

    def last(self, name, path, *more):
        for call, args in reversed(self.calls):
            if call == name and args[0] == path and tuple(args[1:1 + len(more)]) == more:
                return args
        raise AssertionError(f"no {name}({path!r}, {more}) in {self.calls}")


def animation_bytes(html: str) -> bytes:
    """The decoded `set_animation` command of a Meshcat StaticHtml page."""
    blobs = [base64.b64decode(b) for b in re.findall(
        r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)', html)]
    animations = [b for b in blobs if b"set_animation" in b[:32]]
    assert len(animations) == 1, "the page has no (or several) recorded animations"
    return animations[0]


def test_desired_path_is_drawn_above_the_set_points(meshcat, trajectory):
    vertices = vis.add_desired_path(meshcat, trajectory, n=50)
    assert vertices.shape == (3, 50)
    assert meshcat.HasPath("/drake/" + vis.DESIRED_PATH)
    # 2 mm above the surface: the set-point (5 mm below) lifted along the outward normal.
    np.testing.assert_allclose(vertices[2], TABLE_TOP[2] + 0.002, atol=1e-12)
    p_end, _ = trajectory.pose(trajectory.end_time)
    np.testing.assert_allclose(vertices[:2, [0, -1]], [[0.55, p_end[0]], [0.0, p_end[1]]],
                               atol=1e-12)
    with pytest.raises(ValueError, match="at least 2"):
        vis.add_desired_path(meshcat, trajectory, n=1)


@pytest.mark.parametrize("force, visible", [(10.0, True), (0.0, False)])
def test_force_arrow_draws_the_desired_force(trajectory, force, visible):
    fake = FakeMeshcat()
    arrow = vis.DesiredForceArrow(fake, scale=0.02)
    context = arrow.CreateDefaultContext()
    t = 0.8
    context.SetTime(t)
    motion = trajectory.motion(t)
    arrow.GetInputPort("desired_motion").FixValue(context, motion.to_vector())
    arrow.GetInputPort("desired_force").FixValue(context, [force])
    arrow.ForcedPublish(context)
    path = vis.DESIRED_FORCE
    _, X_WA, time = fake.last("SetTransform", path)
    assert time == t  # passed on, so that an active recording stores the draw
    np.testing.assert_allclose(X_WA.translation(), motion.p, atol=1e-12)
    np.testing.assert_allclose(X_WA.rotation().matrix(), motion.R, atol=1e-9)
    length = 0.02 * force if visible else 1e-6
    _, _, scale, _ = fake.last("SetProperty", f"{path}/shaft", "scale")
    np.testing.assert_allclose(scale, [1.0, 1.0, length])
    _, X_AS, _ = fake.last("SetTransform", f"{path}/shaft")
    np.testing.assert_allclose(X_AS.translation(),
                               [vis.ARROW_OFFSET, 0.0, -(0.02 + length / 2)])
    assert fake.last("SetProperty", path, "visible")[2] is visible


def test_force_arrow_is_created_at_initialization(trajectory):
    fake = FakeMeshcat()
    arrow = vis.DesiredForceArrow(fake)
    simulator = Simulator(arrow)
    context = simulator.get_mutable_context()
    arrow.GetInputPort("desired_motion").FixValue(context, trajectory.motion(0.0).to_vector())
    arrow.GetInputPort("desired_force").FixValue(context, [5.0])
    simulator.Initialize()
    names = [(call, args[0]) for call, args in fake.calls]
    assert names[0] == ("Delete", vis.DESIRED_FORCE)
    assert ("SetObject", f"{vis.DESIRED_FORCE}/shaft") in names
    assert ("SetObject", f"{vis.DESIRED_FORCE}/head") in names


def test_force_arrow_rejects_bad_parameters():
    with pytest.raises(ValueError, match="positive"):
        vis.DesiredForceArrow(FakeMeshcat(), scale=0.0)


def test_recorded_arrow_is_animated_in_the_page(meshcat, trajectory, tmp_path):
    builder = DiagramBuilder()
    motion = builder.AddSystem(ConstantVectorSource(trajectory.motion(1.0).to_vector()))
    force = builder.AddSystem(ConstantVectorSource([10.0]))
    arrow = vis.add_desired_visuals(builder, meshcat, trajectory, motion.get_output_port(),
                                    force.get_output_port())
    assert arrow.get_name() == "desired_force_arrow"
    simulator = Simulator(builder.Build())
    vis.recording_hook(meshcat)(simulator)
    simulator.AdvanceTo(0.25)
    page = tmp_path / "arrow.html"
    size = vis.record_to_html(meshcat, page)
    assert size == page.stat().st_size > 0
    animation = animation_bytes(page.read_text())
    for track in (b"/drake/desired/force/shaft", b".scale", b".visible", b".position"):
        assert track in animation
    assert meshcat.HasPath("/drake/desired/force/head")


def test_start_meshcat_prints_its_url(capsys):
    meshcat = vis.start_meshcat(port=0, host="127.0.0.1")
    assert meshcat.web_url() in capsys.readouterr().out
