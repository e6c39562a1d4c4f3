"""Convergence of the contact forces in the pad's and the cylinder's mesh resolution.

    python benchmarks/mesh_convergence.py [--window S] [--write]

For each candidate resolution hint it runs short path windows of Sim. 1 (table) and Exp. 3
(cylinder) with the hybrid controller, starting on the surface (`approach: null`), and prints
the CPU time per simulated second and the normal-force metrics against the finest mesh:

- dev: RMS of F - F_finest over the window, relative to the RMS of F_finest [%];
- ripple: RMS of F minus its 25 ms moving mean [N] (the facets' signature), and its
  difference from the finest mesh's;
- err: the force RMS error against F_des [N] (the Section IV metric), for reference.

A candidate is faithful if dev <= 2 % and |ripple - ripple_finest| <= 0.05 N on every
scenario it was run on; a pad mesh must also keep the pad's force law: its surface may sit
at most 0.25 mm inside the sphere (the inset, measured as in tests/test_models.py by a static
press 1.2 mm into the table), or the force-depth law and the penetration change with it.
The chosen hint is the coarsest faithful one (the cost falls with the resolution, and the
measured costs of neighbours are within timing noise); `--write` stores the choice in
benchmarks/mesh_convergence.json, which tests/test_models.py compares with the model
files. First the table on Sim. 1: its plate as a meshed rigid box against the rigid
half-space the model uses. Then the pad on both scenarios (with the finest cylinder), then
the cylinder on Exp. 3 with the chosen pad. Last, Sim. 1 (ideal torques) with the plant
stepped at the controller rate instead of 3 kHz, against the same tolerances.
"""

import argparse
import json
import re
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from hfic_drake.model.arm import TCP_FRAME, TOOL_BODY
from hfic_drake.scenario.resources import diagrams_dir, make_parser, models_dir
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import run_station

PAD_HINTS = [0.003, 0.004, 0.005, 0.0075, 0.01]  # [m], finest first
CYLINDER_HINTS = [0.001, 0.002, 0.004, 0.008]  # [m], finest first
MAX_DEVIATION = 0.02
MAX_RIPPLE_CHANGE = 0.05  # [N]
RIPPLE_WINDOW = 0.025  # [s]
MAX_PAD_INSET = 0.25e-3  # [m]
CHOICE_FILE = Path(__file__).with_name("mesh_convergence.json")


