"""morphenv.tuning.headroom and ``morphenv headroom``: per-scenario tuned gains against fixed gains,
on tiny budgets and 300-step episodes (seconds per test): determinism, resume, Ctrl-C, the
constraint's nominal reference under a delay, bad input, ``--json``."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("cmaes")

from morphenv import suites  # noqa: E402
from morphenv.errors import ParameterError  # noqa: E402
from morphenv.evaluation import evaluate_gains  # noqa: E402
from morphenv.tuning.headroom import headroom  # noqa: E402
from morphenv.tuning.objective import Score, rank_key  # noqa: E402

SHORT = {"steps": 300}
G = "tuned-mmfac-v0"


def small(out, **kw):
    args = dict(controller="mmfac", gains=G, suite="test-v0", out=out, scenarios=2, budget=8, population=4, seed=5, overrides=SHORT, progress=False)
    args.update(kw)
    return headroom(**args)


def ranked(s):
    """rank_key of a result's score dict."""
    return rank_key(Score({}, s["objective"], s["violation"], s["failed"], 1, s["penalised"], 0.0))


def flown(result):
    """The per-scenario results without their wall clocks."""
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in result["per_scenario"]]


class Counting:
    """evaluate_gains, counting the scenarios it is asked to fly; raises KeyboardInterrupt on
    the first call for scenario index ``stop_at`` (a Ctrl-C there)."""

    def __init__(self, stop_at=None):
        self.suites, self.stop_at = [], stop_at

    def __call__(self, controller, gain_sets, suite, **kw):
        self.suites.append(suite.name)
        if self.stop_at is not None and suite.name.endswith(f"[{self.stop_at}]"):
            raise KeyboardInterrupt
        return evaluate_gains(controller, gain_sets, suite, **kw)


def test_same_seed_same_result_and_the_best_is_never_ranked_below_g(tmp_path):
    a = small(tmp_path / "a")
    b = small(tmp_path / "b")
    assert flown(a) == flown(b)
    assert a["summary"]["scenarios"] == 2 and a["caveat"].startswith("a lower bound")
    for r in a["per_scenario"]:
        assert r["episodes"] == 8
        g, best = r["fixed"], r["best"]
        assert ranked(best) <= ranked(g)
        if g["feasible"]:  # nominal: G meets a limit relative to itself
            assert r["ratio"]["atae"] <= 1.0
    e = a["summary"]["ratio"]["atae"]
    assert e["n"] == 2 and e["mean"] == pytest.approx(np.mean([r["ratio"]["atae"] for r in a["per_scenario"]]))
    assert a["constraint_reference"]["nominal_twin"] is False
    assert json.loads((tmp_path / "a" / "headroom.json").read_text())["summary"] == json.loads(json.dumps(a["summary"]))


def test_a_rerun_skips_finished_scenarios_and_ctrl_c_keeps_them(tmp_path):
    whole = small(tmp_path / "whole", scenarios=3)
    stop = Counting(stop_at=1)
    with pytest.raises(KeyboardInterrupt):
        small(tmp_path / "cut", scenarios=3, evaluate=stop)
    assert (tmp_path / "cut" / "scenario-00000.json").exists()
    assert not (tmp_path / "cut" / "scenario-00001.json").exists() and not (tmp_path / "cut" / "headroom.json").exists()
    again = Counting()
    resumed = small(tmp_path / "cut", scenarios=3, evaluate=again)
    assert not any(name.endswith("[0]") for name in again.suites)  # the finished scenario is not flown again
    assert flown(resumed) == flown(whole)
    third = Counting()
    small(tmp_path / "cut", scenarios=3, evaluate=third)
    assert third.suites == []
    with pytest.raises(ParameterError, match="budget = 8") as e:
        small(tmp_path / "cut", scenarios=3, budget=12)
    assert e.value.name == "out"


