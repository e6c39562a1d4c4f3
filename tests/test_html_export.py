"""A recorded run exported with Meshcat's StaticHtml opens in a real browser.

0.3 s of diagrams/approach_flat.yaml is recorded and saved as a standalone page, which headless
Chromium opens from a file:// URL twice: once with `--dump-dom` on a copy of the page carrying
a small probe (it collects JavaScript errors, walks the three.js scene and seeks the animation
to its last frame, then writes what it found into the DOM), once with `--screenshot` on the
page as exported. Without Chromium the tests skip, unless CI is set: then they fail.
"""

import base64
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib import image
from pydrake.geometry import Meshcat, MeshcatParams, Role

from hfic_drake.cli import main
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import run_station
from hfic_drake.systems import visualization as vis

DURATION = 0.3  # [s]
FRAMES_PER_SECOND = 64.0
ARM = "kuka_lwr4plus"
LINKS = [f"lwr_link_{i}" for i in range(8)]
WINDOW = (800, 600)
_CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
_CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # WebGL without a GPU: Chromium's software fallback needs this opt-in (since ~M137;
    # without it the page logs a deprecation error and may lose WebGL entirely).
    "--enable-unsafe-swiftshader",
    "--enable-logging=stderr", "--v=0",
]
# The probe reads the scene after 3 s of the page's own (virtual) time. A screenshot is taken
# once the page has loaded, at most SCREENSHOT_TIMEOUT ms in: with a virtual-time budget
# instead, Chromium 156 never exited on about half the screenshots of the Exp. 3 page.
PROBE_TIME = "--virtual-time-budget=6000"
SCREENSHOT_TIMEOUT = "--timeout=30000"

# Runs first in <head>: any error the page raises later is kept for the probe.
_ERROR_TRAP = """<script>
window.__hficErrors = [];
window.addEventListener("error", e => window.__hficErrors.push("error: " + e.message));
window.addEventListener("unhandledrejection",
                        e => window.__hficErrors.push("unhandled rejection: " + e.reason));
(function() {
  const original = console.error;
  console.error = function(...args) {
    window.__hficErrors.push("console.error: " + args.join(" "));
    original.apply(console, args);
  };
})();
</script>"""

# Runs after the page's own scripts, once the scene and its animation have loaded.
_PROBE = """<pre id="hfic-probe"></pre><script>
setTimeout(function() {
  const out = {meshes: 0, names: [], errors: window.__hficErrors};
  try {
    viewer.scene.traverse(o => {
      if (o.isMesh) out.meshes++;
      if (o.name) out.names.push(o.name);
    });
    const animator = viewer.animator;
    out.actions = animator.actions.length;
    out.duration = animator.duration;
    animator.seek(animator.duration);
    const find = path => viewer.scene_tree.find(path).object;
    out.link_7 = find(["drake", "visualizer", "%(arm)s", "lwr_link_7"]).position.toArray();
    const arrow = ["drake"].concat("%(arrow)s".split("/"));
    if (viewer.scene_tree.find(arrow).children.shaft !== undefined) {
      out.arrow = {position: find(arrow).position.toArray(), visible: find(arrow).visible,
                   scale: find(arrow.concat(["shaft"])).scale.toArray()};
    }
  } catch (e) {
    out.errors.push("probe: " + e);
  }
  document.getElementById("hfic-probe").textContent = JSON.stringify(out);
}, 3000);
</script>""" % {"arm": ARM, "arrow": vis.DESIRED_FORCE}


def _chromium() -> str:
    found = os.environ.get("HFIC_CHROMIUM") or next(
        (p for p in map(shutil.which, _CHROMIUM_NAMES) if p), None)
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("CI is set but no headless Chromium was found (Debian: "
                        "apt-get install chromium; or set HFIC_CHROMIUM)")
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium); "
                    "with CI set this is a failure")
    return found


