# The two commands of the README: `make run` and `make test`. Both create .venv when it is
# missing and install the package (with its test extra) into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test bench reproduce clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

# The seed's headline result: Experiment 3, hybrid vs conventional on the cylinder. It is
# meant to be run again, so it replaces its own outputs (--overwrite; docs/cli.md).
run: $(STAMP)
	$(BIN)/hfic compare diagrams/exp3_cylinder_fast.yaml --out out --json out/exp3_cylinder_fast.json --html out/exp3_cylinder_fast --overwrite

test: $(STAMP)
	$(BIN)/python -m pytest -n auto --dist worksteal --durations=15

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

# Re-simulates Section IV, the second arm included (41 minutes on 2 cores from a fresh clone,
# install and first compilation included), and rewrites REPRODUCTION.md.
reproduce: $(STAMP)
	$(BIN)/hfic reproduce --run

clean:
	rm -rf out .pytest_cache
