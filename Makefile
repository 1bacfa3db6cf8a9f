# The two commands of the README, plus the pieces they are made of.
#   make eval   set up (virtualenv, release build) and reproduce the paper's Table 6 and figures
#   make test   set up (the training stack too: see setup-sb3; RLlib in .venv-rllib: see setup-rllib) and run every test (the lint, Rust crates, pytest, the RLlib tests)

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out
LINT_PATHS := morphenv tests benchmarks examples

.PHONY: setup setup-sb3 setup-rllib setup-lint eval test lint test-rust test-python test-rllib bench fmt

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# Editable install: maturin builds morphenv._core in release mode into morphenv/.
# Re-run after changing Rust code (cargo's incremental build keeps it quick).
setup: $(PY)
	$(PY) -m pip install --quiet -e '.[test]'

# The training stack (stable-baselines3, PyTorch) is only needed for RL training and its tests.
# PyPI's torch for Linux is the CUDA build: with its nvidia-* wheels 3.0 GB to download and 5.5 GB
# installed (torch 2.15), once per virtualenv. Said before it starts, and pip shows its progress;
# once the stack is there, a quiet reinstall of the package (the extension rebuilt) is all it does.
SB3_NOTE := make: installing the training stack into $(VENV): stable-baselines3 and PyTorch from PyPI, \
whose Linux wheel is the CUDA build (about 3 GB to download with its nvidia-* libraries, 5.5 GB installed). \
Only RL training and its tests need it; 'make eval' does not.

setup-sb3: $(PY)
	@if $(PY) -c 'import stable_baselines3, torch' 2>/dev/null; then \
		echo "$(PY) -m pip install --quiet -e '.[test,sb3,tune,distributed]'"; \
		$(PY) -m pip install --quiet -e '.[test,sb3,tune,distributed]'; \
	else \
		echo "$(SB3_NOTE)"; \
		echo "$(PY) -m pip install -e '.[test,sb3,tune,distributed]'"; \
		$(PY) -m pip install -e '.[test,sb3,tune,distributed]'; \
	fi

# RLlib pins gymnasium==1.2.2 (pyproject's [rllib] extra says why), so it gets a virtualenv of its
# own, the package installed editable there as in .venv (the same maturin build of morphenv._core).
# Its torch is the same wheel as .venv's: pip's cache serves the second install.
RLLIB_VENV ?= .venv-rllib
RLLIB_PY := $(RLLIB_VENV)/bin/python

$(RLLIB_PY):
	$(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_PY) -m pip install --quiet --upgrade pip

setup-rllib: $(RLLIB_PY)
	$(RLLIB_PY) -m pip install --quiet -e '.[test,rllib]'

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

# The tests build without fat LTO and with 16 codegen units (cargo's own release defaults):
# linking each test binary and example with fat LTO, one codegen unit, was most of a first run,
# and LTO changes no result (Rust does not reassociate or fuse floating-point operations).
# The extension, the examples run by hand and `cargo bench` keep the workspace's release profile.
TEST_PROFILE := CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16

test-rust:
	$(TEST_PROFILE) cargo test -p morphenv-core --release

test-python: setup-sb3
	$(PY) -m pytest

# Only tests/rllib, in .venv-rllib (the main run skips them: they need that virtualenv's pins).
test-rllib: setup-rllib
	$(RLLIB_PY) -m pytest tests/rllib

# The training stack first, so its download is announced before the long steps, not after.
test: setup-sb3 lint test-rust test-python test-rllib

bench: setup
	$(PY) -m pip install --quiet -r benchmarks/requirements.txt
	cargo bench -p morphenv-core --bench plant
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_evaluate.py
	$(PY) benchmarks/bench_envs.py

fmt: setup-lint
	cargo fmt --all
	$(VENV)/bin/ruff check --fix $(LINT_PATHS)
	$(VENV)/bin/ruff format $(LINT_PATHS)