def _run_chromium(tmp_path, name: str, url: str, *mode: str,
                  window=WINDOW) -> subprocess.CompletedProcess:
    # Headless Chromium now and then never exits; a second try, with a fresh profile, is
    # cheap insurance.
    for attempt in (1, 2):
        profile = tmp_path / f"profile-{name}-{attempt}"
        try:
            return subprocess.run(
                [_chromium(), *_CHROMIUM_FLAGS, f"--window-size={window[0]},{window[1]}",
                 f"--user-data-dir={profile}", *mode, url],
                capture_output=True, text=True, timeout=60, check=False)
        except subprocess.TimeoutExpired:
            if attempt == 2:
                raise


def _commands(html: str) -> list[bytes]:
    """The Meshcat commands (msgpack) embedded in a StaticHtml page."""
    return [base64.b64decode(b) for b in re.findall(
        r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)', html)]


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    """Records DURATION s of approach_flat.yaml and writes the page."""
    meshcat = Meshcat(MeshcatParams(host="127.0.0.1", port=0))
    scenario = load_scenario(diagrams_dir() / "approach_flat.yaml")
    station = build_diagram(scenario, meshcat=meshcat)
    result = run_station(station, DURATION, progress=False,
                         before_run=vis.recording_hook(meshcat, FRAMES_PER_SECOND))
    folder = tmp_path_factory.mktemp("html_export")
    page = folder / "approach_flat.html"
    size = vis.record_to_html(meshcat, page)
    return dict(folder=folder, page=page, size=size, html=page.read_text(), station=station,
                result=result)


@pytest.fixture(scope="module")
def probed(export):
    """What the probe found in the page, and Chromium's log."""
    html = export["html"].replace("<head>", "<head>" + _ERROR_TRAP, 1)
    end = html.rfind("</body>")
    probe_page = export["folder"] / "probe.html"
    probe_page.write_text(html[:end] + _PROBE + html[end:])
    run = _run_chromium(export["folder"], "probe", probe_page.as_uri(), PROBE_TIME,
                        "--dump-dom")
    match = re.search(r'<pre id="hfic-probe">([^<]+)</pre>', run.stdout)
    assert match, f"the probe did not report (exit {run.returncode}):\n{run.stderr[-3000:]}"
    return json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&")), run.stderr


@pytest.fixture(scope="module")
def screenshot(export):
    png = export["folder"] / "screenshot.png"
    run = _run_chromium(export["folder"], "shot", export["page"].as_uri(),
                        SCREENSHOT_TIMEOUT, f"--screenshot={png}")
    assert png.is_file(), f"no screenshot (exit {run.returncode}):\n{run.stderr[-3000:]}"
    return image.imread(png)


def test_export_is_a_standalone_page_with_the_robot(export):
    assert export["size"] == export["page"].stat().st_size
    html = export["html"]
    assert html.lstrip().startswith("<!DOCTYPE html>")
    assert "ws://" not in html.split("<script", 1)[0]  # no server needed to open it
    commands = b"".join(_commands(html))
    for name in [ARM, *LINKS, "polishing_tool", "table"]:
        assert name.encode() in commands, f"{name} is not in the exported scene"
    assert sum(b"set_animation" in c[:32] for c in _commands(html)) == 1


def test_page_raises_no_javascript_error(probed):
    found, log = probed
    assert found["errors"] == []
    uncaught = [line for line in log.splitlines() if "CONSOLE" in line and "Uncaught" in line]
    assert uncaught == []


def test_scene_holds_the_robot_meshes(probed, export):
    found, _ = probed
    scene_graph = export["station"].robot_half.GetSubsystemByName("scene_graph")
    illustrated = scene_graph.model_inspector().NumGeometriesWithRole(Role.kIllustration)
    assert illustrated >= 15
    assert found["meshes"] >= illustrated
    assert {ARM, "polishing_tool", *LINKS} <= set(found["names"])


def test_animation_replays_the_simulation(probed, export):
    found, _ = probed
    assert found["actions"] > 0
    last_frame = np.floor(DURATION * FRAMES_PER_SECOND) / FRAMES_PER_SECOND
    assert found["duration"] == pytest.approx(last_frame, abs=1e-6)
    animation = next(c for c in _commands(export["html"]) if b"set_animation" in c[:32])
    assert b"\xa4play\xc3" in animation  # msgpack of play: true, it starts on opening
    # At the last frame, link 7 stands where the simulation had it.
    station, result = export["station"], export["result"]
    plant = station.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, result.q[np.argmin(np.abs(result.t - last_frame))])
    X_WL = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("lwr_link_7"))
    np.testing.assert_allclose(found["link_7"], X_WL.translation(), atol=1e-3)


