"""The stored tables read back: by the names the criteria use (an optional study's once all
its tables are stored), the speed curves, and the sensitivity study's setups with both
controllers side by side."""

import dataclasses as dc
import json
from pathlib import Path
from types import SimpleNamespace

from ..analysis.speed_study import Onset, SpeedCurve, SpeedRatio, curves_from_dict, speed_ratio
from .catalog import ARMS, RESULTS, SENSITIVITY, SENSITIVITY_HYBRID, all_tables, optional_tables


def load(results: Path, name: str) -> dict:
    return json.loads((results / f"{name}.json").read_text())


def _namespace(value):
    """Nested JSON objects as attribute namespaces, for the criteria."""
    if isinstance(value, dict):
        return SimpleNamespace(**{k: _namespace(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_namespace(v) for v in value]
    return value


def stored_tables(results: Path = RESULTS, arms=ARMS) -> dict[str, SimpleNamespace]:
    """The names the criteria use: one per stored table (the optional studies' tables, the
    robustness study's and each arm's, once they have run)."""
    gated = {alias for group in optional_tables(arms).values() for alias in group}
    return {alias: _namespace(load(results, name)) for alias, name in all_tables(arms).items()
            if alias not in gated or (results / f"{name}.json").is_file()}


def has(tables: dict, group: str, arms=ARMS) -> bool:
    """Whether all the tables of the optional study `group` (catalog.optional_tables) are
    among `tables`: its claims are then judged and its section filled."""
    return set(optional_tables(arms)[group]) <= set(tables)


def stored_curves(name: str, results: Path = RESULTS) -> dict[str, SpeedCurve]:
    """The speed curves of a stored `<name>_speed_curves.json`, by variant."""
    return curves_from_dict(load(results, f"{name}_speed_curves"))


@dc.dataclass
class LikeForLike:
    """One setup of the sensitivity study run by both controllers."""

    setup: str
    conventional: SpeedCurve
    hybrid: SpeedCurve

    def conventional_bound(self) -> bool:
        """Lost contact already at the slowest scale: its onset is only an upper bound."""
        return (self.conventional.loss_onset() is not None
                and self.conventional.kept_up_to() is None)

    def hybrid_onset(self) -> Onset | None:
        """The hybrid controller's first onset: contact loss or actuator limit."""
        return self.hybrid.loss_onset() or self.hybrid.actuator_onset()

    def ratio(self) -> SpeedRatio:
        """speed_ratio (hybrid over conventional), also a lower bound where the
        conventional onset is an upper bound."""
        ratio = speed_ratio(self.hybrid, self.conventional)
        return dc.replace(ratio, lower_bound=ratio.lower_bound or (
            ratio.value is not None and self.conventional_bound()))

    def scale_ratio(self) -> float | None:
        """The same ratio in path speed (speed scales): the hybrid controller's peak
        ||qdot|| is lower than the conventional one's at the same path speed, as it tracks
        the path more closely."""
        lost, kept = self.conventional.loss_onset(), self.hybrid.kept_up_to()
        return None if lost is None or kept is None else kept.speed_scale / lost.speed_scale


def like_for_like(results: Path = RESULTS) -> list[LikeForLike]:
    conventional = stored_curves(SENSITIVITY, results)
    hybrid = stored_curves(SENSITIVITY_HYBRID, results)
    return [LikeForLike(n, c, hybrid[n]) for n, c in conventional.items()]
