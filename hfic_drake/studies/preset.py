"""The realistic robot of the published-figures preset (`diagrams/imperfections/
lwr_published.yaml`) and its imperfections: the one list that the force error budget, the
robustness study's factors and its Monte-Carlo draws all read.

Each imperfection names the fields the preset sets for it, its three magnitudes for the
one-factor study (the level "preset" being the preset's own values, checked), and which of
its fields are errors of unknown sign, drawn in the Monte Carlo as zero-mean normals with the
preset's value as their standard deviation.
"""

import copy
import dataclasses as dc

from ..runs.compare import variant_scenario
from ..scenario.loader import apply_scenario_text
from ..scenario.overrides import copy_field, with_overrides
from ..scenario.resources import diagrams_dir
from ..scenario.schema import GroundTruth, IdealTorque

PRESET = "imperfections/lwr_published.yaml"


def preset_text() -> str:
    return (diagrams_dir() / PRESET).read_text()


def ideal_setting(s):
    """Rigid joints with ideal torques, the true contact force, no delay: what the laws
    assume (the first step of the force error budget)."""
    return dc.replace(s, torque_loop=IdealTorque(), sensing=dc.replace(
        s.sensing, force_source=GroundTruth(), measurement_delay=False))


def realistic(experiment, variant: str | None = None):
    """The experiment (its variant, if named) on the realistic robot: the whole preset on
    top."""
    s = experiment if variant is None else variant_scenario(experiment, variant)
    return apply_scenario_text(s, preset_text(), PRESET)


def _field(path: str) -> str:
    """The whole field of a dotted path: `tool_com_offset` for `tool_com_offset[2]`."""
    return path.split("[")[0]


@dc.dataclass(frozen=True)
class Imperfection:
    """One imperfection of the preset: the dotted fields each level sets (on the experiment
    itself), after copying `copied` from the preset (what the levels leave as the preset
    has it: the friction's per-joint values, the seed of the link errors); `drawn`, the
    fields of unknown sign the Monte Carlo draws; `budget`, its row in the force error
    budget."""

    name: str
    meaning: str
    levels: dict  # level -> {dotted path: value}; the level "preset" is the preset's values
    budget: str
    copied: tuple = ()
    drawn: tuple = ()

    @property
    def fields(self) -> list[str]:
        """Every field the preset sets for it, whole (what the budget copies)."""
        within = [_field(p) for p in self.levels["preset"]]
        return list(dict.fromkeys([*self.copied, *(
            f for f in within if not any(f.startswith(f"{c}.") for c in self.copied))]))

    def scenario(self, s, real, level: str):
        """Experiment `s` with only this imperfection at `level` (its copied fields from
        `real`, the same experiment with the preset)."""
        s = copy.deepcopy(s)
        for path in self.copied:
            copy_field(s, real, path)
        return with_overrides(s, self.levels[level], f"robustness factor {self.name}, "
                              f"level {level}")


# Three magnitudes each, up to and past the preset's value: half of it, it, and the top of the
# bracket that docs/realistic-robot.md gives the assumed values. The command delay counts
# whole ticks: the preset's one FRI cycle, the bracket's two, and three.
IMPERFECTIONS = [
    Imperfection(
        "model_error", "link masses and inertias (per-link error std) and the tool's "
        "centre of mass along its axis [m]",
        {"half": {"controller_model.link_error_std": 0.025,
                  "controller_model.tool_com_offset[2]": 0.0025},
         "preset": {"controller_model.link_error_std": 0.05,
                    "controller_model.tool_com_offset[2]": 0.005},
         "top": {"controller_model.link_error_std": 0.2,
                 "controller_model.tool_com_offset[2]": 0.01}},
        "+ model error of links and tool",
        copied=("controller_model.link_mass_scale", "controller_model.link_inertia_scale",
                "controller_model.link_error_seed"),
        drawn=("controller_model.tool_com_offset[2]",)),
    Imperfection(
        "surface", "the believed surface's offset along the normal [m] and tilt [deg]",
        {"half": {"controller_model.surface_offset": 0.0005,
                  "controller_model.surface_tilt_deg": 0.25},
         "preset": {"controller_model.surface_offset": 0.001,
                    "controller_model.surface_tilt_deg": 0.5},
         "top": {"controller_model.surface_offset": 0.003,
                 "controller_model.surface_tilt_deg": 2.0}},
        "+ surface offset and tilt",
        drawn=("controller_model.surface_offset", "controller_model.surface_tilt_deg")),
    Imperfection(
        "friction", "link-side joint friction, the preset's Coulomb and viscous values times "
        "the scale",
        {"half": {"robot.joint_friction.scale": 0.5},
         "preset": {"robot.joint_friction.scale": 1.0},
         "top": {"robot.joint_friction.scale": 5.0}},
        "+ link-side joint friction", copied=("robot.joint_friction",)),
    Imperfection(
        "command_delay", "whole controller ticks between the command and the torque loop",
        {"preset": {"sensing.command_delay_ticks": 1},
         "top": {"sensing.command_delay_ticks": 2},
         "past": {"sensing.command_delay_ticks": 3}},
        "+ command delay"),
    Imperfection(
        "force_bias", "bias of the measured normal force [N]",
        {"half": {"sensing.force_bias": 0.25}, "preset": {"sensing.force_bias": 0.5},
         "top": {"sensing.force_bias": 3.0}},
        "+ force bias", drawn=("sensing.force_bias",)),
    Imperfection(
        "noise", "joint position [rad], velocity [rad/s] and torque [Nm] noise (std)",
        {"half": {"sensing.position_noise_std": 5e-6, "sensing.velocity_noise_std": 5e-4,
                  "sensing.torque_noise_std": 0.025},
         "preset": {"sensing.position_noise_std": 1e-5, "sensing.velocity_noise_std": 1e-3,
                    "sensing.torque_noise_std": 0.05},
         "top": {"sensing.position_noise_std": 1e-4, "sensing.velocity_noise_std": 1e-2,
                 "sensing.torque_noise_std": 0.5}},
        "+ sensor noise (joint position, velocity, torque)"),
]


def drawn_fields(imperfections=None) -> tuple[str, ...]:
    """The fields of unknown sign the Monte Carlo draws, in the order of their paths."""
    return tuple(sorted(p for i in (imperfections or IMPERFECTIONS) for p in i.drawn))