def test_a_delay_is_constrained_against_the_nominal_twin(tmp_path):
    delayed = suites.Suite("test-delay", "test", "test-v0 with a 10-step input delay", seeds=suites.get("test-v0").seeds[:2], options={"input_delay_steps": 10})
    r = small(tmp_path, suite=delayed)
    ref = r["constraint_reference"]
    assert ref["nominal_twin"] and ref["dropped_options"] == ["input_delay_steps"] and "input_delay_steps" in ref["text"]
    nominal = evaluate_gains("mmfac", [G], delayed.nominal(), **SHORT)
    for i, s in enumerate(r["per_scenario"]):
        assert s["limits"]["tec<=1.05x"] == pytest.approx(1.05 * nominal.tec[0, i], rel=1e-12)
    # the same limit through overrides instead of the suite's options
    o = small(tmp_path / "o", overrides={**SHORT, "input_delay_steps": 10})
    assert [s["limits"] for s in o["per_scenario"]] == [s["limits"] for s in r["per_scenario"]]
    paper = small(tmp_path / "p", suite=delayed, reference="paper")
    twin = evaluate_gains("mmfac", [None], delayed.nominal(), **SHORT)
    assert paper["per_scenario"][0]["limits"]["tec<=1.05x"] == pytest.approx(1.05 * twin.tec[0, 0], rel=1e-12)
    # "flown": G's own TEC on the delayed scenario itself, so G is feasible on every scenario
    as_flown = small(tmp_path / "f", suite=delayed, reference="flown")
    delayed_g = evaluate_gains("mmfac", [G], delayed, **SHORT)
    assert not as_flown["constraint_reference"]["nominal_twin"] and "as flown" in as_flown["constraint_reference"]["text"]
    for i, s in enumerate(as_flown["per_scenario"]):
        assert s["limits"]["tec<=1.05x"] == pytest.approx(1.05 * delayed_g.tec[0, i], rel=1e-12)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"controller": "pid"}, "controller"),
        ({"gains": "no-such-gains"}, "gains"),
        ({"suite": "no-such-suite"}, "suite"),
        ({"scenarios": 0}, "scenarios"),
        ({"budget": 3}, "budget"),
        ({"population": 1}, "population"),
        ({"sigma": 0.0}, "sigma"),
        ({"seed": -1}, "seed"),
        ({"objective": "speed"}, "objective"),
        ({"reference": "median"}, "reference"),
        ({"overrides": {"fault_time": 5.0}}, "overrides"),
        ({"overrides": {"fault_gains": {}}}, "overrides"),
        ({"out": None}, "out"),
    ],
)
def test_bad_input_is_refused_naming_it(tmp_path, kw, name):
    with pytest.raises(ParameterError, match=name) as e:
        small(kw.pop("out", tmp_path / "x"), **kw)
    assert e.value.name == name
    assert not (tmp_path / "x" / "headroom.json").exists()


