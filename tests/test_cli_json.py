"""Every ``--json`` output of the command line is strict JSON: one document, NaN and infinity as
``null``, never the bare ``NaN``/``Infinity`` tokens Python's json module writes by default."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from morphenv.cli import main
from morphenv.report import to_json


def _refuse(token: str):
    raise AssertionError(f"not strict JSON: {token}")


def strict(text: str):
    return json.loads(text, parse_constant=_refuse)


def json_of(capsys, argv: list[str]):
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0
    return strict(out)


def test_to_json_writes_nan_and_infinity_as_null_and_numpy_as_numbers():
    value = {"nan": math.nan, "inf": [math.inf, -math.inf], "np": np.float32("nan"), "i": np.int64(3), "a": np.array([1.5, np.nan]), 2: (True,)}
    assert strict(to_json(value)) == {"nan": None, "inf": [None, None], "np": None, "i": 3, "a": [1.5, None], "2": [True]}


@pytest.mark.parametrize(
    "argv",
    [
        ["eval", "--case", "1", "--controller", "mmfac", "--json"],
        ["score", "--policy", "pd-mfac", "--episodes", "1", "--json"],
        ["eval", "--policy", "pd-mfac", "--episodes", "1", "--json"],
    ],
)
def test_eval_and_score_json_is_strict(argv, capsys):
    assert strict(json.dumps(json_of(capsys, argv)))  # round-trips


def test_score_suite_json_is_strict(capsys):
    pytest.importorskip("scipy")
    data = json_of(capsys, ["score", "--policy", "pd-mfac", "--suite", "paper", "--baselines", "mmfac", "--json"])
    assert data["suites"][0]["scores"]["policy"]["ase"]["low"] is None  # 2 episodes, no interval: null, not NaN


def test_robustness_json_is_strict(tmp_path, capsys):
    pytest.importorskip("scipy")
    argv = ["robustness", "--policy", "mmfac", "--runs", "4", "--steps", "100", "--out", str(tmp_path / "r"), "--no-progress", "--json"]
    assert json_of(capsys, argv)["policies"]["mmfac"]["runs"] == 4


def test_tune_json_is_strict(tmp_path, capsys):
    pytest.importorskip("cmaes")
    argv = ["tune", "--out", str(tmp_path / "t"), "--budget", "8", "--scenarios", "1", "--population", "4", "--test-suite", "none", "--no-progress", "--json"]
    assert json_of(capsys, argv)["episodes"] == 8


def test_headroom_json_is_strict(tmp_path, capsys):
    pytest.importorskip("cmaes")
    argv = [
        "headroom",
        "--gains",
        "tuned-mmfac-v0",
        "--scenarios",
        "1",
        "--budget",
        "4",
        "--population",
        "4",
        "--out",
        str(tmp_path / "h"),
        "--no-progress",
        "--json",
    ]
    assert json_of(capsys, argv)["summary"]["scenarios"] == 1


@pytest.mark.parametrize(
    "target, argv",
    [
        ("morphenv.tuning.run.tune", ["tune", "--out", "OUT", "--json"]),
        ("morphenv.tuning.headroom.headroom", ["headroom", "--gains", "tuned-mmfac-v0", "--out", "OUT", "--json"]),
        ("morphenv.robustness.robustness", ["robustness", "--policy", "mmfac", "--out", "OUT", "--json"]),
        ("morphenv.rl_study.run_study", ["rl-study", "--out", "OUT"]),
        ("morphenv.cli.score.score_suites", ["score", "--policy", "mmfac", "--json"]),
        ("morphenv.cli.score.score_suites", ["score", "--policy", "mmfac", "--episodes", "1", "--json"]),
    ],
)
def test_a_nan_in_any_command_s_result_is_written_as_null(target, argv, tmp_path, monkeypatch, capsys):
    """What a run returns reaches stdout through the one writer: a NaN (no episode completed)
    or an infinity is null there, whichever command returned it."""
    monkeypatch.setattr(target, lambda *a, **k: {"value": math.nan, "worst": math.inf, "path": tmp_path})
    data = json_of(capsys, [str(tmp_path) if a == "OUT" else a for a in argv])
    assert data == {"value": None, "worst": None, "path": str(tmp_path)}
