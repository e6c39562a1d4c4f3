"""The seed's claims and the criteria that judge them on the stored tables.

A criterion is a written comparison over the stored tables (`exp2.hybrid.force_rms_error_N <
exp2.conventional_pi.force_rms_error_N`): the text the document prints is the criterion
itself, parsed once into a small expression form (`Criterion`) and evaluated by walking it,
never by `eval`. The form holds what the criteria need and nothing else: table paths
(`<table>.<variant>.<metric>`), numbers and None, + - * /, comparisons (is None included),
and / or / not, and the functions abs and min.
"""

import ast
import dataclasses as dc
import operator

from ..analysis.speed_study import onset_text
from .catalog import ARMS, COMMAND, SEED_LOSS_ONSET, SPEED, SPEED_SCALES, SPEED_VARIANTS, Arm
from .tables import has
from .tuning import tuned_text

_COMPARISONS = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt,
                ast.GtE: operator.ge, ast.Eq: operator.eq, ast.NotEq: operator.ne,
                ast.Is: operator.is_, ast.IsNot: operator.is_not}
_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
               ast.Div: operator.truediv}
_UNARY = {ast.USub: operator.neg, ast.Not: operator.not_}
_FUNCTIONS = {"abs": abs, "min": min}


def _check(node: ast.AST, text: str) -> None:
    """Refuses any part of `text` outside the criteria's form."""
    if isinstance(node, ast.Call):
        if not (isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS) or \
                node.keywords:
            raise ValueError(f"criterion {text!r}: only calls of {sorted(_FUNCTIONS)} with "
                             "positional arguments are allowed")
        for arg in node.args:
            _check(arg, text)
        return
    allowed = (ast.Expression, ast.Compare, ast.BinOp, ast.BoolOp, ast.UnaryOp, ast.Attribute,
               ast.Name, ast.Constant, ast.Load, ast.And, ast.Or, *_COMPARISONS,
               *_ARITHMETIC, *_UNARY)
    if not isinstance(node, allowed):
        raise ValueError(f"criterion {text!r}: {type(node).__name__} is not part of the "
                         "criteria's form")
    if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
        raise ValueError(f"criterion {text!r}: no private attribute ({node.attr})")
    if isinstance(node, ast.Constant) and not (node.value is None or
                                               type(node.value) in (int, float, bool)):
        raise ValueError(f"criterion {text!r}: constant {node.value!r} is not a number")
    for child in ast.iter_child_nodes(node):
        _check(child, text)


def _value(node: ast.AST, tables: dict):
    """The node's value, with Python's meaning of each operation (and / or short-circuit
    and give an operand, comparisons chain)."""
    match node:
        case ast.Constant(value=value):
            return value
        case ast.Name(id=name):
            return tables[name]
        case ast.Attribute(value=inner, attr=attr):
            return getattr(_value(inner, tables), attr)
        case ast.BinOp(left=left, op=op, right=right):
            return _ARITHMETIC[type(op)](_value(left, tables), _value(right, tables))
        case ast.UnaryOp(op=op, operand=operand):
            return _UNARY[type(op)](_value(operand, tables))
        case ast.BoolOp(op=op, values=values):
            for inner in values[:-1]:
                value = _value(inner, tables)
                if bool(value) == isinstance(op, ast.Or):
                    return value
            return _value(values[-1], tables)
        case ast.Compare(left=left, ops=ops, comparators=comparators):
            a = _value(left, tables)
            for op, right in zip(ops, comparators):
                b = _value(right, tables)
                if not _COMPARISONS[type(op)](a, b):
                    return False
                a = b
            return True
        case ast.Call(func=ast.Name(id=name), args=args):
            return _FUNCTIONS[name](*(_value(a, tables) for a in args))
    raise AssertionError(f"unchecked node {type(node).__name__}")  # _check refuses it


@dc.dataclass(frozen=True)
class Criterion:
    """A criterion: its text (what the document prints) and its parsed form."""

    text: str
    tree: ast.Expression = dc.field(init=False, repr=False, compare=False)

    def __post_init__(self):
        try:
            tree = ast.parse(self.text, mode="eval")
        except SyntaxError as e:
            raise ValueError(f"criterion {self.text!r}: {e.msg}") from None
        _check(tree, self.text)
        object.__setattr__(self, "tree", tree)

    def __str__(self) -> str:
        return self.text

    def holds(self, tables: dict) -> bool:
        """Whether it holds on `tables` (the stored tables by the names the criteria use)."""
        return bool(_value(self.tree.body, tables))