def test_cli_headroom_json_and_refusals(tmp_path, capsys):
    from morphenv.cli import main

    common = ["headroom", "--gains", G, "--scenarios", "1", "--budget", "4", "--population", "4", "--overrides", json.dumps(SHORT), "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "j"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["suite"] == "test-v0" and len(out["per_scenario"]) == 1 and "atae" in out["summary"]["ratio"]
    assert main([*common, "--out", str(tmp_path / "j")]) == 0  # resumed: nothing left to fly
    text = capsys.readouterr().out
    assert "mean ratio best/G" in text and "lower bound" in text
    assert main([*common, "--budget", "2", "--out", str(tmp_path / "b")]) == 2
    assert "budget" in capsys.readouterr().err
    assert main([*common, "--suite", "nope", "--out", str(tmp_path / "s")]) == 2
    assert "suite" in capsys.readouterr().err
    assert main([*common, "--overrides", "[1]", "--out", str(tmp_path / "s")]) == 2
    assert "--overrides" in capsys.readouterr().err
    assert main([*common, "--controller", "pd-mfac", "--out", str(tmp_path / "s")]) == 2  # G is MMFAC's
    err = capsys.readouterr().err
    assert "controller 'mmfac'" in err and "gains: gains" not in err


DISPERSED = "test-dispersed-v0"


def _faulted():
    """Which of the dispersed suite's first scenarios draw a fault, and the first onset of each."""
    from morphenv import _core

    suite = suites.get(DISPERSED)
    out = []
    for ref in suite.refs[:3]:
        c = _core.scenario_conditions(ref.core(), {"dispersion": "default-v0"})
        onsets = [c[k]["onset"] for k in ("effectiveness_fault", "disturbance_fault") if c.get(k)]
        out.append(min(onsets) if onsets else None)
    return out


class CountingRuns:
    """evaluate_runs, recording the scenario seeds it flies; raises KeyboardInterrupt on the first
    call holding seed ``stop_at``."""

    def __init__(self, stop_at=None):
        self.seeds, self.stop_at = set(), stop_at

    def __call__(self, controller, runs, **kw):
        from morphenv.evaluation import evaluate_runs

        seeds = {ref.seed for ref, _ in runs}
        self.seeds |= seeds
        if self.stop_at in seeds:
            raise KeyboardInterrupt
        return evaluate_runs(controller, runs, **kw)


def test_a_fault_scenario_tunes_two_pieces_switching_at_its_onset(tmp_path):
    from morphenv import simulate
    from morphenv.tuning.headroom import _merge, format_headroom
    from morphenv.tuning.space import space_for

    onsets = _faulted()
    assert onsets[0] is not None and onsets[1] is None  # the premise: a fault, then none
    a = small(tmp_path / "a", suite=DISPERSED, overrides={})
    b = small(tmp_path / "b", suite=DISPERSED, overrides={})
    assert flown(a) == flown(b)
    fault, plain = a["per_scenario"]
    assert fault["two_piece"]["onset"] == onsets[0] and "effectiveness_fault" in fault["two_piece"]["faults"]
    assert plain["two_piece"] is None and "fault_params" not in plain["best"]
    assert a["summary"]["two_piece"] == 1 and f"two-piece, onset {onsets[0]:.1f} s" in format_headroom(a)
    assert a["faults"].startswith("two-piece") and "faults" not in small(tmp_path / "n", scenarios=1)  # a nominal run's settings are as before
    suite = suites.get(DISPERSED)
    for i, r in enumerate(a["per_scenario"]):
        assert r["episodes"] == 8 and ranked(r["best"]) <= ranked(r["fixed"])
        # G flies the same bits through either path
        assert r["fixed"]["atae"] == evaluate_gains("mmfac", [G], suite.one(i)).atae[0, 0]
    # the best pair, flown by simulate with fault_gains, is what the search scored
    g = a["gains_table"]
    space = space_for("mmfac")
    best = fault["best"]
    assert not fault["best_is_fixed"] and set(best["fault_params"]) == set(best["params"])
    pieces = {"gains": _merge(g, space.table(best["params"])), "fault_gains": _merge(g, space.table(best["fault_params"]))}
    traj = simulate(**suite[0].simulate_kwargs(), controller="mmfac", dispersion="default-v0", **pieces)
    assert traj.indices["atae"] == best["atae"]


def test_a_dispersed_run_resumes_across_one_and_two_piece_scenarios(tmp_path):
    onsets = _faulted()
    assert onsets[2] is not None
    suite = suites.get(DISPERSED)
    whole = small(tmp_path / "whole", suite=DISPERSED, scenarios=3, overrides={})
    stop = CountingRuns(stop_at=suite[2].seed)
    with pytest.raises(KeyboardInterrupt):
        small(tmp_path / "cut", suite=DISPERSED, scenarios=3, overrides={}, evaluate_runs=stop)
    assert (tmp_path / "cut" / "scenario-00001.json").exists() and not (tmp_path / "cut" / "scenario-00002.json").exists()
    runs, gains = CountingRuns(), Counting()
    resumed = small(tmp_path / "cut", suite=DISPERSED, scenarios=3, overrides={}, evaluate_runs=runs, evaluate=gains)
    assert runs.seeds == {suite[2].seed} and gains.suites == []  # only the unfinished scenario flies
    assert flown(resumed) == flown(whole)