def pad_inset(tool_url: str, depth: float = 1.2e-3, E: float = 3.0e6,
              R: float = 0.025) -> float:
    """d - d_law(F): how far the pad mesh sits inside its sphere, from the force of a static
    press `depth` into the table and Drake's sphere law F = pi E (d^2 - 2 d^3 / (3 R))."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.0, contact_model="hydroelastic_with_fallback"), builder)
    parser = make_parser(plant, scene_graph)
    (tool,) = parser.AddModels(url=tool_url)
    (table,) = parser.AddModels(url="package://hfic_drake/table.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table_top", table))
    plant.Finalize()
    context = plant.GetMyContextFromRoot(builder.Build().CreateDefaultContext())
    tcp = plant.GetFrameByName(TCP_FRAME, tool).GetFixedPoseInBodyFrame().translation()[2]
    plant.SetFreeBodyPose(context, plant.GetBodyByName(TOOL_BODY, tool), RigidTransform(
        RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, tcp - depth]))
    results = plant.get_contact_results_output_port().Eval(context)
    force = abs(results.hydroelastic_contact_info(0).F_Ac_W().translational()[2])
    d = np.sqrt(force / (np.pi * E))
    for _ in range(20):  # Newton on the sphere law
        d -= (np.pi * E * (d ** 2 - 2 * d ** 3 / (3 * R)) - force) / (
            np.pi * E * (2 * d - 2 * d ** 2 / R))
    return depth - d


def model_with_hint(source: str, hint: float, folder: Path) -> str:
    """A copy of models/`source` whose mesh_resolution_hint is `hint`; returns its URL."""
    text = (models_dir() / source).read_text()
    text, count = re.subn(r"<drake:mesh_resolution_hint>[^<]*<",
                          f"<drake:mesh_resolution_hint>{hint}<", text)
    assert count == 1, source
    path = folder / f"{Path(source).stem}_{hint}.sdf"
    path.write_text(text)
    return path.as_uri()


def table_as_box(folder: Path) -> str:
    """A copy of models/table.sdf whose contact geometry is the meshed 1 x 1 x 0.05 m plate
    instead of the half-space below its top face; returns its URL."""
    text = (models_dir() / "table.sdf").read_text()
    text, count = re.subn(r"<geometry>\s*<plane>.*?</plane>\s*</geometry>",
                          "<pose>0 0 -0.025 0 0 0</pose><geometry><box><size>1.0 1.0 0.05</size>"
                          "</box></geometry>", text, flags=re.S)
    assert count == 1
    path = folder / "table_box.sdf"
    path.write_text(text)
    return path.as_uri()


def run(name: str, window: float, extra: str) -> dict:
    scenario = load_scenario(diagrams_dir() / f"{name}.yaml",
                             "controller: !HybridForceImpedance {}\napproach: null\n" + extra)
    station = build_diagram(scenario)
    duration = scenario.settle_time + window
    start = time.process_time()
    result = run_station(station, duration, progress=False)
    cpu = time.process_time() - start
    mask = result.t >= scenario.settle_time
    return dict(force=result.normal_force[mask], cpu_per_s=cpu / duration,
                period=1.0 / scenario.log_rate,
                rms_error=float(np.sqrt(np.mean((result.normal_force - result.F_desired)[mask]
                                                ** 2))))


def ripple(force: np.ndarray, period: float) -> float:
    n = int(round(RIPPLE_WINDOW / period))
    mean = np.convolve(force, np.ones(n) / n, mode="same")
    return float(np.sqrt(np.mean((force - mean)[n:-n] ** 2)))


def compare(run_, finest) -> dict:
    F, F0 = run_["force"], finest["force"]
    dev = float(np.sqrt(np.mean((F - F0) ** 2)) / np.sqrt(np.mean(F0 ** 2)))
    r, r0 = ripple(F, run_["period"]), ripple(F0, finest["period"])
    return dict(cpu_per_s=run_["cpu_per_s"], deviation=dev, ripple_N=r,
                force_rms_error_N=run_["rms_error"],
                ripple_change_N=r - r0,
                faithful=bool(dev <= MAX_DEVIATION and abs(r - r0) <= MAX_RIPPLE_CHANGE))


def print_row(label, scenario, row):
    print(f"{label:>24}  {scenario:<7} {row['cpu_per_s']:9.2f} {100 * row['deviation']:8.3f} "
          f"{row['ripple_N']:9.4f} {row['ripple_change_N']:+10.4f} "
          f"{row['force_rms_error_N']:9.4f}  {'yes' if row['faithful'] else 'no'}")


def study(label, candidates, scenarios, make_extra, window,
          describe=lambda value: f"{value * 1e3:g} mm",
          admissible=lambda value: True) -> tuple[list, object]:
    """Runs every candidate (finest first) on every scenario; returns (rows, the coarsest
    faithful candidate)."""
    rows, finest = [], {}
    for value in candidates:
        faithful, cost = bool(admissible(value)), 0.0
        for name, short in scenarios:
            r = run(name, window, make_extra(value, name))
            finest.setdefault(name, r)
            row = dict(study=label, value=value, scenario=short, **compare(r, finest[name]))
            print_row(f"{label} {describe(value)}", short, row)
            rows.append(row)
            faithful &= row["faithful"]
            cost += row["cpu_per_s"]
        rows[-1]["total_cpu_per_s"] = cost
        rows[-1]["all_faithful"] = faithful
    return rows, [r["value"] for r in rows if r.get("all_faithful")][-1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--window", type=float, default=0.6,
                        help="simulated seconds of path per run (after settle_time)")
    parser.add_argument("--write", action="store_true", help=f"write {CHOICE_FILE.name}")
    args = parser.parse_args()
    print(f"path window {args.window} s per run; faithful: dev <= {100 * MAX_DEVIATION:g} % "
          f"and |ripple change| <= {MAX_RIPPLE_CHANGE} N against the finest mesh")
    print(f"{'candidate':>24}  {'run':<7} {'cpu s/s':>9} {'dev %':>8} {'ripple N':>9} "
          f"{'d ripple N':>10} {'err N':>9}  faithful")
    sim1, exp3 = ("sim1_circle_flat", "Sim. 1"), ("exp3_cylinder_fast", "Exp. 3")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        finest_cylinder = model_with_hint("cylinder.sdf", CYLINDER_HINTS[0], folder)
        tables = {"box": table_as_box(folder), "half-space": "package://hfic_drake/table.sdf"}

        def table_extra(kind, name):
            return f"surface: !Plane {{model: '{tables[kind]}'}}\n"
        table_rows, _ = study("table", list(tables), [sim1], table_extra, args.window,
                              describe=str)

        def pad_extra(hint, name):
            tool = model_with_hint("polishing_tool.sdf", hint, folder)
            surface = (f"surface: !Cylinder {{model: '{finest_cylinder}'}}\n"
                       if name == exp3[0] else "")
            return f"robot: {{tool_model: '{tool}'}}\n" + surface
        insets = {}
        for hint in PAD_HINTS:
            insets[hint] = pad_inset(model_with_hint("polishing_tool.sdf", hint, folder))
            print(f"{'pad ' + format(hint * 1e3, 'g') + ' mm':>24}  inset of the mesh in the "
                  f"sphere {insets[hint] * 1e3:.3f} mm (at most {MAX_PAD_INSET * 1e3:g} mm)")
        pad_rows, pad = study("pad", PAD_HINTS, [sim1, exp3], pad_extra, args.window,
                              admissible=lambda hint: insets[hint] <= MAX_PAD_INSET)
        pad_url = model_with_hint("polishing_tool.sdf", pad, folder)

        def cylinder_extra(hint, name):
            cylinder_url = model_with_hint("cylinder.sdf", hint, folder)
            return (f"robot: {{tool_model: '{pad_url}'}}\n"
                    f"surface: !Cylinder {{model: '{cylinder_url}'}}\n")
        cylinder_rows, cylinder = study("cylinder", CYLINDER_HINTS, [exp3], cylinder_extra,
                                        args.window)

        def rate_extra(rate, name):
            return f"robot: {{tool_model: '{pad_url}'}}\ntorque_loop_rate: {rate}\n"
        rate_rows, _ = study("plant rate", [3000.0, 1000.0], [sim1], rate_extra, args.window,
                             describe=lambda rate: f"{rate:g} Hz")
    print(f"chosen: pad {pad * 1e3:g} mm, cylinder {cylinder * 1e3:g} mm; ideal-torque plant "
          f"at the controller rate faithful: {rate_rows[-1]['faithful']}")
    if args.write:
        CHOICE_FILE.write_text(json.dumps(dict(
            pad_resolution_hint=pad, cylinder_resolution_hint=cylinder,
            window_s=args.window, max_deviation=MAX_DEVIATION,
            max_ripple_change_N=MAX_RIPPLE_CHANGE,
            pad_insets_m={str(k): v for k, v in insets.items()},
            rows=table_rows + pad_rows + cylinder_rows + rate_rows), indent=1) + "\n")
        print(f"wrote {CHOICE_FILE}")


if __name__ == "__main__":
    main()