def test_page_animates_the_desired_force_arrow(probed, export):
    found, _ = probed
    assert "arrow" in found, ("no desired-force arrow in the page: build_diagram must call "
                              "visualization.add_desired_visuals when given a Meshcat")
    last_frame = np.floor(DURATION * FRAMES_PER_SECOND) / FRAMES_PER_SECOND
    p_des, _ = export["station"].trajectory.pose(last_frame)
    np.testing.assert_allclose(found["arrow"]["position"], p_des, atol=1e-5)
    F_des = export["station"].force_profile.value(last_frame)
    assert found["arrow"]["visible"] is bool(F_des > vis.HIDDEN_BELOW)
    if F_des > vis.HIDDEN_BELOW:
        assert found["arrow"]["scale"][2] == pytest.approx(vis.FORCE_SCALE * F_des, rel=1e-5)


def test_screenshot_shows_the_robot(screenshot):
    rgb = screenshot[..., :3]
    assert rgb.shape[:2] == (WINDOW[1], WINDOW[0])
    assert rgb.std() > 0.01, "the screenshot is blank"
    # Meshcat's background and grid are grey; the arm (orange) and the table (tan) are not.
    coloured = (rgb.max(axis=2) - rgb.min(axis=2)) > 0.25
    assert coloured.sum() > 500, f"only {coloured.sum()} coloured pixels: no robot drawn"


def _without_legend(rgb: np.ndarray) -> np.ndarray:
    """The screenshot with the legend's corner (bottom left: its red and green glyphs, whose
    anti-aliased edges read as orange) painted background grey."""
    rgb = rgb.copy()
    rgb[-LEGEND_BOX[1]:, :LEGEND_BOX[0]] = 0.5
    return rgb


LEGEND_BOX = (500, 75)  # [px] width, height of the legend at the bottom left, with a margin
# The page of `hfic run --html` as a reader first sees it, in a 1200 x 800 window.
FRAMED = (1200, 800)


@pytest.fixture(scope="module")
def framed(tmp_path_factory):
    """0.3 s of diagrams/exp3_cylinder_fast.yaml through `hfic run --html`: the page and a
    screenshot of it."""
    folder = tmp_path_factory.mktemp("framed")
    page = folder / "exp3.html"
    assert main(["run", str(diagrams_dir() / "exp3_cylinder_fast.yaml"), "--duration", "0.3",
                 "--out", str(folder), "--html", str(page)]) == 0
    png = folder / "screenshot.png"
    run = _run_chromium(folder, "framed", page.as_uri(), SCREENSHOT_TIMEOUT,
                        f"--screenshot={png}", window=FRAMED)
    assert png.is_file(), f"no screenshot (exit {run.returncode}):\n{run.stderr[-3000:]}"
    return page.read_text(), image.imread(png)[..., :3]


def test_the_page_is_titled_by_the_scenario_and_the_controller(framed):
    html, _ = framed
    assert re.search(r"<title>([^<]*)</title>", html)[1] == \
        "exp3_cylinder_fast: hybrid_force_impedance"


