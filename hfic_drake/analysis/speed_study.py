"""Speed curves: a controller's metrics against the speed scale, and the two onsets read off
them.

For each variant the scenario runs on a grid of `speed_scale` values; the curve holds the
`comparison_metrics` of every run. Two onsets are read off it, each the smallest scale where
it happens:
- the contact-loss onset: a run with a contact-loss phase (`metrics.contact_loss_spans`) that
  stays inside the robot's envelope;
- the actuator-limit onset: a run that leaves the envelope (a joint at its velocity limit or
  a commanded torque at its limit). The study stops counting there: a loss at or beyond this
  scale is not a loss of the controller but of a robot driven past its limits.
The speed a controller keeps contact up to is that of the last run before the first onset.
The seed's Exp. 3 claim is a ratio of joint-velocity norms: the hybrid controller keeps
contact up to ~2.9 rad/s, the conventional one loses it from ~0.8 rad/s. `speed_ratio` gives
ours, as a lower bound when the numerator controller never lost contact in the grid.
"""

import dataclasses as dc

# The speed figures of a run: its path phase's peaks.
SPEEDS = {"joint_speed_norm_rad_s": "peak_joint_speed_norm_rad_s",
          "tcp_speed_m_s": "peak_tcp_speed_m_s",
          "tcp_angular_speed_rad_s": "peak_tcp_angular_speed_rad_s"}


@dc.dataclass
class Onset:
    """Where something happens on a speed curve: the scale and the run's peak speeds."""

    speed_scale: float
    joint_speed_norm_rad_s: float
    tcp_speed_m_s: float
    tcp_angular_speed_rad_s: float
    what: str  # "contact loss", the envelope limits left, or "contact kept"

    @staticmethod
    def of(scale: float, metrics: dict, what: str) -> "Onset":
        return Onset(scale, **{k: float(metrics[m]) for k, m in SPEEDS.items()}, what=what)


@dc.dataclass
class SpeedCurve:
    """One variant's runs, in ascending speed scale."""

    variant: str
    scales: list[float]
    metrics: list[dict]  # comparison_metrics of each run

    def __post_init__(self):
        if len(self.scales) != len(self.metrics) or not self.scales:
            raise ValueError("a speed curve needs one metrics dict per scale, and a scale")
        if any(b <= a for a, b in zip(self.scales, self.scales[1:])):
            raise ValueError(f"speed scales must ascend, got {self.scales}")

    def actuator_onset(self) -> Onset | None:
        for scale, m in zip(self.scales, self.metrics):
            if not m["within_envelope"]:
                return Onset.of(scale, m, m["envelope_violation"])
        return None

    def loss_onset(self) -> Onset | None:
        for scale, m in zip(self.scales, self.metrics):
            if not m["within_envelope"]:
                return None  # the study stops counting at the envelope
            if m["contact_loss_count"] > 0:
                return Onset.of(scale, m, "contact loss")
        return None

    def kept_up_to(self) -> Onset | None:
        """The fastest run before the first onset (None if the slowest one already fails)."""
        kept = None
        for scale, m in zip(self.scales, self.metrics):
            if not m["within_envelope"] or m["contact_loss_count"] > 0:
                break
            kept = Onset.of(scale, m, "contact kept")
        return kept

    def as_dict(self) -> dict:
        def plain(onset):
            return None if onset is None else dc.asdict(onset)

        return {"scales": self.scales, "metrics": self.metrics,
                "loss_onset": plain(self.loss_onset()),
                "actuator_onset": plain(self.actuator_onset()),
                "kept_up_to": plain(self.kept_up_to())}


def onset_text(o: Onset | None, full: bool = False) -> str:
    """An onset in words: its speed scale and the run's peak speeds, in the short form of
    REPRODUCTION.md's tables, or `full` (as `hfic speed-limit` prints a curve: the scale to
    three decimals, and the limits an envelope onset left)."""
    if o is None:
        return "none on the grid"
    if not full:
        return (f"scale {o.speed_scale:.2f}: ||qdot|| {o.joint_speed_norm_rad_s:.2f} rad/s, "
                f"TCP {o.tcp_speed_m_s:.3f} m/s, {o.tcp_angular_speed_rad_s:.2f} rad/s")
    return (f"scale {o.speed_scale:.3f}: ||qdot|| {o.joint_speed_norm_rad_s:.2f} rad/s, "
            f"v {o.tcp_speed_m_s:.3f} m/s, omega {o.tcp_angular_speed_rad_s:.2f} rad/s"
            + ("" if o.what in ("contact loss", "contact kept") else f" ({o.what})"))


