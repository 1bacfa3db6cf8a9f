"""The ``morphenv`` command line: ``eval`` (the paper module behind it and its figures) and
``score`` (with its deprecated alias ``eval --policy`` and the registry of policy loaders)."""

import csv
import importlib.util
import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import morphenv
from morphenv import paper, policies
from morphenv.baselines import MmfacPolicy
from morphenv.cli import main
from morphenv.report import fmt


def run_json(capsys, *args):
    code = main(["eval", "--json", *args])
    out = capsys.readouterr().out
    assert code == 0
    return json.loads(out)  # the whole of stdout is one JSON document


def test_eval_json_has_four_results_in_table6_order(capsys):
    data = run_json(capsys)
    results = data["results"]
    assert [(r["case"], r["controller"]) for r in results] == [(1, "pd-mfac"), (1, "mmfac"), (2, "pd-mfac"), (2, "mmfac")]
    assert data["vehicle"] == "paper-surrogate" and "surrogate" in data["note"]
    for r in results:
        assert r["termination"] == "none"
        assert r["paper"] == paper.TABLE6[(r["case"], r["controller"])]
        for k in ("ase", "atae", "tec"):
            assert r["ours"][k] > 0
            assert r["ratio"][k] == pytest.approx(r["ours"][k] / r["paper"][k])
            # a sanity band, not a target: same order of magnitude as the paper
            assert 0.2 < r["ratio"][k] < 5
        assert set(r["end_of_phase_error_deg"]) == {"A", "C", "E"}
        for errors in r["end_of_phase_error_deg"].values():
            assert set(errors) == {"phi", "psi", "gamma"}
            assert all(math.isfinite(v) and abs(v) < 5 for v in errors.values())
    assert set(data["tec_step"]) == {"pd-mfac", "mmfac"}
    assert data["tec_step"]["mmfac"]["paper"] == pytest.approx(0.0159)


def test_eval_json_matches_simulate(capsys):
    (r,) = run_json(capsys, "--case", "2", "--controller", "pd-mfac")["results"]
    traj = morphenv.simulate(case=2, controller="pd-mfac", seed=0)
    assert r["ours"] == pytest.approx(traj.indices, rel=1e-12)
    i = int(np.searchsorted(traj["t"], 10.0 - 0.005)) - 1  # last step of phase A, t = 9.99 s
    assert traj["t"][i] == pytest.approx(9.99)
    assert r["end_of_phase_error_deg"]["A"]["phi"] == pytest.approx(np.degrees(traj["phi_ref"][i] - traj["phi"][i]))


def test_case_and_controller_select_one_result(capsys):
    results = run_json(capsys, "--case", "1", "--controller", "mmfac")["results"]
    assert len(results) == 1
    assert (results[0]["case"], results[0]["controller"]) == (1, "mmfac")
    # repeatable, deduplicated, returned in Table 6 order
    results = run_json(capsys, "--case", "2", "--case", "1", "1", "--controller", "mmfac")["results"]
    assert [(r["case"], r["controller"]) for r in results] == [(1, "mmfac"), (2, "mmfac")]


def test_substeps_passthrough(capsys):
    data = run_json(capsys, "--case", "1", "--controller", "mmfac", "--substeps", "3")
    assert data["overrides"] == {"substeps": 3}
    assert data["results"][0]["termination"] == "none"


def test_text_table_states_surrogate(capsys):
    assert main(["eval"]) == 0
    out = capsys.readouterr().out
    assert "SURROGATE" in out and "docs/vehicle.md" in out and "not the paper's data" in out.lower()
    for label in ("PD-MFAC", "MMFAC", "ASE", "ATAE", "TEC", "ours", "paper", "ratio", "TEC step", "end of A"):
        assert label in out
    assert "25.3916" in out and "21.2048" in out


@pytest.fixture(scope="module")
def plot_dir(tmp_path_factory):
    """Plots once (the slow part), for every case and controller."""
    out = tmp_path_factory.mktemp("plots")
    assert main(["eval", "--plot", str(out)]) == 0
    return out