# The verdicts, as the document writes them.
YES, NO, UNDECIDED = "yes", "**no**", "undecided"
# When a claim can be judged: a run whose metrics a criterion compares left the robot's
# envelope (a joint-velocity or torque limit reached, or the safety reflex stopped it) ran
# under other conditions than the rest, so its force error is not comparable and the claim is
# undecided, whatever its criteria give.
UNDECIDED_RULE = (
    "A claim is **undecided** when a run that its criteria compare left the robot's envelope "
    "(a joint-velocity or torque limit reached, or the safety reflex stopped it): that run's "
    "force error was made under other conditions and is not comparable. The condition is "
    "written out as `<table>.<variant>.within_envelope` for every compared run; only when all "
    "hold do the criteria decide yes or no. The speed curves apply the same rule themselves "
    "(a run outside the envelope ends a curve), so their claim has no such condition.")


@dc.dataclass
class Claim:
    """A row of the document: the seed's claim, the criteria that decide it (each a
    comparison over the stored tables; all must hold), the runs they compare (each must stay
    inside the envelope for the claim to be judged), what we measure, and, where it does not
    hold, why."""

    claim: str
    criteria: list[Criterion]  # (given as their texts)
    measured: str
    command: str
    why_not: str = ""
    compared: list[str] = dc.field(default_factory=list)  # "<table>.<variant>"

    def __post_init__(self):
        self.criteria = [c if isinstance(c, Criterion) else Criterion(c)
                         for c in self.criteria]

    @property
    def conditions(self) -> list[Criterion]:
        """What must hold for the claim to be judged at all (UNDECIDED_RULE)."""
        return [Criterion(f"{run}.within_envelope") for run in self.compared]

    def verdict(self, tables: dict) -> str:
        if not all(c.holds(tables) for c in self.conditions):
            return UNDECIDED
        return YES if all(c.holds(tables) for c in self.criteria) else NO

    def reason(self, tables: dict) -> str:
        """Why the claim is not judged, or the criteria that fail, and why."""
        outside = [c for c in self.conditions if not c.holds(tables)]
        failed = [c for c in self.criteria if not c.holds(tables)]
        because = self.why_not or "fails " + ", ".join(f"`{c}`" for c in failed)
        if outside:
            return (", ".join(_envelope_text(tables, c) for c in outside) + ": not "
                    "comparable; the criteria alone would give "
                    + (f"no ({because})" if failed else "yes") + ".")
        return ("fails " + ", ".join(f"`{c}`" for c in failed)
                + (f"; {self.why_not}." if self.why_not else "."))


def _run_of(tables: dict, run: str):
    """The stored run a criterion names, `<table>.<variant>[.<factor>.<level>]`."""
    table, *path = run.split(".")
    node = tables[table]
    for name in path:
        node = getattr(node, name)
    return node


def _envelope_text(tables: dict, condition: Criterion) -> str:
    """`exp1.conventional.within_envelope` as "exp1.conventional left the envelope (joint
    velocity)"."""
    run = condition.text.removesuffix(".within_envelope")
    return f"{run} left the envelope ({_run_of(tables, run).envelope_violation})"


def _rms(t, variant):
    return f"{getattr(t, variant).force_rms_error_N:.3f} N"


def _conventional_forms(table) -> list[str]:
    """The forms of the baseline that a table holds."""
    return [n for n in ("conventional", "conventional_damped", "conventional_pi")
            if hasattr(table, n)]


def _best_conventional(alias: str, table) -> str:
    """The criterion's expression of the best form of the baseline: the fair comparison."""
    forms = _conventional_forms(table)
    return "min(" + ", ".join(f"{alias}.{n}.force_rms_error_N" for n in forms) + ")"


def _runs(alias: str, table, *variants: str) -> list[str]:
    """`<alias>.<variant>` of the named variants and of every form of the baseline a table
    holds: the runs whose metrics a claim's criteria compare."""
    return [f"{alias}.{n}" for n in (*variants, *_conventional_forms(table))]


def _forms_text(table) -> str:
    return ", ".join(f"{n} {_rms(table, n)}" for n in _conventional_forms(table))


