"""The error budget of the hybrid controller's force error: each experiment's `hybrid`
variant from the ideal setting to the realistic robot with the published-figures preset, one
element added at a time (cumulative). A step is a label and what it sets: a function of the
experiment's own scenario (its realistic setting), or the fields of one imperfection of the
preset (preset.IMPERFECTIONS) copied from the realistic scenario."""

import copy

from ..runs.compare import variant_scenario
from ..scenario.loader import dump_scenario
from ..scenario.overrides import copy_field
from ..scenario.resources import diagrams_dir
from ..station.preflight import load_scenario
from . import preset
from .catalog import BUDGET_VARIANT

# The experiment's own setting, added first; the fourth row is the experiment as stored in
# its own table (BUDGET_REALISTIC_STEP).
OWN_SETTING = [("ideal: rigid joints with ideal torque, true contact force, no delay", None),
               ("+ flexible-joint torque loop (3 kHz)", ("torque_loop",)),
               ("+ momentum observer as the force source", ("sensing.force_source",)),
               ("+ one tick of measurement delay (the experiments' setting)",
                ("sensing.measurement_delay",))]
BUDGET_REALISTIC_STEP = 3
# The imperfections of the preset in the order the budget adds them: the delays together.
ORDER = ("command_delay", "model_error", "surface", "friction", "force_bias", "noise")


def budget_steps() -> list[tuple[str, tuple | None]]:
    """Each step's label and the fields it copies from the realistic scenario (None: the
    ideal setting); the preset's imperfections all appear (checked by budget_scenarios)."""
    by_name = {i.name: i for i in preset.IMPERFECTIONS}
    return OWN_SETTING + [(by_name[n].budget, tuple(by_name[n].fields)) for n in ORDER]


def budget_scenarios(name: str) -> list:
    """The cumulative scenarios of budget_steps on experiment `name`'s hybrid variant; the
    last is the realistic robot with the whole preset (checked: no preset field is left
    out), the step BUDGET_REALISTIC_STEP the experiment itself (checked)."""
    experiment = variant_scenario(load_scenario(diagrams_dir() / f"{name}.yaml"),
                                  BUDGET_VARIANT)
    real = preset.realistic(experiment)
    steps = budget_steps()
    scenarios, s = [], experiment
    for _, fields in steps:
        if fields is None:
            s = preset.ideal_setting(s)
        else:
            s = copy.deepcopy(s)
            for path in fields:
                copy_field(s, real, path)
        scenarios.append(s)
    for i, expected in ((BUDGET_REALISTIC_STEP, experiment), (-1, real)):
        if dump_scenario(scenarios[i]) != dump_scenario(expected):
            raise AssertionError(f"{name}: budget step {steps[i][0]!r} is not the "
                                 "scenario it stands for")
    return scenarios


def format_budget(table: dict) -> str:
    """The budget as a Markdown table: one row per step, the force RMS error per experiment
    (with the change from the row above)."""
    names = list(table)
    lines = ["| step (cumulative) | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(names)]
    previous = {}
    for label in table[names[0]]:
        cells = []
        for name in names:
            m = table[name][label]
            rms = m["force_rms_error_N"]
            cell = f"{rms:.3f}"
            if name in previous:
                cell += f" ({rms - previous[name]:+.3f})"
            if m["contact_loss_count"]:
                cell += f", {m['contact_loss_count']} contact losses"
            if not m["within_envelope"]:
                cell += ", outside the envelope"
            previous[name] = rms
            cells.append(cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