def test_plot_writes_nonempty_pngs(plot_dir):
    names = sorted(p.name for p in plot_dir.iterdir())
    expected = {f"case{c}_{w}.png" for c in (1, 2) for w in ("attitude", "error", "torque", "rudder")}
    assert expected | {"case2_disturbance.png", "phases.png"} == set(names)
    for p in plot_dir.iterdir():
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_export_writes_loadable_npz_and_csv(tmp_path, capsys):
    out = tmp_path / "export"
    data = run_json(capsys, "--case", "1", "--export", str(out))
    assert sorted(p.name for p in out.iterdir()) == ["case1_mmfac.csv", "case1_mmfac.npz", "case1_pd-mfac.csv", "case1_pd-mfac.npz"]
    assert len(data["files"]["export"]) == 4
    traj = morphenv.simulate(case=1, controller="mmfac", seed=0)
    with np.load(out / "case1_mmfac.npz") as npz:
        assert set(traj.columns) <= set(npz.files)
        for name, column in traj.columns.items():
            np.testing.assert_array_equal(npz[name], column)
        assert float(npz["atae"]) == traj.indices["atae"]
        assert str(npz["termination"]) == "none"
    with open(out / "case1_mmfac.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(traj.columns)
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (len(traj), len(traj.columns))
    np.testing.assert_array_equal(table[:, rows[0].index("phi")], traj["phi"])


def test_python_dash_m_eval_json():
    proc = subprocess.run(
        [sys.executable, "-m", "morphenv", "eval", "--json", "--case", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)["results"]) == 2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["eval", "--case", "3"], "invalid choice: 3"),
        (["eval", "--controller", "lqr"], "invalid choice: 'lqr'"),
        (["eval", "--substeps", "0"], "substeps"),
        (["eval", "--substeps", "ten"], "invalid int value"),
        (["eval", "--bogus"], "unrecognized arguments"),
        ([], "usage"),
    ],
)
def test_bad_input_exits_nonzero_with_message(argv, message, capsys):
    assert main(argv) != 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in captured.err


def test_bad_input_subprocess_exit_code():
    proc = subprocess.run([sys.executable, "-m", "morphenv", "eval", "--case", "3"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr and proc.stdout == ""


def test_unwritable_output_dir_is_a_clean_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["eval", "--case", "1", "--controller", "mmfac", "--export", str(blocker)]) == 1
    assert "cannot write" in capsys.readouterr().err


def test_evaluate_paper_library_api():
    results = paper.evaluate_paper(cases=(2,), controllers=("mmfac",))
    assert isinstance(results, list) and len(results) == 1
    assert set(results.trajectories) == {(2, "mmfac")}
    traj = results.trajectories[(2, "mmfac")]
    assert results[0]["ours"] == traj.indices
    json.dumps(results)  # plain data
    with pytest.raises(morphenv.ParameterError, match="case"):
        paper.evaluate_paper(cases=(3,))
    with pytest.raises(morphenv.ParameterError, match="controller"):
        paper.evaluate_paper(controllers=("lqr",))
    with pytest.raises(morphenv.ParameterError, match="override"):
        paper.evaluate_paper(bogus=1)
    # a run shorter than the scenario has no end-of-phase error for the phases it never reached
    (short,) = paper.evaluate_paper(cases=1, controllers="mmfac", steps=1500)
    assert short["end_of_phase_error_deg"]["A"] is not None
    assert short["end_of_phase_error_deg"]["C"] is None and short["end_of_phase_error_deg"]["E"] is None


def test_phases_table():
    assert [p.name for p in paper.PHASES] == list("ABCDE")
    assert all(a.end == b.start for a, b in itertools.pairwise(paper.PHASES))
    assert paper.PHASES[0].start == 0 and paper.PHASES[-1].end == 36
    assert paper.phase("C").desired_deg == (15.0, 2.0, 2.0)


# --------------------------------------------------------------------------------------------
# morphenv score


def score_json(capsys, *args):
    capsys.readouterr()
    code = main(["score", "--json", *args])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out), captured.err


