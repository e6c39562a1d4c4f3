"""What the studies run and store, declared once: the experiments, the speed curves and the
sensitivity study, the PI tuning sweeps, each further arm's entry, and the stored tables by
the names the criteria use (with the optional ones that gate claims and sections).

Nothing here runs or changes at import: every other module of the studies reads it.
"""

import dataclasses as dc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "reproduction"
DOCUMENT = ROOT / "REPRODUCTION.md"
README = ROOT / "README.md"
# The command that runs the studies and writes the documents (`hfic reproduce`).
COMMAND = "hfic reproduce"

# Section IV's experiments on the LWR: alias (the name the criteria use) -> scenario file.
EXPERIMENTS = {"sim1": "sim1_circle_flat", "exp1": "exp1_figure_eight_flat",
               "exp2": "exp2_arc_flat", "exp3": "exp3_cylinder_fast",
               "exp4": "exp4_cylinder_variable_force"}
TITLES = {"sim1": "Sim. 1", "exp1": "Exp. 1", "exp2": "Exp. 2", "exp3": "Exp. 3",
          "exp4": "Exp. 4"}
# Exp. 3's speed curves: every form of the baseline against the hybrid controller.
SPEED_ALIAS = "exp3"
SPEED = EXPERIMENTS[SPEED_ALIAS]
SPEED_VARIANTS = ("hybrid", "conventional", "conventional_damped", "conventional_pi")
SPEED_SCALES = (0.5, 0.75, 1.0, 1.1, 1.25)
# What it takes to lose contact: every variant (one factor changed) of the sensitivity study,
# down to scales slow enough to bracket the onsets of the setups that lose contact early.
SENSITIVITY = "exp3_sensitivity"
SENSITIVITY_SCALES = (0.3, 0.45, 0.6, 0.8, 1.0, 1.1)
# The same setups with Exp. 3's hybrid controller, on a grid that reaches its onsets (on the
# baseline setup it keeps contact up to scale 1.1 and meets the joint-velocity limit at 1.25).
SENSITIVITY_HYBRID = f"{SENSITIVITY}_hybrid"
SENSITIVITY_HYBRID_SCALES = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25)
# The PI tuning sweeps on the LWR (diagrams/sweeps/<name>.yaml): the alias of the experiment
# and the variant each tunes.
LWR_TUNING = {f"{alias}_{variant}_tuning": (alias, variant)
              for alias in ("sim1", "exp1", "exp2", "exp3", "exp4")
              for variant in ("conventional_pi", "hybrid_pi")}
TUNING_METRIC = "force_rms_error_N"
REFERENCE_RUN = ("sim1_circle_flat", "hybrid", 0.5)  # scenario, variant, duration [s]
REFERENCE_LOGS = ("t", "q", "v", "tau_applied", "normal_force")
SEED_LOSS_ONSET = 0.8  # [rad/s] the seed's conventional contact-loss ||qdot|| in Exp. 3
SEED_HYBRID_TOP = 2.9  # [rad/s] the seed's hybrid ||qdot|| near saturation in Exp. 3
# Where our setup differs from the seed's, for every row.
DIFFERENCES = (
    "compliant hydroelastic ball pad (E = 3 MPa, ~1 mm at 10 N) instead of a rigid "
    "constraint; our LWR IV+ model from public data (CAD inertias, B_theta = B/4, joint "
    "stiffness 2e3-1e4 Nm/rad chosen); cylinder radius 0.10 m; paths of our own design")

# The error budget of the hybrid controller's force error (budget.py).
BUDGET = "force_error_budget"
BUDGET_EXPERIMENTS = [EXPERIMENTS[a] for a in ("exp1", "exp2", "exp3", "exp4")]
BUDGET_VARIANT = "hybrid"
BUDGET_METRICS = ("force_rms_error_N", "force_max_error_N", "force_mean_error_N",
                  "contact_loss_count", "within_envelope")

# The robustness study's stored tables (robustness.py), by the names the criteria use.
FACTORS_TABLE = "robustness_factors"
MONTE_CARLO_TABLE = "robustness_monte_carlo"


def speed_table(name: str) -> str:
    """The robustness study's speed curves of experiment `name` on the realistic robot."""
    return f"{name}_realistic_speed_curves"


# Its speed curves on the realistic robot, variants and scales: Exp. 2 for the cost of the
# force-feedback gains (the same damped baseline without and with its PI; the hybrid
# controller without and with its PI (20)), Exp. 3 for the contact-loss onsets of Fig. 8.
ROBUSTNESS_SPEED = {
    "exp2": (("hybrid", "hybrid_pi", "conventional_damped", "conventional_pi"),
             (0.5, 0.75, 1.0, 1.25, 1.5, 1.75)),
    "exp3": (("hybrid", "conventional", "conventional_damped", "conventional_pi"),
             (0.5, 0.75, 1.0, 1.1, 1.25)),
}
ROBUSTNESS_TABLES = {"robust": FACTORS_TABLE, "mc": MONTE_CARLO_TABLE,
                     **{f"{a}_real_speed": speed_table(EXPERIMENTS[a]) for a in ROBUSTNESS_SPEED}}