def curves_from_dict(data: dict) -> dict[str, SpeedCurve]:
    """The curves of a `curves_as_dict` object (e.g. a stored `--json`), to plot them again."""
    return {n: SpeedCurve(n, c["scales"], c["metrics"]) for n, c in data["curves"].items()}


@dc.dataclass
class SpeedRatio:
    """`faster` keeps contact up to `value` times the joint-velocity norm at which `slower`
    loses it; a lower bound when `faster` never lost contact on its curve."""

    value: float | None  # None: `slower` never lost contact, so there is no ratio
    lower_bound: bool
    text: str


def speed_ratio(faster: SpeedCurve, slower: SpeedCurve) -> SpeedRatio:
    """The seed's Exp. 3 ratio of joint-velocity norms (hybrid over conventional)."""
    lost = slower.loss_onset()
    kept = faster.kept_up_to()
    if lost is None:
        top = slower.kept_up_to()
        return SpeedRatio(None, False, f"{slower.variant} never lost contact on its curve"
                          + (f" (kept it up to ||qdot|| {top.joint_speed_norm_rad_s:.2f} "
                             f"rad/s)" if top else ""))
    if kept is None:
        return SpeedRatio(0.0, False, f"{faster.variant} failed already at the slowest scale")
    bound = faster.loss_onset() is None
    value = kept.joint_speed_norm_rad_s / lost.joint_speed_norm_rad_s
    return SpeedRatio(value, bound, f"{'>= ' if bound else ''}{value:.2f}: {faster.variant} "
                      f"keeps contact up to ||qdot|| {kept.joint_speed_norm_rad_s:.2f} rad/s"
                      f"{' (never lost it)' if bound else ''}, {slower.variant} loses it at "
                      f"{lost.joint_speed_norm_rad_s:.2f} rad/s")


def curves_as_dict(curves: dict[str, SpeedCurve], faster: str = "hybrid",
                   slower: str = "conventional") -> dict:
    """The JSON object of `hfic speed-limit --json`: every curve with its onsets, and the
    joint-speed ratio of `faster` over `slower` when both ran."""
    out = {"curves": {n: c.as_dict() for n, c in curves.items()}}
    if faster in curves and slower in curves:
        ratio = speed_ratio(curves[faster], curves[slower])
        out["ratio"] = {"faster": faster, "slower": slower, **dc.asdict(ratio)}
    return out


def format_speed_curves(curves: dict[str, SpeedCurve]) -> str:
    """Both onsets per variant, then the curves (one row per run)."""

    lines = []
    for name, c in curves.items():
        lines += [f"{name}:", f"  contact-loss onset    {onset_text(c.loss_onset(), True)}",
                  f"  actuator-limit onset  {onset_text(c.actuator_onset(), True)}",
                  f"  contact kept up to    {onset_text(c.kept_up_to(), True)}"]
    lines.append(f"  {'variant':>24}  {'scale':>6}  {'RMS [N]':>8}  {'min F [N]':>9}  "
                 f"{'losses':>6}  {'lift-offs':>9}  {'||qdot||':>8}  {'v [m/s]':>7}  "
                 f"{'omega':>6}  envelope")
    for name, c in curves.items():
        for scale, m in zip(c.scales, c.metrics):
            lines.append(
                f"  {name:>24}  {scale:>6.3f}  {m['force_rms_error_N']:>8.3f}  "
                f"{m['min_force_N']:>9.3f}  {m['contact_loss_count']:>6d}  "
                f"{m['lift_off_count']:>9d}  {m['peak_joint_speed_norm_rad_s']:>8.2f}  "
                f"{m['peak_tcp_speed_m_s']:>7.3f}  {m['peak_tcp_angular_speed_rad_s']:>6.2f}  "
                f"{m['envelope_violation'] or 'ok'}")
    return "\n".join(lines)
