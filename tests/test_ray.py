"""morphenv.backends.ray against a real Ray instance (``ray.init(num_cpus=2)``, once for the
module): the same numbers as LocalBackend bit for bit, a SIGKILLed worker's chunk retried and
counted once, refusals that keep their name across the worker boundary, an unreachable address
refused within seconds, ``morphenv tune --backend ray``.

Skipped without Ray (``pip install 'morphenv[distributed]'``). About 30 s, most of it starting
Ray and its workers."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray")

import morphenv  # noqa: E402
from morphenv import suites as SUITES  # noqa: E402, N812
from morphenv.backends import RayBackend  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.evaluation import LocalBackend  # noqa: E402

GAIN_SETS = [None, {"mmfac": {"roll": {"rho1": 0.016}}}, "tuned-mmfac-v0"]


@pytest.fixture(scope="module", autouse=True)
def cluster():
    if ray.is_initialized():
        ray.shutdown()
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="warning")
    yield
    ray.shutdown()


def assert_same(a, b):
    for k in ("ase", "atae", "tec", "termination", "steps"):
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape and x.dtype == y.dtype, k
        assert np.array_equal(x, y), k


# --------------------------------------------------------------------------------------------
# the same numbers


@pytest.mark.parametrize("chunk", [1000, 37, 1])
@pytest.mark.parametrize("controller", ["mmfac", "pd-mfac"])
def test_evaluate_gains_equals_the_local_backend_bit_for_bit(controller, chunk):
    suite = SUITES.get("val-v0").head(13 if chunk == 1 else 40)
    gains = [None, "tuned-pd-mfac-v0"] if controller == "pd-mfac" else GAIN_SETS
    overrides = {"steps": 400, "sensor_noise": (0.001, 0.01), "delay_steps": 1}
    local = morphenv.evaluate_gains(controller, gains, suite, backend=LocalBackend(2), **overrides)
    far = morphenv.evaluate_gains(controller, gains, suite, backend=RayBackend(chunk=chunk), **overrides)
    assert_same(far, local)


def test_full_episodes_with_divergences_equal_the_local_backend():
    suite = SUITES.get("test-noise-v0").head(30)
    wild = {"mmfac": {ch: {"rho1": 1.0} for ch in ("roll", "yaw", "pitch")}}  # diverges on every scenario
    local = morphenv.evaluate_gains("mmfac", [None, wild], suite, threads=2)
    far = morphenv.evaluate_gains("mmfac", [None, wild], suite, backend=RayBackend(chunk=16))
    assert far.failed[1].all() and not far.failed[0].any()
    assert_same(far, local)


def dispersed_runs(n, steps=None):
    """``n`` runs of val-v0 scenarios, each with its own dispersed vehicle, delays, sensor faults
    and gains, some of them diverging."""
    rng = np.random.default_rng(11)
    refs = list(SUITES.get("val-v0"))
    runs = []
    for i in range(n):
        overrides = {
            "vehicle_scale": {"mass": float(rng.uniform(0.9, 1.1)), "C_m_delta": float(rng.uniform(0.7, 1.3))},
            "input_delay_steps": int(i % 4),
            "sensor_bias": {"roll": float(rng.uniform(-0.01, 0.01))},
            "sensor_noise": (0.001 * (i % 3), 0.0),
            "gains": "tuned-mmfac-v0" if i % 5 == 0 else None,
        }
        if steps is not None:
            overrides["steps"] = steps + 20 * (i % 4)
        runs.append((refs[i % len(refs)], overrides))
    return runs


@pytest.mark.parametrize("record_every", [0, 7])
def test_evaluate_runs_equals_the_local_backend_bit_for_bit(record_every):
    from morphenv.evaluation import evaluate_runs

    runs = dispersed_runs(23, steps=150)
    local = evaluate_runs("mmfac", runs, backend=LocalBackend(2), record_every=record_every)
    far = evaluate_runs("mmfac", runs, backend=RayBackend(chunk=4), record_every=record_every)
    for k in ("ase", "atae", "tec", "termination", "steps", "peak_error"):
        x, y = getattr(far, k), getattr(local, k)
        assert x.dtype == y.dtype and np.array_equal(x, y), k
    if record_every:
        assert far.errors.dtype == local.errors.dtype == np.float32
        assert far.errors.shape == local.errors.shape and np.array_equal(far.errors, local.errors, equal_nan=True)
        assert np.array_equal(far.times, local.times)
    else:
        assert far.errors is None and local.errors is None


def test_run_many_refusal_names_the_run_by_its_index_in_the_call():
    from morphenv.simulation import run_options

    runs = [(ref.core(), run_options({"steps": 50}, "mmfac")) for ref in SUITES.get("val-v0").head(9)]
    runs[7] = (("paper", 9, 0), runs[7][1])
    with pytest.raises(ParameterError, match=r"runs\[7\]\.case") as far:
        RayBackend(chunk=2).run_many("mmfac", runs, 0)
    with pytest.raises(ParameterError, match=r"runs\[7\]\.case") as local:
        LocalBackend(1).run_many("mmfac", runs, 0)
    assert (str(far.value), far.value.name, far.value.valid) == (str(local.value), local.value.name, local.value.valid)


# --------------------------------------------------------------------------------------------
# a worker killed mid-job


def _chunk_workers():
    """PIDs of this session's Ray workers running a chunk (their process title names the task);
    each is a child of the raylet this process started."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                title = f.read()
            with open(f"/proc/{entry}/stat") as f:
                parent = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{parent}/stat") as f:
                grandparent = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if title.startswith((b"ray::_gains_chunk", b"ray::_runs_chunk")) and grandparent == os.getpid():
            pids.append(int(entry))
    return pids