# The experiments whose claims criteria.arm_claims judges on another arm.
ARM_EXPERIMENTS = ("exp1", "exp3")


@dc.dataclass(frozen=True)
class Arm:
    """A further arm: some of the LWR's experiments with the LWR's paths, forces, impedance
    and variants (`diagrams/<key>/<scenario>.yaml`), its PIs tuned by the LWR's sweeps and
    edge rule (`diagrams/sweeps/<key>_<sweep>.yaml`), judged by the LWR's criteria on its own
    tables (`<key>_<alias>`), and a section of REPRODUCTION.md. Its claims are judged, and its
    section shows its tables, once all its tables are stored."""

    key: str  # folder of its scenario files, and prefix of its tables and sweeps
    name: str  # what the document calls it: its claims' prefix, its column
    heading: str  # its section's title
    experiments: tuple  # aliases of the LWR experiments it runs: of ARM_EXPERIMENTS
    description: str  # the section's opening: the arm, its model and its setting

    def __post_init__(self):
        if not set(self.experiments) <= set(ARM_EXPERIMENTS):
            raise ValueError(f"arm {self.key}: experiments {list(self.experiments)}; the "
                             f"criteria of another arm are written for {ARM_EXPERIMENTS}")

    def scenario(self, alias: str) -> str:
        return f"{self.key}/{EXPERIMENTS[alias]}"

    @property
    def scenarios(self) -> list[str]:
        return [self.scenario(a) for a in self.experiments]

    @property
    def speed(self) -> str | None:
        """Its Exp. 3, whose speed curves it runs (if it runs Exp. 3)."""
        return self.scenario(SPEED_ALIAS) if SPEED_ALIAS in self.experiments else None

    def speed_alias(self) -> str:
        return f"{self.key}_{SPEED_ALIAS}_speed"

    def tables(self) -> dict[str, str]:
        """Its tables, by the names its criteria use."""
        tables = {f"{self.key}_{a}": self.scenario(a) for a in self.experiments}
        if self.speed is not None:
            tables[self.speed_alias()] = f"{self.speed}_speed_curves"
        return tables

    def tuning(self) -> dict[str, tuple[str, str]]:
        """Its tuning sweeps: the LWR's on the experiments it runs."""
        return {f"{self.key}_{sweep}": (self.scenario(alias), variant)
                for sweep, (alias, variant) in LWR_TUNING.items() if alias in self.experiments}


# The second arm (issue 21): Exp. 1 and 3 on the Franka Emika Panda (diagrams/panda/).
# A further arm is one more entry.
ARMS = (
    Arm("panda", "Panda", "On a second arm", ("exp1", "exp3"),
        "The Franka Emika Panda (`robot.arm: !Panda`, `models/franka_panda.sdf`: Franka's "
        "modified DH table and joint limits, the link inertials identified by Gaz et al., "
        "RA-L 2019; docs/scenarios.md, section Arms) runs Exp. 1 and Exp. 3 with the LWR's "
        "paths, forces, impedance and variants (`diagrams/panda/`), the momentum observer as "
        "the only force source and one tick of measurement delay. Its torque loop is ideal: "
        "Franka publishes no drive parameters for a flexible-joint model, so the Panda runs "
        "are closer to the LWR's ideal setting than to its realistic robot."),
)


def tuning_sweeps(arms=ARMS) -> dict[str, tuple[str, str]]:
    """Every PI tuning sweep (diagrams/sweeps/<name>.yaml): the scenario file and the variant
    it tunes; the LWR's first, then each arm's."""
    sweeps = {name: (EXPERIMENTS[alias], variant) for name, (alias, variant)
              in LWR_TUNING.items()}
    for arm in arms:
        sweeps |= arm.tuning()
    return sweeps


def optional_tables(arms=ARMS) -> dict[str, dict[str, str]]:
    """The tables that gate claims and sections, by the study that writes them: its claims
    are judged and its section filled once all its tables are stored."""
    return {"robustness": ROBUSTNESS_TABLES, **{arm.key: arm.tables() for arm in arms}}


def all_tables(arms=ARMS) -> dict[str, str]:
    """The names the criteria use for the stored tables: `reproduction/<name>.json`."""
    tables = {**EXPERIMENTS, "exp3_speed": f"{SPEED}_speed_curves",
              "sensitivity": f"{SENSITIVITY}_speed_curves",
              "sensitivity_hybrid": f"{SENSITIVITY_HYBRID}_speed_curves"}
    for group in optional_tables(arms).values():
        tables |= group
    return tables


TUNING = tuning_sweeps()
TABLES = all_tables()
# What `--only` accepts: every scenario file the studies run.
RUNNABLE = [*EXPERIMENTS.values(), SENSITIVITY, SENSITIVITY_HYBRID,
            *(s for arm in ARMS for s in arm.scenarios)]
