# The two commands of the README, plus the pieces they are made of.
#   make eval   set up (virtualenv, release build) and reproduce the paper's Table 6 and figures
#   make test   set up (the training stack too: see setup-sb3; RLlib in .venv-rllib: see setup-rllib) and run every test (the lint, Rust crates, pytest, the RLlib tests)

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out
LINT_PATHS := morphenv tests benchmarks examples

.PHONY: setup setup-sb3 setup-rllib setup-lint eval test lint test-rust test-python test-rllib bench fmt

# uv installs the packages: from one cache inside the clone, hardlinked into both virtualenvs, so
# PyTorch is downloaded and stored once for .venv and .venv-rllib (pip unpacked a copy into each).
# The cache sits beside the virtualenvs because a hardlink cannot cross filesystems (uv would copy);
# set UV_CACHE_DIR to share one between clones. uv comes from PyPI into a virtualenv of its own,
# which needs nothing but $(PYTHON) and its pip (a --user install is refused inside a virtualenv
# and by an externally managed Python). Pinned to one minor release: uv is 0.x, and a minor
# release may change what it resolves or how it links.
UV_VENV := .cache/uv-venv
UV := $(UV_VENV)/bin/uv
UV_VERSION := uv>=0.13.15,<0.14
export UV_CACHE_DIR ?= $(abspath .cache/uv)
export UV_LINK_MODE := hardlink
# Packages left out of every install: triton, which PyPI's torch requires for compiling kernels on
# a GPU (torch.compile's CUDA backend; nothing here compiles, nor runs on a GPU) and which is 1.0 GB
# of the 7.3 GB the setup took with it. torch imports and trains without it; the CUDA libraries
# stay, since libtorch links them. The list is written beside the uv cache when uv is installed.
UV_EXCLUDES := triton
export UV_EXCLUDE := $(abspath .cache/uv-excludes.txt)
# pip compiled every module of every package at install; uv does not (--compile-bytecode would, at
# a cost in time and disk in each virtualenv), and Python caches the bytecode of what it imports on
# first use, unless PYTHONDONTWRITEBYTECODE is set: then every process (each test's subprocess,
# each Ray worker) compiles torch's modules again. So the commands make runs may cache bytecode.
unexport PYTHONDONTWRITEBYTECODE
UV_PIP = $(UV) pip install --python

$(UV):
	$(PYTHON) -m venv $(UV_VENV)
	$(UV_VENV)/bin/python -m pip install --quiet '$(UV_VERSION)'

$(UV_EXCLUDE): Makefile | $(UV)
	printf '%s\n' $(UV_EXCLUDES) > $@

$(PY): | $(UV) $(UV_EXCLUDE)
	$(PYTHON) -m venv $(VENV)

# Editable install: maturin builds morphenv._core in release mode into morphenv/. uv rebuilds a
# local package on every install, so re-running after a Rust change rebuilds the extension
# (cargo's incremental build keeps it quick); every virtualenv shares that one build in target/.
setup: $(PY)
	$(UV_PIP) $(PY) --quiet -e '.[test]'

# The training stack (stable-baselines3, PyTorch; sbx with JAX, which the shipped GainTuning-v2 SAC
# entry trains with: about 120 MB to download, 0.6 GB installed) is only needed for RL training and
# its tests.
# PyPI's torch for Linux is the CUDA build: with its nvidia-* wheels most of the 3.6 GB make test
# downloads and of .venv's 6.2 GB (README, Quick start), kept once in the uv cache for both
# virtualenvs. Said before it starts; once the stack is there, a quiet reinstall of the package
# (the extension rebuilt) is all it does.
SB3_NOTE := make: installing the training stack into $(VENV): stable-baselines3 and PyTorch from PyPI, \
whose Linux wheel is the CUDA build (about 3.5 GB to download with its nvidia-* libraries, 6 GB installed, \
once for both virtualenvs), and sbx with JAX (0.1 GB to download, 0.6 GB installed). Only RL training and its tests need it; 'make eval' does not.

setup-sb3: $(PY)
	@if $(PY) -c 'import importlib.util as u, sys; sys.exit(not (u.find_spec("torch") and u.find_spec("stable_baselines3")))'; then \
		echo "$(UV_PIP) $(PY) --quiet -e '.[test,sb3,sbx,tune,distributed]'"; \
		$(UV_PIP) $(PY) --quiet -e '.[test,sb3,sbx,tune,distributed]'; \
	else \
		echo "$(SB3_NOTE)"; \
		echo "$(UV_PIP) $(PY) -e '.[test,sb3,sbx,tune,distributed]'"; \
		$(UV_PIP) $(PY) -e '.[test,sb3,sbx,tune,distributed]'; \
	fi

# RLlib pins gymnasium==1.2.2 (pyproject's [rllib] extra says why), so it gets a virtualenv of its
# own, the package installed editable there as in .venv (the same build of morphenv._core). Its
# torch is the same wheel as .venv's: the uv cache serves it, hardlinked, no second copy.
RLLIB_VENV ?= .venv-rllib
RLLIB_PY := $(RLLIB_VENV)/bin/python

$(RLLIB_PY): | $(UV) $(UV_EXCLUDE)
	$(PYTHON) -m venv $(RLLIB_VENV)

setup-rllib: $(RLLIB_PY)
	$(UV_PIP) $(RLLIB_PY) --quiet -e '.[test,rllib]'

setup-lint: setup
	$(UV_PIP) $(PY) --quiet -e '.[test,lint]'

eval: setup
	$(VENV)/bin/morphenv eval --plot $(OUT)/figures --export $(OUT)/trajectories

# clippy gets the venv's interpreter, as maturin gives it, so pyo3's build script sees one Python.
lint: setup-lint
	PYO3_PYTHON=$(abspath $(PY)) cargo clippy --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)
	$(PY) -m mypy.stubtest --mypy-config-file pyproject.toml morphenv._core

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
	$(UV_PIP) $(PY) --quiet -r benchmarks/requirements.txt
	cargo bench -p morphenv-core --bench plant
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_evaluate.py
	$(PY) benchmarks/bench_envs.py

fmt: setup-lint
	cargo fmt --all
	$(VENV)/bin/ruff check --fix $(LINT_PATHS)
	$(VENV)/bin/ruff format $(LINT_PATHS)
