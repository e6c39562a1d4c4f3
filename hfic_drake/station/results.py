"""A run's result: `SimulationResult`, the numpy logs of one simulation, self-contained (the
effective scenario YAML, the versions that made it, the surface-frame quantities), saved to and
loaded from one `.npz` file; and the hash that names what a run computes. No simulator here:
the metrics, figures and reports read results without building anything."""

import dataclasses as dc
import enum
import hashlib
import importlib.metadata
import json
from pathlib import Path

import numpy as np


class StopKind(enum.StrEnum):
    """Why a run ended before its duration (NONE: it did not)."""

    NONE = ""
    SAFETY = "safety"  # the safety reflex (safety.on_limit: stop, or a non-finite value)
    SIGNAL = "signal"  # SIGINT or SIGTERM
    DRIVER = "driver"  # drivers/: the other process was lost, or broke the protocol


@dc.dataclass
class SimulationResult:
    """Logs at the scenario's log rate (arrays have the sample index first)."""

    scenario_yaml: str
    controller: str  # the controller's class name
    t: np.ndarray  # (N,) [s]
    q: np.ndarray  # (N, 7) [rad]
    v: np.ndarray  # (N, 7) [rad/s]
    tau_commanded: np.ndarray  # (N, 7) controller output [Nm]
    tau_applied: np.ndarray  # (N, 7) after the torque limits [Nm]
    p_tcp: np.ndarray  # (N, 3) TCP position, world [m]
    R_tcp: np.ndarray  # (N, 3, 3) TCP orientation, world
    V_tcp: np.ndarray  # (N, 6) TCP twist [omega; v], world
    contact_wrench: np.ndarray  # (N, 6) [m; f] on the tool at the TCP from the plant [Nm, N]
    measured_wrench: np.ndarray  # (N, 6) the same as the controllers see it (force source)
    normal_force: np.ndarray  # (N,) force pressed into the surface, along -n [N]
    phi: np.ndarray  # (N,) signed distance TCP -> surface (negative: pad compressed) [m]
    pad_gap: np.ndarray  # (N,) signed distance of the pad sphere to the surface: > 0 lifted
    # off, < 0 compressed [m] (unlike phi, it is right when the tool is tilted)
    surface_uv: np.ndarray  # (N, 2) surface coordinates of the TCP
    p_desired: np.ndarray  # (N, 3)
    R_desired: np.ndarray  # (N, 3, 3)
    V_desired: np.ndarray  # (N, 6) [omega; v]
    surface_uv_desired: np.ndarray  # (N, 2)
    F_desired: np.ndarray  # (N,) [N]
    diagnostics: np.ndarray  # (N, 4) controllers.DIAGNOSTICS
    activation: np.ndarray  # (N,) alpha of the activation blending: 1 the force controller,
    # 0 the approach's impedance controller (or a controller that is not a force controller)
    torque_limits: np.ndarray  # (7,) [Nm]
    velocity_limits: np.ndarray  # (7,) [rad/s]
    path_start_time: float  # [s] when the path (the fast phase) begins
    path_end_time: float  # [s]
    duration: float  # [s] simulated time
    wall_time_s: float
    realtime_factor: float
    # safety.Violation.as_dict of every limit exceeded (safety.on_limit: warn), as JSON.
    violations_json: str = "[]"
    partial: bool = False  # the run ended before the requested duration...
    stop_reason: str = ""  # ...for this reason (a safety stop, or the signal that ended it)
    stop_kind: StopKind = StopKind.NONE  # ...of this kind
    # What made the log (empty in logs written before these fields existed).
    package_version: str = ""  # hfic_drake
    drake_version: str = ""

    def produced_by(self) -> str:
        """One line naming what made this log: versions, controller, scenario hash."""
        versions = (f"hfic_drake {self.package_version}, Drake {self.drake_version}"
                    if self.package_version else "versions not recorded (an older log)")
        return (f"{versions}; controller {self.controller}; {self.duration:g} s simulated; "
                f"scenario {scenario_hash(self.scenario_yaml)}")

    @property
    def violations(self) -> list[dict]:
        return json.loads(self.violations_json)

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **dc.asdict(self))
        return path

    @staticmethod
    def load(path) -> "SimulationResult":
        with np.load(path, allow_pickle=False) as data:
            # (Logs written before the safety fields existed load with their defaults.)
            values = {f.name: data[f.name] for f in dc.fields(SimulationResult)
                      if f.name in data}
        for name in ("scenario_yaml", "controller", "violations_json", "stop_reason",
                     "package_version", "drake_version"):
            if name in values:
                values[name] = str(values[name])
        if "stop_kind" in values:
            values["stop_kind"] = StopKind(str(values["stop_kind"]))
        for name in ("path_start_time", "path_end_time", "duration", "wall_time_s",
                     "realtime_factor"):
            values[name] = float(values[name])
        if "partial" in values:
            values["partial"] = bool(values["partial"])
        return SimulationResult(**values)


def scenario_hash(*texts: str) -> str:
    """8 hex digits of the SHA-256 of scenario texts: the effective scenario YAML (its
    duration included) names what a run computes, and so its output files."""
    return hashlib.sha256("\n---\n".join(texts).encode()).hexdigest()[:8]


def versions() -> dict[str, str]:
    """The package and Drake versions that a log records."""
    return {"package_version": importlib.metadata.version("hfic_drake"),
            "drake_version": importlib.metadata.version("drake")}