def test_the_camera_frames_the_arm_the_path_and_the_force_arrow(framed):
    """At load the arm (its orange links) spans at least a third of the frame's width and
    fills a good share of its own bounding box; the desired path (blue) and F^des (red)
    are in view."""
    _, rgb = framed
    assert rgb.shape[:2] == (FRAMED[1], FRAMED[0])
    rgb = _without_legend(rgb)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    arm = (r > 0.6) & (g > 0.2) & (g < 0.6) & (b < 0.3)
    rows, cols = np.flatnonzero(arm.any(axis=1)), np.flatnonzero(arm.any(axis=0))
    span = (cols[-1] - cols[0] + 1) / FRAMED[0]
    box = arm[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    arrow = (r > 0.6) & (g < 0.2) & (b < 0.2)
    path = (b > 0.7) & (r < 0.4) & (g < 0.6)
    print(f"arm: {span:.3f} of the width, {box.mean():.3f} of its box; arrow {arrow.sum()} "
          f"px, path {path.sum()} px")
    assert span >= 1 / 3
    assert box.mean() > 0.15  # the links themselves, not a few specks far apart
    assert rows[0] > 0 and cols[0] > 0 and cols[-1] < FRAMED[0] - 1  # not cut off
    assert arrow.sum() > 100 and path.sum() > 100


# The Panda's page (issue 28): its upper links stand above their frames' origins, which the
# camera once framed alone, and cut off at 1200 x 800. The arm is recoloured magenta in a copy
# of the page so that its pixels are told from the grey background and the tool.
_MAGENTA = """<script>
// (Polled: the scene arrives after the page's own scripts; any link drawn later is caught.)
setInterval(function() {
  try {
    viewer.scene_tree.find(["drake", "visualizer", "franka_panda"]).object.traverse(o => {
      if (o.isMesh && !o.userData.magenta) {
        o.material = o.material.clone();
        o.material.color.setRGB(1, 0, 1);
        if (o.material.emissive) o.material.emissive.setRGB(0.6, 0, 0.6);
        o.material.needsUpdate = true;
        o.userData.magenta = true;
      }
    });
  } catch (e) {}
}, 20);
</script>"""


@pytest.fixture(scope="module")
def panda_page(tmp_path_factory):
    folder = tmp_path_factory.mktemp("panda")
    page = folder / "panda.html"
    assert main(["run", "panda/exp3_cylinder_fast", "--duration", "0.3", "--out", str(folder),
                 "--html", str(page)]) == 0
    html = page.read_text()
    end = html.rfind("</body>")
    (folder / "magenta.html").write_text(html[:end] + _MAGENTA + html[end:])
    return folder, html


@pytest.mark.parametrize("window", [FRAMED, (1024, 768)])
def test_the_pandas_page_holds_the_whole_arm(panda_page, window):
    folder, html = panda_page
    png = folder / f"shot_{window[0]}.png"
    run = _run_chromium(folder, f"panda{window[0]}", (folder / "magenta.html").as_uri(),
                        SCREENSHOT_TIMEOUT, f"--screenshot={png}", window=window)
    assert png.is_file(), f"no screenshot (exit {run.returncode}):\n{run.stderr[-3000:]}"
    rgb = image.imread(png)[..., :3]
    assert rgb.shape[:2] == (window[1], window[0])
    r, g, b = (c for c in np.moveaxis(_without_legend(rgb), -1, 0))
    arm = (r > 0.5) & (b > 0.5) & (g < 0.3)
    assert arm.sum() > 5000, f"only {arm.sum()} magenta pixels: the arm was not recoloured"
    rows, cols = np.flatnonzero(arm.any(axis=1)), np.flatnonzero(arm.any(axis=0))
    print(f"arm rows {rows[0]}..{rows[-1]}, columns {cols[0]}..{cols[-1]} of {window}")
    assert rows[0] > 0 and rows[-1] < window[1] - 1, "the arm is cut off at the top or bottom"
    assert cols[0] > 0 and cols[-1] < window[0] - 1, "the arm is cut off at a side"
    assert (cols[-1] - cols[0] + 1) / window[0] >= 1 / 3  # framed, not a speck far away


def test_every_drawn_arrow_is_named_in_the_page(panda_page):
    _, html = panda_page
    legend = re.search(r'<div id="hfic-legend"[^>]*>(.*?)</div>', html)[1]
    assert "F_des, the desired force (1 cm per N)" in legend
    assert "contact force on the tool" in legend and "desired TCP path" in legend