def _baseline_reason(table, hybrid: str = "hybrid") -> str:
    """Why a claim of superiority over the baseline fails: its best form, and the forms that
    left the envelope."""
    forms = _conventional_forms(table)
    best = min(forms, key=lambda n: getattr(table, n).force_rms_error_N)
    h = getattr(table, hybrid).force_rms_error_N
    b = getattr(table, best).force_rms_error_N
    outside = [n for n in forms if not getattr(table, n).within_envelope]
    return (f"the best form of the baseline, {best} ({b:.3f} N), has {b / h:.2f} times the "
            f"{hybrid} controller's force RMS error ({h:.3f} N)"
            + (f"; {', '.join(outside)} left the robot's envelope (joint velocity at its "
               f"limit)" if outside else ""))


def fig8_criteria(alias: str) -> list[str]:
    """The seed's Fig. 8 numbers as criteria over the speed curves `alias`: the conventional
    contact-loss onset near 0.8 rad/s, none for the hybrid controller, which keeps contact up
    to ~2.9 rad/s, and their ratio."""
    c, h = f"{alias}.curves.conventional", f"{alias}.curves.hybrid"
    return [f"{c}.loss_onset is not None and {c}.loss_onset.joint_speed_norm_rad_s <= 1.5",
            f"{h}.loss_onset is None",
            f"{h}.kept_up_to is not None and "
            f"abs({h}.kept_up_to.joint_speed_norm_rad_s - 2.9) <= 0.25 * 2.9",
            f"{alias}.ratio.value is not None and {alias}.ratio.value >= 2"]


def fig8_measured(speed) -> str:
    cs, hs = speed.curves.conventional, speed.curves.hybrid
    ratio = getattr(speed, "ratio", None)
    return (f"speed curves: conventional contact-loss onset {onset_text(cs.loss_onset)}, "
            f"actuator-limit onset {onset_text(cs.actuator_onset)}; hybrid contact-loss "
            f"onset {onset_text(hs.loss_onset)}, contact kept up to "
            f"{onset_text(hs.kept_up_to)}; joint-speed ratio: "
            + (ratio.text if ratio else "n/a"))


def fig8_reason(speed) -> str:
    cs = speed.curves.conventional
    return ("the conventional controller " + (
        f"loses contact first at ||qdot|| {cs.loss_onset.joint_speed_norm_rad_s:.2f} rad/s"
        if cs.loss_onset else
        "never loses contact inside the robot's envelope on the grid (its actuator-limit "
        "onset: " + onset_text(cs.actuator_onset) + ")")
        + f", against the seed's {SEED_LOSS_ONSET} rad/s")