def kill_workers_while(job, count):
    """``job()``'s result while ``count`` chunk workers are SIGKILLed, one after the other, as
    each is seen running a chunk."""
    killed = []

    def kill():
        deadline = time.monotonic() + 30
        while len(killed) < count and time.monotonic() < deadline:
            for pid in _chunk_workers():
                if pid not in killed:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    time.sleep(0.3)  # let the next chunk start on a fresh worker
                    break
            time.sleep(0.01)

    killer = threading.Thread(target=kill)
    killer.start()
    result = job()
    killer.join()
    assert len(killed) == count, "the job ended before its workers could be killed"
    return result


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="finds the worker processes in /proc")
def test_a_sigkilled_worker_is_retried_and_every_episode_counted_once():
    suite = SUITES.get("val-v0")
    gains = [None, "tuned-mmfac-v0"] * 12  # 2400 episodes: seconds on 2 workers
    backend = RayBackend(chunk=50, max_retries=3)
    far = kill_workers_while(lambda: morphenv.evaluate_gains("mmfac", gains, suite, backend=backend), 2)
    assert_same(far, morphenv.evaluate_gains("mmfac", gains, suite, threads=2))


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="finds the worker processes in /proc")
def test_a_study_with_sigkilled_workers_yields_every_run_exactly_once():
    from morphenv.evaluation import evaluate_runs

    runs = dispersed_runs(1500)  # full episodes: seconds on 2 workers
    backend = RayBackend(chunk=40, max_retries=3)
    far = kill_workers_while(lambda: evaluate_runs("mmfac", runs, backend=backend, record_every=100), 2)
    local = evaluate_runs("mmfac", runs, threads=2, record_every=100)
    assert far.ase.shape == (len(runs),)
    for k in ("ase", "atae", "tec", "termination", "steps", "peak_error"):
        assert np.array_equal(getattr(far, k), getattr(local, k)), k
    assert np.array_equal(far.errors, local.errors, equal_nan=True)


def test_a_chunk_whose_workers_keep_dying_fails_clearly():
    suite = SUITES.get("val-v0")
    stop = threading.Event()

    def kill_every_worker():
        while not stop.is_set():
            for pid in _chunk_workers():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.005)

    killer = threading.Thread(target=kill_every_worker)
    killer.start()
    try:
        with pytest.raises(morphenv.MorphenvError, match="max_retries = 0"):
            morphenv.evaluate_gains("mmfac", [None] * 20, suite, backend=RayBackend(chunk=500, max_retries=0))
    finally:
        stop.set()
        killer.join()


# --------------------------------------------------------------------------------------------
# refusals


def test_a_refusal_on_a_worker_keeps_its_name():
    with pytest.raises(ParameterError, match="rudder_lag") as info:
        morphenv.evaluate_gains("mmfac", [None], "val-v0", backend=RayBackend(), rudder_lag=-1.0)
    assert info.value.name == "rudder_lag" and info.value.valid


def test_a_worker_with_another_morphenv_version_is_refused(monkeypatch):
    from morphenv import _core

    monkeypatch.setattr(_core, "__version__", "0.0.0-other")  # this process only: the workers keep theirs
    with pytest.raises(morphenv.MorphenvError, match="same version on every node"):
        morphenv.evaluate_gains("mmfac", [None], SUITES.get("val-v0").head(4), backend=RayBackend())


def test_an_unreachable_address_is_refused_within_seconds():
    start = time.monotonic()
    with pytest.raises(ParameterError, match="127.0.0.1:1") as info:
        RayBackend(address="127.0.0.1:1", connect_timeout_s=2).connect()
    assert info.value.name == "address" and "ray start --head" in str(info.value)
    assert time.monotonic() - start < 5


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"address": "no-port"}, "address"),
        ({"address": "host:99999"}, "address"),
        ({"address": 6379}, "address"),
        ({"address": "127.0.0.1:6379", "num_cpus": 2}, "num_cpus"),
        ({"chunk": 0}, "chunk"),
        ({"max_retries": -1}, "max_retries"),
        ({"connect_timeout_s": 0}, "connect_timeout_s"),
    ],
)
def test_bad_arguments_are_refused_naming_them(kw, name):
    with pytest.raises(ParameterError, match=name) as info:
        RayBackend(**kw)
    assert info.value.name == name


# --------------------------------------------------------------------------------------------
# morphenv tune --backend ray


@pytest.mark.parametrize("dispersed", [False, True])
def test_cli_tune_with_the_ray_backend_finds_the_same_gains(tmp_path, capsys, dispersed):
    pytest.importorskip("cmaes")
    from morphenv.cli import main

    common = ["tune", "--budget", "8", "--scenarios", "2", "--population", "4", "--test-suite", "none", "--no-progress", "--json"]
    common += ["--dispersions", "default"] if dispersed else []
    assert main([*common, "--out", str(tmp_path / "local")]) == 0
    assert main([*common, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    capsys.readouterr()

    def gains(d):
        return json.loads((tmp_path / d / "gains.json").read_text())["gains"]

    assert gains("ray") == gains("local")
    assert main([*common, "--out", str(tmp_path / "x"), "--address", "127.0.0.1:1"]) == 2
    assert "--backend ray" in capsys.readouterr().err
    assert main([*common, "--out", str(tmp_path / "x"), "--backend", "ray", "--address", "127.0.0.1:1"]) == 2
    assert "address '127.0.0.1:1'" in capsys.readouterr().err
