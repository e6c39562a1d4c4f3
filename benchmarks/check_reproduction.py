"""Re-runs Section IV scenarios with the current code and prints their force metrics next to
the stored results in reproduction/*.json (which it does not change).

    python benchmarks/check_reproduction.py [NAME ...]    # default: Sim. 1 and Exp. 3
"""

import argparse
import json
import time

from hfic_drake.runs.compare import compare
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.studies.catalog import RESULTS

METRICS = ("force_rms_error_N", "force_max_error_N", "force_mean_error_N",
           "contact_loss_count", "max_penetration_m")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=["sim1_circle_flat", "exp3_cylinder_fast"])
    args = parser.parse_args()
    for name in args.names:
        stored = json.loads((RESULTS / f"{name}.json").read_text())
        start = time.process_time()
        runs = compare(load_scenario(diagrams_dir() / f"{name}.yaml"), progress=False,
                       log=lambda _: None)
        print(f"{name}: {time.process_time() - start:.1f} CPU s")
        print(f"  {'variant':<24} {'metric':<20} {'stored':>12} {'now':>12} {'change':>10}")
        for variant, (_, metrics) in runs.items():
            for key in METRICS:
                old, new = stored[variant][key], metrics[key]
                change = f"{100 * (new - old) / abs(old):+9.2f}%" if old else f"{new - old:+10.4g}"
                print(f"  {variant:<24} {key:<20} {old:12.6g} {new:12.6g} {change}")


if __name__ == "__main__":
    main()