def claims(t: dict, arms=ARMS) -> list[Claim]:
    """The seed's Section IV claims with criteria from the seed's own numbers."""
    sim1, exp1, exp2, exp3, exp4, speed = (t["sim1"], t["exp1"], t["exp2"], t["exp3"],
                                           t["exp4"], t["exp3_speed"])
    return [
        Claim("Sim. 1 (Fig. 3): the hybrid law tracks the force with (theoretically) zero "
              "error; dropping qdot in the last term of (19) degrades it",
              ["sim1.hybrid.force_rms_error_N <= 0.005 * 10.0",  # 0.5 % of F_des = 10 N
               "sim1.hybrid_no_velocity_term.force_rms_error_N "
               ">= 10 * sim1.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(sim1, 'hybrid')}, qdot = 0 ablation "
              f"{_rms(sim1, 'hybrid_no_velocity_term')}; baseline {_forms_text(sim1)}; peak "
              f"TCP speed {sim1.hybrid.peak_tcp_speed_m_s:.2f} m/s",
              compare_cmd("sim1_circle_flat"),
              compared=["sim1.hybrid", "sim1.hybrid_no_velocity_term"]),
        Claim("Sim. 1, decoupling (Section III): the force subspace is dynamically decoupled "
              "from the motion subspace, so the force tracking does not depend on the "
              "impedance or the speed of the motion",
              ["abs(sim1.hybrid_double_stiffness.force_rms_error_N "
               "- sim1.hybrid.force_rms_error_N) <= 0.02",
               "abs(sim1.hybrid.force_rms_error_N "
               "- sim1.hybrid_half_speed.force_rms_error_N) <= 0.02"],
              f"hybrid force RMS error: {_rms(sim1, 'hybrid')}; with K_x doubled "
              f"{_rms(sim1, 'hybrid_double_stiffness')}; at half the speed "
              f"{_rms(sim1, 'hybrid_half_speed')}",
              compare_cmd("sim1_circle_flat"),
              compared=["sim1.hybrid", "sim1.hybrid_double_stiffness",
                        "sim1.hybrid_half_speed"]),
        exp1_claim("exp1", exp1, "exp1_figure_eight_flat"),
        Claim("Exp. 2 (Fig. 5): force-feedback gains reduce the conventional error; the "
              "hybrid error is lower than the conventional one with and without them",
              ["exp2.conventional_pi.force_rms_error_N < exp2.conventional.force_rms_error_N",
               "exp2.hybrid.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "exp2.hybrid_pi.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "abs(exp2.hybrid_pi.force_rms_error_N - exp2.hybrid.force_rms_error_N) "
               "<= 0.2 * exp2.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(exp2, 'hybrid')}, with its PI (20) "
              f"{_rms(exp2, 'hybrid_pi')}; baseline {_forms_text(exp2)} (both PIs tuned by "
              f"the same sweep grid, section Tuning)",
              compare_cmd("exp2_arc_flat"),
              why_not=_baseline_reason(exp2) + f"; with its tuned PI the hybrid controller "
              f"has {_rms(exp2, 'hybrid_pi')}",
              compared=["exp2.hybrid", "exp2.hybrid_pi", "exp2.conventional",
                        "exp2.conventional_pi"]),
        *exp3_claims("exp3", exp3, "exp3_speed", speed, SPEED),
        Claim("Exp. 4 (Fig. 9-10): a desired force varied between 5 and 10 N is tracked on "
              "the curved surface along a complex path",
              ["exp4.hybrid.desired_force_min_N <= 5.0",
               "exp4.hybrid.desired_force_max_N >= 10.0",
               "exp4.hybrid.force_rms_error_N <= 0.05 * exp4.hybrid.desired_force_mean_N",
               f"exp4.hybrid.force_rms_error_N <= 0.5 * {_best_conventional('exp4', exp4)}"],
              f"F_des {exp4.hybrid.desired_force_min_N:.1f} ... "
              f"{exp4.hybrid.desired_force_max_N:.1f} N (mean "
              f"{exp4.hybrid.desired_force_mean_N:.2f} N); force RMS error hybrid "
              f"{_rms(exp4, 'hybrid')} (max {exp4.hybrid.force_max_error_N:.2f} N); baseline "
              f"{_forms_text(exp4)}; observer as the only force source",
              compare_cmd("exp4_cylinder_variable_force"), why_not=_baseline_reason(exp4),
              compared=_runs("exp4", exp4, "hybrid")),
    ] + (robustness_claims(t) if has(t, "robustness", arms) else []) \
        + [c for arm in arms if has(t, arm.key, arms) for c in arm_claims(arm, t)]


def compare_cmd(scenario: str) -> str:
    return f"`hfic compare diagrams/{scenario}.yaml`"


def exp1_claim(alias: str, exp1, scenario: str, arm: str = "") -> Claim:
    """Exp. 1's claim on the table `alias` (`exp1`, or the second arm's, `arm` naming it)."""
    return Claim(
        f"{arm}Exp. 1 (Fig. 4): figure-eight at ~0.55 m/s on the flat surface; the hybrid "
        "force tracking is superior to the conventional one",
        [f"abs({alias}.hybrid.peak_tcp_speed_m_s - 0.55) <= 0.1 * 0.55",
         f"{alias}.hybrid.force_rms_error_N <= 0.5 * {_best_conventional(alias, exp1)}"],
        f"peak TCP speed {exp1.hybrid.peak_tcp_speed_m_s:.2f} m/s; force RMS error "
        f"hybrid {_rms(exp1, 'hybrid')}; baseline {_forms_text(exp1)}",
        compare_cmd(scenario), why_not=_baseline_reason(exp1),
        compared=_runs(alias, exp1, "hybrid"))


def exp3_claims(alias: str, exp3, speed_alias: str, speed, scenario: str, arm: str = "",
                sensitivity_study: bool = True) -> list[Claim]:
    """Exp. 3's two claims, contact kept on the cylinder and Fig. 8's speeds, on the tables
    `alias` and `speed_alias` (Exp. 3's, or the second arm's, `arm` naming it; the reasons
    point to the sensitivity study where the arm has one)."""
    c3, h3 = exp3.conventional, exp3.hybrid
    section = " (section What it takes to lose contact)" if sensitivity_study else ""
    setups = (" (the setups of the sensitivity study where it does, with both controllers' "
              "onsets and their ratio: section What it takes to lose contact)"
              if sensitivity_study else "")
    return [
        Claim(f"{arm}Exp. 3 (Fig. 6-8): on the cylinder the conventional controller loses "
              "contact repeatedly in the fast phases (lift-off and impacts), the hybrid one "
              "does not",
              [f"{alias}.conventional.lift_off_count >= 2",
               f"{alias}.hybrid.contact_loss_count == 0", f"{alias}.hybrid.lift_off_count == 0"],
              f"conventional (literal eq. (5)): {c3.contact_loss_count} contact-loss phases, "
              f"{c3.lift_off_count} visible lift-offs, min force {c3.min_force_N:.2f} N, max "
              f"pad gap {1e3 * c3.max_lift_off_m:.2f} mm; hybrid: {h3.contact_loss_count} "
              f"phases, min force {h3.min_force_N:.2f} N; force RMS error hybrid "
              f"{_rms(exp3, 'hybrid')}, baseline {_forms_text(exp3)}; peak ||qdot|| "
              f"{h3.peak_joint_speed_norm_rad_s:.2f} rad/s",
              compare_cmd(scenario),
              why_not=f"the conventional controller's force falls to {c3.min_force_N:.2f} N "
              f"at worst and its pad rises at most {1e3 * c3.max_lift_off_m:.2f} mm off the "
              f"surface ({c3.lift_off_count} visible lift-offs): at these joint speeds the "
              f"coupling that the conventional law neglects does not overcome F_des on "
              f"this setup{section}",
              compared=[f"{alias}.conventional", f"{alias}.hybrid"]),
        Claim(f"{arm}Exp. 3 (Fig. 8): the conventional controller loses contact from "
              "~0.8 rad/s joint-velocity norm (TCP 0.05 m/s, 0.8 rad/s); the hybrid one "
              "reaches ~2.9 rad/s near saturation",
              fig8_criteria(speed_alias), fig8_measured(speed),
              f"`hfic speed-limit diagrams/{scenario}.yaml --variants "
              f"{','.join(SPEED_VARIANTS)} --scales {','.join(f'{x:g}' for x in SPEED_SCALES)}`",
              why_not=fig8_reason(speed) + setups),
    ]


def arm_claims(arm: Arm, t: dict) -> list[Claim]:
    """The LWR's criteria on a further arm's tables (its section), for each experiment it
    runs (catalog.ARM_EXPERIMENTS): Exp. 1's claim, Exp. 3's two."""
    out, name = [], f"{arm.name}, "
    for alias in arm.experiments:
        table = f"{arm.key}_{alias}"
        if alias == "exp1":
            out.append(exp1_claim(table, t[table], arm.scenario(alias), name))
        else:  # exp3, with its speed curves
            out += exp3_claims(table, t[table], arm.speed_alias(), t[arm.speed_alias()],
                               arm.speed, name, sensitivity_study=False)
    return out


# How the robustness claims read the seed's words: a factor "degrades" the force tracking
# when it adds at least DEGRADES of the error without it; a remedy "recovers most" of a
# degradation when it removes at least RECOVERS of what was added.
DEGRADES, RECOVERS = 0.2, 0.5


ROBUSTNESS_COMMAND = f"`{COMMAND} --robustness`"


def robustness_criteria() -> list[tuple[str, list[str], list[str]]]:
    """The seed's claims tested on the realistic robot (robustness.py): each claim, its
    criteria and the runs they compare; written before the study ran, and not changed
    after its results (REPRODUCTION.md would say what and why)."""
    r, rms = "robust.exp1", "force_rms_error_N"
    ideal, nominal, model = (f"{r}.hybrid.ideal.{rms}", f"{r}.hybrid.nominal.{rms}",
                             f"{r}.hybrid.model_error.preset.{rms}")
    damped = "exp2_real_speed.curves.conventional_damped.kept_up_to"
    pi = "exp2_real_speed.curves.conventional_pi.kept_up_to"
    return [
        ("Exp. 1 on the realistic robot (Sec. IV): unmodelled dynamics (flexible joints, "
         "observer, delay) and model error degrade the hybrid controller's force tracking, "
         "and the additional term (20) recovers most of it",
         [f"{nominal} >= {1 + DEGRADES} * {ideal}", f"{model} >= {1 + DEGRADES} * {nominal}",
          f"{r}.hybrid_pi.nominal.{rms} - {ideal} <= {RECOVERS} * ({nominal} - {ideal})",
          f"{r}.hybrid_pi.model_error.preset.{rms} - {ideal} <= {RECOVERS} * ({model} - "
          f"{ideal})"],
         [f"{r}.hybrid.ideal", f"{r}.hybrid.nominal", f"{r}.hybrid.model_error.preset",
          f"{r}.hybrid_pi.nominal", f"{r}.hybrid_pi.model_error.preset"]),
        ("Exp. 2 on the realistic robot: force-feedback gains lower the speed up to which the "
         "conventional controller keeps contact (instabilities of the added PI)",
         [f"{damped} is not None and ({pi} is None or {pi}.speed_scale < "
          f"{damped}.speed_scale)"], []),
        ("Exp. 3 on the realistic robot (Fig. 8): the conventional controller loses contact "
         "from ~0.8 rad/s joint-velocity norm, the hybrid one keeps it up to ~2.9 rad/s",
         fig8_criteria("exp3_real_speed"), []),
    ]


def robustness_claims(t: dict) -> list[Claim]:
    """robustness_criteria as rows of the document, with what the stored study measured."""
    (c1, k1, r1), (c2, k2, _), (c3, k3, _) = robustness_criteria()
    return [Claim(c1, k1, _exp1_robust_measured(t), ROBUSTNESS_COMMAND, compared=r1,
                  why_not=_exp1_robust_reason(t)),
            Claim(c2, k2, _exp2_robust_measured(t), ROBUSTNESS_COMMAND,
                  why_not=_exp2_robust_reason(t)),
            Claim(c3, k3, fig8_measured(t["exp3_real_speed"]), ROBUSTNESS_COMMAND,
                  why_not=fig8_reason(t["exp3_real_speed"]))]


def _exp1_robust_measured(t: dict) -> str:
    settings = (("ideal setting", "ideal"), ("the experiment", "nominal"),
                ("model error at the preset", "model_error.preset"))
    return ("force RMS error on Exp. 1: " + "; ".join(
        f"{v}, {label} {_run_of(t, f'robust.exp1.{v}.{run}').force_rms_error_N:.3f} N"
        for v in ("hybrid", "hybrid_pi") for label, run in settings)
        + f"; (20) with the gains its sweep chose: {tuned_text('exp1_hybrid_pi_tuning')}")


def _exp1_robust_reason(t: dict) -> str:
    e = t["robust"].exp1
    ideal = e.hybrid.ideal.force_rms_error_N

    def removed(without, with_pi):
        return 1.0 - (with_pi.force_rms_error_N - ideal) / (without.force_rms_error_N - ideal)

    return (f"(20) with the gains its sweep chose ({tuned_text('exp1_hybrid_pi_tuning')}) "
            f"removes {removed(e.hybrid.nominal, e.hybrid_pi.nominal):.0%} of what the "
            f"flexible joints, the observer and the delay add to the ideal setting's error and "
            f"{removed(e.hybrid.model_error.preset, e.hybrid_pi.model_error.preset):.0%} of what "
            f"the model error at the preset adds, against the {RECOVERS:.0%} the criterion asks")


def _exp2_robust_reason(t: dict) -> str:
    curves = t["exp2_real_speed"].curves
    top = curves.conventional_damped.scales[-1]
    rms = {v: c.metrics[c.scales.index(1.0)].force_rms_error_N for v, c in vars(curves).items()}
    return (f"neither form of the baseline loses contact or meets an actuator limit on the grid "
            f"(up to speed scale {top:g}), so the gains cost no speed there; at scale 1 they "
            f"lower its error from {rms['conventional_damped']:.3f} N to "
            f"{rms['conventional_pi']:.3f} N (hybrid {rms['hybrid']:.3f} N)")


def _exp2_robust_measured(t: dict) -> str:
    curves = t["exp2_real_speed"].curves
    return "contact kept up to (speed scale, ||qdot||): " + "; ".join(
        f"{v} " + ("none (fails at the slowest scale)" if c.kept_up_to is None else
                   f"{c.kept_up_to.speed_scale:g}, {c.kept_up_to.joint_speed_norm_rad_s:.2f} "
                   f"rad/s") + (f", then {c.actuator_onset.what}" if c.actuator_onset and
                                c.loss_onset is None else
                                ", then contact loss" if c.loss_onset else "")
        for v, c in vars(curves).items())