def test_score_is_a_subcommand_with_its_options(capsys):
    assert main(["--help"]) == 0
    assert "score" in capsys.readouterr().out
    assert main(["score", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--policy P", "--env ID", "--env-kwargs JSON", "--episodes N", "--seed S", "--device DEV", "--json"):
        assert option in out
    flat = " ".join(out.split())  # argparse wraps lines wherever the width falls
    assert "mmfac or pd-mfac" in flat and "a gains file (.json)" in flat and "register_loader" in flat


def test_score_text_report(capsys):
    assert main(["score", "--policy", "mmfac", "--episodes", "2"]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("morphenv score --policy mmfac: MMFAC through evaluate_gains")
    # --episodes N: the paper cases and test-v0's first N (held out), through the suite path
    assert "suite test-v0[:2] (2 scenarios)" in captured.out and "MMFAC *" in captured.out
    assert captured.err == ""


def test_eval_policy_is_a_deprecated_alias_of_score(capsys):
    data, err = score_json(capsys, "--policy", "pd-mfac", "--episodes", "1", "--seed", "2000000007")
    assert err == "" and data["command"] == "score" and [r["seed"] for r in data["suites"][1]["scores"]["policy"]["records"]] == [2000000007]
    assert main(["eval", "--policy", "pd-mfac", "--episodes", "1", "--seed", "2000000007", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == data  # the same run, the same document
    assert "deprecated" in captured.err and "morphenv score --policy pd-mfac" in captured.err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["score"], "the following arguments are required: --policy"),
        (["score", "--policy", "mmfac", "--case", "1"], "unrecognized arguments: --case"),
        (["score", "--policy", "mmfac", "--episodes", "-1"], "episodes = -1 is out of range: valid range is an integer in [0, inf]"),
        (["score", "--policy", "mmfac", "--seed", "x"], "invalid int value"),
        (["score", "--policy", "mmfac", "--env-kwargs", "[1]"], "--env-kwargs must be a JSON object"),
        (["eval", "--seed", "3"], "morphenv score --policy"),
    ],
)
def test_score_bad_input(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err


@pytest.fixture
def registry(monkeypatch):
    """A copy of the loader registry, so a test's registrations do not outlive it."""
    monkeypatch.setattr(policies, "REGISTRY", dict(policies.REGISTRY))
    return policies.REGISTRY


def test_a_registered_loader_makes_score_accept_its_policies(registry, tmp_path, capsys):
    spec = tmp_path / "my.gains"
    spec.write_text("{}")
    assert main(["score", "--policy", str(spec), "--episodes", "0"]) == 2  # before: the SB3 loader takes it
    assert "is not a stable-baselines3 model .zip" in capsys.readouterr().err
    calls = []

    def load(spec, *, env_id, device):
        calls.append((spec, env_id, device))
        return policies.LoadedPolicy(MmfacPolicy(), "morphenv/Torque-v2", "MMFAC from a file", source=spec, algo="gains")

    loader = policies.register_loader("gains-stand-in", lambda s: isinstance(s, str) and s.endswith(".gains"), load, description="a .gains file")
    assert registry["gains-stand-in"] is loader
    data, _ = score_json(capsys, "--policy", str(spec), "--episodes", "2", "--env", "Torque-v2", "--device", "meta")
    assert calls == [(str(spec), "morphenv/Torque-v2", "meta")]
    assert (data["policy"], data["source"], data["algo"]) == ("MMFAC from a file", str(spec), "gains")
    for s in data["suites"]:
        assert s["scores"]["policy"]["records"] == s["scores"]["mmfac"]["records"]
    assert main(["score", "--help"]) == 0
    assert "a .gains file" in capsys.readouterr().out
    # the built-in loaders still answer for theirs
    assert policies.load_policy("MMFAC").label == "MMFAC"


def test_register_loader_refuses_bad_loaders(registry):
    with pytest.raises(morphenv.ParameterError, match="already registered"):
        policies.register_loader("sb3", lambda s: False, lambda s, **kw: None)
    with pytest.raises(morphenv.ParameterError, match="callable"):
        policies.register_loader("x", "not callable", lambda s, **kw: None)
    with pytest.raises(morphenv.ParameterError, match="non-empty string"):
        policies.register_loader("", lambda s: False, lambda s, **kw: None)
    policies.register_loader("bad", lambda s: s == "bad", lambda s, **kw: "not a policy")
    with pytest.raises(TypeError, match="'bad' returned str"):
        policies.load_policy("bad")
    policies.register_loader("bad", lambda s: s == "bad", lambda s, **kw: policies.load_policy("mmfac"), replace=True)
    assert policies.load_policy("bad").label == "MMFAC"
    with pytest.raises(morphenv.ParameterError, match="cannot load policy 42"):
        policies.load_policy(42)


def test_one_number_formatter():
    assert fmt(0.5, ".2f") == "0.50" and fmt(3, "d") == "3"
    assert fmt(None, ".2f") == fmt(math.nan, ".2f") == fmt(math.inf, ".2f") == fmt(-math.inf, ".2f") == "n/a"
    assert fmt(math.inf, ".2f", infinite="diverged") == "diverged" and fmt(math.nan, ".2f", infinite="diverged") == "n/a"


def test_evaluate_module_reexports_the_names_from_their_homes():
    from morphenv import evaluate, report, rollout, statistics

    homes = (policies, rollout, statistics, report, morphenv.envs)
    for name in evaluate.__all__:
        assert any(getattr(home, name, None) is getattr(evaluate, name) for home in homes), name


@pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 is not installed")
def test_sb3_adapter_does_not_import_the_scoring_code():
    code = (
        "import sys, morphenv.sb3; "
        "print([m for m in ('morphenv.evaluate', 'morphenv.policies', 'morphenv.rollout', 'morphenv.statistics', 'morphenv.report') if m in sys.modules])"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


# --------------------------------------------------------------------------------------------
# morphenv score --suite (morphenv.scoring, morphenv.confidence)

FAST_STATS = {"n_resamples": 2000}


@pytest.fixture(scope="module")
def test_head():
    from morphenv import suites

    return suites.get("test-v0").head(20)


def test_mmfac_beats_pd_mfac_on_test_v0_with_confidence(test_head):
    pytest.importorskip("scipy")
    from morphenv.scoring import score_suites

    result = score_suites("mmfac", test_head, baselines=("mmfac", "pd-mfac"), **FAST_STATS)
    assert result["flown"] == "evaluate_gains" and result["compared"] == ["pd-mfac"]  # not compared with itself
    (s,) = result["suites"]
    assert s["episodes"] == 20 and s["ci"] and s["holm_comparisons"] == 2
    assert s["scores"]["policy"]["records"] == s["scores"]["mmfac"]["records"]
    c = s["comparisons"]["pd-mfac"]
    atae = c["atae"]["difference"]
    assert atae["high"] < 0.0 and atae["holm_rejects"] and c["atae"]["relative"]["high"] < 0.0
    assert "ATAE" in c["verdict"]["better_on"]
    assert c["verdict"]["line"].startswith(("beats PD-MFAC on ASE and ATAE (Holm, 2 comparisons at 5 %)", "does not beat PD-MFAC"))
    for k in ("ase", "atae", "tec"):
        m = s["scores"]["mmfac"][k]
        assert m["low"] <= m["mean"] <= m["high"] and m["n"] == 20 - s["scores"]["mmfac"]["failures"]["failures"]


def test_score_suite_cli_text_and_json(capsys):
    pytest.importorskip("scipy")
    assert main(["score", "--policy", "mmfac", "--suite", "test-v0"]) == 0
    out = capsys.readouterr().out
    assert "suite test-v0 (300 scenarios): means [95 % CI, bootstrap]" in out
    assert "verdict: beats PD-MFAC on ASE and ATAE (Holm, 2 comparisons at 5 %)" in out
    assert "CP upper = Clopper-Pearson" in out and "'beats B'" in out
    data, err = score_json(capsys, "--policy", "pd-mfac", "--suite", "paper", "--baselines", "mmfac")
    assert err == "" and data["controllers"] == ["mmfac", "policy"] and data["compared"] == ["mmfac"]
    (s,) = data["suites"]
    assert s["name"] == "paper" and s["episodes"] == 2 and not s["ci"]
    assert s["scores"]["policy"]["ase"]["low"] is None  # no interval from 2 episodes: null, not NaN
    line = s["comparisons"]["mmfac"]["verdict"]["line"]
    assert line.startswith("n=2, no CI, no verdict against MMFAC: ASE lower in 0/2, ATAE lower in 0/2")
    assert main(["score", "--policy", "mmfac", "--suite", "paper"]) == 0
    assert "suite paper (2 scenarios): n=2, no CI" in capsys.readouterr().out


def test_score_a_gains_file_on_a_suite(tmp_path, test_head):
    pytest.importorskip("scipy")
    from morphenv.scoring import score_suites

    path = tmp_path / "tuned.json"
    path.write_text(json.dumps({"controller": "mmfac", "gains": {"mmfac": {"roll": {"rho2": 0.3}}}}))
    result = score_suites(str(path), [test_head.head(12)], **FAST_STATS)
    assert result["flown"] == "evaluate_gains" and result["compared"] == ["mmfac", "pd-mfac"]
    (s,) = result["suites"]
    assert s["holm_comparisons"] == 4 and set(s["comparisons"]) == {"mmfac", "pd-mfac"}
    assert s["scores"]["policy"]["records"] != s["scores"]["mmfac"]["records"]


class _Wrapped:
    """MMFAC behind an object no loader claims: it flies its env (the SB3 path), not evaluate_gains."""

    env_id = "morphenv/Torque-v2"
    label = "wrapped MMFAC"

    def __init__(self):
        self.inner = MmfacPolicy()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.inner.predict(obs, state, episode_start, deterministic)


def test_a_policy_flying_its_env_meets_the_suite_scenarios(test_head):
    pytest.importorskip("scipy")
    from morphenv import suites
    from morphenv.scoring import score_suites

    result = score_suites(_Wrapped(), ["paper", test_head.head(10)], baselines=("mmfac",), **FAST_STATS)
    assert result["flown"] == "env"
    for s in result["suites"]:
        for mine, exact in zip(s["scores"]["policy"]["records"], s["scores"]["mmfac"]["records"], strict=True):
            assert (mine["label"], mine["seed"], mine["diverged"]) == (exact["label"], exact["seed"], exact["diverged"])
            for k in ("ase", "atae", "tec"):  # the observation's float32 rounding (morphenv.baselines)
                assert mine[k] == pytest.approx(exact[k], rel=1e-4)
        assert "note" not in s
    # with sensor noise and delay the env draws its own noise: the result says the pairs do not share it
    noisy = score_suites(_Wrapped(), [suites.get("test-noise-v0").head(10)], baselines=("mmfac",), **FAST_STATS)
    assert "noise realisation" in noisy["suites"][0]["note"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["score", "--policy", "mmfac", "--suite", "no-such-suite"], "suite"),
        (["score", "--policy", "mmfac", "--suite", "paper", "--episodes", "3"], "--suite and --episodes/--seed"),
        (["score", "--policy", "mmfac", "--baselines", "mmfac,lqr"], "unknown baseline 'lqr'"),
        (["score", "--policy", "mmfac", "--suite", "paper", "--env-kwargs", '{"sensor_noise": 0.01}'], "env_kwargs"),
    ],
)
def test_score_suite_bad_input(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err


def test_unknown_suite_is_a_parameter_error_naming_suite():
    from morphenv.scoring import score_suites

    with pytest.raises(morphenv.ParameterError, match="no-such-suite") as info:
        score_suites("mmfac", ["paper", "no-such-suite"])
    assert info.value.name == "suite"
    with pytest.raises(morphenv.ParameterError, match="baseline") as info:
        score_suites("mmfac", "paper", baselines=("pid",))
    assert info.value.name == "baselines"


def test_importing_the_scoring_code_does_not_import_scipy():
    code = "import sys, morphenv, morphenv.cli, morphenv.scoring, morphenv.confidence; print('scipy' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_diverged_episodes_leave_the_means_and_pairs_and_count_as_failures():
    pytest.importorskip("scipy")
    from types import SimpleNamespace

    from morphenv.scoring import _score_suite

    class Suite(SimpleNamespace):
        def __len__(self):
            return len(self.refs)

    n = 15
    refs = [SimpleNamespace(kind="random", seed=i, case=None, label=f"random {i}") for i in range(n)]
    suite = Suite(name="synthetic", split="test", description="", options={}, refs=refs)
    rng = np.random.default_rng(0)
    base = {k: rng.uniform(1.0, 2.0, n) for k in ("ase", "atae", "tec")}
    pol = {k: v * 0.8 for k, v in base.items()}
    pol["failed"], base["failed"] = np.zeros(n, bool), np.zeros(n, bool)
    pol["failed"][0] = True
    base["failed"][[1, 2]] = True
    pol["atae"][0] = base["atae"][1] = 1e9  # a diverged episode's indices must not reach any mean
    for run in (pol, base):
        run["termination"] = np.where(run["failed"], "attitude", "none").astype(object)
    settings = {"confidence": 0.95, "alpha": 0.05, "tec_margin": 0.05, "n_resamples": 1000, "seed": 0}
    s = _score_suite(suite, {"mmfac": base, "policy": pol}, ["mmfac"], {"mmfac": "MMFAC", "policy": "P"}, settings)
    assert s["scores"]["policy"]["failures"]["failures"] == 1 and s["scores"]["mmfac"]["failures"]["failures"] == 2
    assert s["scores"]["policy"]["atae"]["n"] == 14 and s["scores"]["policy"]["atae"]["mean"] == pytest.approx(pol["atae"][1:].mean())
    assert s["scores"]["mmfac"]["atae"]["high"] < 1e3
    c = s["comparisons"]["mmfac"]
    assert (c["pairs"], c["dropped"]) == (12, 3)
    assert c["atae"]["relative"]["change"] == pytest.approx(-0.2)
    assert c["verdict"]["beats"] and c["verdict"]["failures_ok"] and "failures 1 vs 2" in c["verdict"]["line"]


def test_score_without_scipy_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "scipy", None)  # `import scipy` raises ImportError
    assert main(["score", "--policy", "mmfac", "--suite", "paper"]) == 1
    err = capsys.readouterr().err
    assert "need scipy: pip install 'morphenv[tune]'" in err
