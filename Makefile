# The two commands of the README, plus the pieces they are made of.
#   make eval   set up (virtualenv, release build) and reproduce the paper's Table 6 and figures
#   make test   set up and run every test (the lint, Rust crates, then pytest)

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out
LINT_PATHS := morphenv tests benchmarks examples

.PHONY: setup setup-sb3 setup-lint eval test lint test-rust test-python bench fmt

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# Editable install: maturin builds morphenv._core in release mode into morphenv/.
# Re-run after changing Rust code (cargo's incremental build keeps it quick).
setup: $(PY)
	$(PY) -m pip install --quiet -e '.[test]'

# The training stack (stable-baselines3, torch: ~5 GB) is only needed for RL training and its tests.
setup-sb3: setup
	$(PY) -m pip install --quiet -e '.[test,sb3]'

setup-lint: setup
	$(PY) -m pip install --quiet -e '.[test,lint]'

eval: setup
	$(VENV)/bin/morphenv eval --plot $(OUT)/figures --export $(OUT)/trajectories

# clippy gets the venv's interpreter, as maturin gives it, so pyo3's build script sees one Python.
lint: setup-lint
	PYO3_PYTHON=$(abspath $(PY)) cargo clippy --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)
	$(PY) -m mypy.stubtest morphenv._core

test-rust:
	cargo test -p morphenv-core --release

test-python: setup-sb3
	$(PY) -m pytest

test: lint test-rust test-python

bench: setup
	$(PY) -m pip install --quiet -r benchmarks/requirements.txt
	cargo bench -p morphenv-core --bench plant
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_envs.py

fmt: setup-lint
	cargo fmt --all
	$(VENV)/bin/ruff check --fix $(LINT_PATHS)
	$(VENV)/bin/ruff format $(LINT_PATHS)
