"""The compiled kernels (numba njit, cache=True): every one of the package is registered
where it is defined (`model.compiled.kernel`), `kernels.load_kernels` (the registered
warm-ups) calls each once on the types a tick gives it (a typing error shows in the suite), a
simulation built after it compiles nothing more, and a second interpreter loads every kernel
from the on-disk cache instead of compiling it again."""

import json
import subprocess
import sys

# Runs in a fresh interpreter: every module of the package imported, the compiled kernels
# found in them and not registered, a short Sim. 1 run (its builder loads the kernels),
# then, per registered kernel, its signatures after the build and after the run, and the
# cache's hits and misses (numba's dispatcher statistics); then short runs of what Sim. 1
# lacks (the momentum observer, the approach and its blending, the conventional loop,
# whose kernels read discrete states: read-only arrays, a type of their own), each
# listing the kernels it compiled after its build.
EXERCISE = r"""
import importlib, json, pkgutil
from numba.core.registry import CPUDispatcher
from pydrake.systems.analysis import Simulator
import hfic_drake
from hfic_drake.model.compiled import KERNELS
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario

modules = [importlib.import_module(m.name) for m in pkgutil.walk_packages(
    hfic_drake.__path__, "hfic_drake.") if m.name != "hfic_drake.reproduction"]
found = {f"{m.__name__}.{name}" for m in modules for name, k in vars(m).items()
         if isinstance(k, CPUDispatcher) and k.__module__ == m.__name__}
station = build_diagram(load_scenario(diagrams_dir() / "sim1_circle_flat.yaml"))
built = {name: len(k.signatures) for name, k in KERNELS.items()}
Simulator(station.diagram).AdvanceTo(0.2)
ran = {name: len(k.signatures) for name, k in KERNELS.items()}
late_elsewhere = {}
for file, text in [("exp1_figure_eight_flat.yaml", ""),
                   ("exp1_figure_eight_flat.yaml", "controller: !Conventional {}")]:
    other = build_diagram(load_scenario(diagrams_dir() / file, text))
    before = {name: len(k.signatures) for name, k in KERNELS.items()}
    Simulator(other.diagram).AdvanceTo(0.05)
    late_elsewhere.update({f"{file} {text}": [n for n, k in KERNELS.items()
                                              if len(k.signatures) != before[n]]})
print(json.dumps({"unregistered": sorted(found - set(KERNELS)),
                  "late_elsewhere": late_elsewhere, "kernels": {
    name: dict(built=built[name], ran=ran[name], hits=sum(k.stats.cache_hits.values()),
               misses=sum(k.stats.cache_misses.values())) for name, k in KERNELS.items()}}))
"""


def run_exercise() -> dict:
    done = subprocess.run([sys.executable, "-c", EXERCISE], check=True, capture_output=True,
                          text=True)
    return json.loads(done.stdout.splitlines()[-1])


def test_every_kernel_is_loaded_before_the_run_and_a_second_interpreter_reuses_it():
    exercise = run_exercise()  # compiles what the cache lacks (or loads it)
    assert not exercise["unregistered"], \
        f"compiled without model.compiled.kernel: {exercise['unregistered']}"
    first = exercise["kernels"]
    assert len(first) >= 30, sorted(first)
    unloaded = [name for name, s in first.items() if s["built"] == 0]
    assert not unloaded, f"kernels that no registered warm-up calls: {unloaded}"
    late = {name: s for name, s in first.items() if s["ran"] != s["built"]}
    assert not late, f"kernels compiled during the run, after load_kernels: {late}"
    late = {run: names for run, names in exercise["late_elsewhere"].items() if names}
    assert not late, f"kernels compiled during the run, after load_kernels: {late}"
    second = run_exercise()["kernels"]
    assert second.keys() == first.keys()
    recompiled = {name: s for name, s in second.items() if s["misses"] or not s["hits"]}
    assert not recompiled, f"compiled again instead of loaded from the cache: {recompiled}"
