"""``morphenv benchmark``: trains K seeds of one algorithm on one env, scores each on a held-out
suite with ``morphenv score``'s code, and aggregates across seeds as the RL literature now expects.

>>> from morphenv.benchmark import benchmark
>>> result = benchmark("morphenv/GainTuning-v2", "ppo", seeds=5, timesteps=200_000, out="runs/bench")  # doctest: +SKIP

**Seeds.** Seed ``k`` (0 ... K-1) trains in ``out/seed-k`` with ``morphenv train --seed k * n_envs``:
train resets sub-env ``i`` with ``seed + i`` and each sub-env's later episodes follow from that
reset seed, so seeds ``k`` and ``k + 1`` would otherwise share ``n_envs - 1`` sub-envs' scenario
streams. One seed trains at a time; each is resumable (a finished seed is skipped, a cut-off one
resumed from its last checkpoint by :func:`morphenv.train.train` with ``resume=True``).

**Score of a seed.** :func:`morphenv.scoring.score_suites` on the suite (default ``test-v0``)
beside MMFAC (the paper's gains), MMFAC with the tuned gains (preset ``tuned-mmfac-v0``) and
PD-MFAC, all on the same scenarios. A seed's score against baseline B, per index (ASE, ATAE,
TEC), is the ratio of the policy's suite mean to B's, over the scenarios where neither diverged
(``score``'s ``relative.change + 1``); against MMFAC it is the headline score. A seed that diverged
on every scenario has an infinite ratio (``null`` in the JSON). The failure counts (diverged
episodes) are kept beside it.

**Aggregation over seeds** (one task, so rliable's stratified bootstrap is a plain bootstrap over
seeds): the interquartile mean (IQM, ``scipy.stats.trim_mean(x, 0.25)``) of each ratio with a
percentile bootstrap 95 % CI, resampling seeds with replacement, as rliable's
``get_interval_estimates`` does with its default ``method="percentile"``
(:func:`morphenv.confidence.iqm_ci`: ``scipy.stats.bootstrap`` by the ``"across-seeds"`` preset,
no rliable or arch needed). The probability of improvement over B is rliable's
``probability_of_improvement`` with B's single deterministic run: the fraction of seeds whose
ratio is below 1 (a tie counts half), with the same bootstrap CI.

**The floor.** ``algo="constant"`` runs, per seed, a CMA-ES over one constant action in the same
env with the same reward (:func:`morphenv.constant_action.search`, seeded ``k``) and scores it
exactly like a trained policy.

**Verdict per baseline B** (given from :data:`MIN_VERDICT_SEEDS` seeds on): "beats B" when the CIs of the IQM ratios of ASE and ATAE against B
both lie entirely below 1, the IQM of the TEC ratio is at most 1 + :data:`TEC_MARGIN`, and the
policy's failures per seed (mean over seeds) are no more than B's.

Writes into ``out``: ``seed-k/`` (what ``morphenv train`` writes, plus ``score.json``, the seed's
``score_suites`` result), ``results.json`` (below), ``curves.csv`` and ``curves.png``: the
periodic validation evaluations of every seed (``evaluations.jsonl``: ASE, ATAE, TEC on the
validation episodes over training steps), their IQM across seeds with the bootstrap CI band, and
the baselines on the same validation episodes.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shlex
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphenv._checks import check_float, check_int
from morphenv._files import write_atomic
from morphenv.confidence import ACROSS_SEEDS, TEC_MARGIN, iqm, iqm_ci, probability_of_improvement  # the last three re-exported: their first home
from morphenv.errors import ParameterError

__all__ = [
    "BASELINES",
    "INDICES",
    "MIN_VERDICT_SEEDS",
    "N_RESAMPLES",
    "TEC_MARGIN",
    "benchmark",
    "format_benchmark",
    "iqm",
    "iqm_ci",
    "probability_of_improvement",
    "seed_score",
]

#: The baselines every seed is scored beside; the first is the reference of the headline ratio.
BASELINES = ("mmfac", "tuned-mmfac-v0", "pd-mfac")
#: The indices, all lower-is-better.
INDICES = ("ase", "atae", "tec")
#: Bootstrap resamples of the across-seed CIs (the ``"across-seeds"`` preset's, rliable's 50 000; seeds are few, so this is cheap).
N_RESAMPLES = ACROSS_SEEDS.n_resamples
#: Fewest seeds a verdict is given on (the issue's acceptance: 5); fewer get the numbers only.
MIN_VERDICT_SEEDS = 5
#: ``--algo constant``: the best constant action (:mod:`morphenv.constant_action`), one CMA-ES
#: search per seed, scored the same way: the floor a learned policy must reach.
CONSTANT = "constant"
CONSTANT_FILE = "constant_action.json"
#: Resamples of the per-seed ``score_suites`` CIs, which the aggregate does not use.
SCORE_RESAMPLES = 1_000


# --------------------------------------------------------------------------------------------
# one seed


def _resolve_suite(suite: Any, scenarios: int | None) -> Any:
    from morphenv import suites as suites_module

    s = suites_module.get(suite)
    return s if scenarios is None else s.head(scenarios)


def seed_score(result: Mapping[str, Any]) -> dict[str, Any]:
    """A seed's ratios to each baseline and the failure counts, from its ``score_suites`` result
    (``morphenv rl-study`` scores a trial with it too: one scoring rule)."""
    (suite,) = result["suites"]
    ratios: dict[str, dict[str, float]] = {}
    for b in BASELINES:
        ratios[b] = {}
        for k in INDICES:
            change = suite["comparisons"][b][k]["relative"]["change"]
            ratios[b][k] = math.inf if change is None else 1.0 + float(change)  # no pair: the policy diverged on every scenario
    scores = suite["scores"]
    return {
        "ratios": ratios,
        "means": {k: scores["policy"][k]["mean"] for k in INDICES},
        "failures": int(scores["policy"]["failures"]["failures"]),
        "episodes": int(suite["episodes"]),
    }


def _baseline_scores(result: Mapping[str, Any]) -> dict[str, Any]:
    """Each baseline's suite means, failures and ratio to MMFAC (the same for every seed)."""
    (suite,) = result["suites"]
    scores = suite["scores"]
    ref = {k: scores[BASELINES[0]][k]["mean"] for k in INDICES}
    out = {}
    for b in BASELINES:
        means = {k: scores[b][k]["mean"] for k in INDICES}
        out[b] = {
            "label": result["labels"][b],
            "means": means,
            "failures": int(scores[b]["failures"]["failures"]),
            "ratio_to_mmfac": {k: (means[k] / ref[k] if means[k] is not None and ref[k] else None) for k in INDICES},
        }
    return out


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


# --------------------------------------------------------------------------------------------
# the best constant action, as an algorithm


def _constant_seed(env_id: str, *, seed: int, out: Path, env_kwargs: Mapping[str, Any] | None = None, **_: Any) -> dict[str, Any]:
    """Seed ``seed``'s "training" for ``--algo constant``: :func:`morphenv.constant_action.search`
    (its default budget) into ``out/constant_action.json``, with a ``config.json`` as train's;
    a finished one is kept."""
    from morphenv.constant_action import search

    out.mkdir(parents=True, exist_ok=True)
    done = _read_json(out / "config.json")
    if done is not None and done.get("status") == "finished" and (out / CONSTANT_FILE).is_file():
        return done
    t0 = time.time()
    found = search(env_id, env_kwargs, seed=int(seed), out=out / CONSTANT_FILE)
    settings = found["search"]
    episodes = settings["generations"] * settings["population"] * settings["scenarios"]
    config = {
        "algo": CONSTANT,
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs or {}),
        "seed": int(seed),
        "search": settings,
        "status": "finished",
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "wall_s": round(time.time() - t0, 3),
        "num_timesteps": episodes,  # episodes flown, not env steps
        "steps_per_s": None,
    }
    write_atomic(out / "config.json", json.dumps(config, indent=2) + "\n")
    return config


# --------------------------------------------------------------------------------------------
# learning curves


def _evaluations(seed_dir: Path) -> list[dict[str, Any]]:
    path = seed_dir / "evaluations.jsonl"
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def learning_curves(seed_dirs: Sequence[Path], confidence: float, n_resamples: int, seed: int) -> list[dict[str, Any]]:
    """Per evaluation step (the steps every seed's ``evaluations.jsonl`` logged; a seed missing a
    step is left out of it): the validation ASE, ATAE and TEC of each seed, their IQM and CI."""
    by_step: dict[int, dict[int, dict[str, Any]]] = {}
    for k, d in enumerate(seed_dirs):
        for entry in _evaluations(d):
            if "random" in entry:
                by_step.setdefault(int(entry["timesteps"]), {})[k] = entry["random"]
    rows = []
    for step in sorted(by_step):
        seeds = by_step[step]
        row: dict[str, Any] = {"timesteps": step, "seeds": sorted(seeds)}
        for key in INDICES:
            values = np.array([math.nan if seeds[k][key] is None else seeds[k][key] for k in sorted(seeds)], dtype=np.float64)
            values = values[np.isfinite(values)]  # a seed whose validation episodes all diverged has no mean
            row[key] = {**iqm_ci(values, confidence, n_resamples, seed), "values": values.tolist()}
        rows.append(row)
    return rows


def _validation_suite(episodes: int, legacy: bool) -> Any:
    """The validation episodes of a run's learning curves: ``morphenv train``'s, or for results
    recorded before they moved onto ``val-v0`` (``legacy``: they name no validation suite), the
    seeds they were flown on then (:data:`morphenv.rollout.VALIDATION_SEED` + i)."""
    from morphenv.rollout import VALIDATION_SEED
    from morphenv.suites import Suite
    from morphenv.train import validation_suite

    if legacy:
        seeds = range(VALIDATION_SEED, VALIDATION_SEED + episodes)
        return Suite("validation-legacy", "train", "morphenv train's validation episodes before they moved onto val-v0", seeds=seeds)
    return validation_suite(episodes)


def _validation_baselines(env_id: str, env_kwargs: Mapping[str, Any], episodes: int, *, legacy: bool = False) -> dict[str, dict[str, float]] | None:
    """The baselines' mean ASE, ATAE and TEC on the validation episodes ``morphenv train``
    evaluates on (None when the training env changes them, e.g. with sensor noise); ``legacy``:
    on those of results recorded before they moved onto ``val-v0``."""
    from morphenv.evaluation import evaluate_gains
    from morphenv.policies import resolve_baseline
    from morphenv.rollout import eval_kwargs

    if episodes <= 0 or eval_kwargs(env_id, env_kwargs).keys() & {"sensor_noise", "delay_steps", "actuator"}:
        return None
    suite = _validation_suite(episodes, legacy)
    out = {}
    for b in BASELINES:
        baseline = resolve_baseline(b)
        res = evaluate_gains(baseline.controller, [baseline.gains], suite)
        ok = ~np.asarray(res.failed)[0].astype(bool)
        out[b] = {k: float(np.asarray(getattr(res, k))[0][ok].mean()) if ok.any() else None for k in INDICES}
    return out


def _cell(value: float | None) -> str:
    return "" if value is None or math.isnan(value) else repr(float(value))


def _num(value: float | None, spec: str = ".3f") -> str:
    return "n/a" if value is None else format(value, spec)


def _curves_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    parts = ("iqm", "low", "high")
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["timesteps", "n_seeds", *(f"{k}_{part}" for k in INDICES for part in parts)])
    for r in rows:
        writer.writerow([r["timesteps"], len(r["seeds"]), *(_cell(r[k][part]) for k in INDICES for part in parts)])
    return buffer.getvalue()


def _curves_png(rows: Sequence[Mapping[str, Any]], baselines: Mapping[str, Any] | None, labels: Mapping[str, str], title: str) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    steps = np.array([r["timesteps"] for r in rows], dtype=np.float64)
    names = {"ase": "ASE (rad^2)", "atae": "ATAE (rad)", "tec": "TEC (rad)"}
    for ax, k in zip(axes, ("atae", "ase", "tec"), strict=True):
        if rows:
            mid = np.array([np.nan if r[k]["iqm"] is None else r[k]["iqm"] for r in rows])
            low = np.array([np.nan if r[k]["low"] is None else r[k]["low"] for r in rows])
            high = np.array([np.nan if r[k]["high"] is None else r[k]["high"] for r in rows])
            ax.plot(steps, mid, marker="o", ms=3, label="policy (IQM over seeds)")
            ax.fill_between(steps, low, high, alpha=0.25, label="95 % bootstrap CI")
        for b, style in zip(BASELINES, ("--", ":", "-."), strict=True):
            value = (baselines or {}).get(b, {}).get(k)
            if value is not None:
                ax.axhline(value, color="k", ls=style, lw=1, label=labels.get(b, b))
        ax.set_xlabel("training env steps")
        ax.set_ylabel(f"validation {names[k]}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


# --------------------------------------------------------------------------------------------
# the benchmark


def _verdict(b: str, label: str, aggregate: Mapping[str, Any], policy_failures: float, base_failures: int, tec_margin: float) -> dict[str, Any]:
    vs = aggregate[b]
    below = {k: vs[k]["high"] is not None and vs[k]["high"] < 1.0 for k in ("ase", "atae")}
    tec = vs["tec"]["iqm"]
    tec_ok = tec is not None and math.isfinite(tec) and tec <= 1.0 + tec_margin
    failures_ok = policy_failures <= base_failures
    seeds = vs["atae"]["n"]
    beats = (all(below.values()) and tec_ok and failures_ok) if seeds >= MIN_VERDICT_SEEDS else None

    def ci(k: str) -> str:
        v = vs[k]
        if v["low"] is None:
            return f"{_num(v['iqm'])} (no CI)"
        return f"{_num(v['iqm'])} [{_num(v['low'])}, {_num(v['high'])}]"

    poi = vs["atae"]["improvement"]["p"]  # (ratios of infinity, a seed diverged everywhere, count as no improvement)
    said = {True: "BEATS", False: "does not beat", None: f"no verdict ({seeds} seeds, a verdict needs {MIN_VERDICT_SEEDS}) against"}[beats]
    line = (
        f"{said} {label}: IQM ratio ATAE {ci('atae')}, ASE {ci('ase')}, TEC {ci('tec')} "
        f"(needs the ATAE and ASE CIs below 1, TEC <= {1 + tec_margin:g}); P(ATAE better) {poi:.2f}; "
        f"failures per seed {policy_failures:g} vs {base_failures}"
    )
    return {"beats": beats, "ase_ci_below_1": below["ase"], "atae_ci_below_1": below["atae"], "tec_ok": tec_ok, "failures_ok": failures_ok, "line": line}


def _aggregate(
    seed_rows: Sequence[Mapping[str, Any]], baselines: Mapping[str, Any], confidence: float, n_resamples: int, stats_seed: int, tec_margin: float
) -> tuple[dict[str, Any], float, dict[str, Any]]:
    """The across-seed statistics of the seeds' ratios: per baseline and index the IQM with its
    CI and the probability of improvement; the mean failures per seed; a verdict per baseline."""
    aggregate: dict[str, Any] = {}
    for b in BASELINES:
        aggregate[b] = {}
        for k in INDICES:
            ratios = [row["ratios"][b][k] for row in seed_rows]
            aggregate[b][k] = {
                **iqm_ci(ratios, confidence, n_resamples, stats_seed),
                "improvement": probability_of_improvement(ratios, confidence, n_resamples, stats_seed),
            }
    mean_failures = float(np.mean([row["failures"] for row in seed_rows]))
    verdicts = {b: _verdict(b, baselines[b]["label"], aggregate, mean_failures, baselines[b]["failures"], tec_margin) for b in BASELINES}
    return aggregate, mean_failures, verdicts


def rescore_baselines(results: Mapping[str, Any], *, threads: int = 0) -> dict[str, Any]:
    """A finished benchmark's ``results.json`` contents re-scored against today's baselines,
    without its models: for when a baseline changes (a corrected paper gain) and the policies do
    not.

    A seed's ratio to B is the policy's suite mean over B's on the scenarios where neither
    diverged. Where no seed's policy and no baseline diverged on any scenario, those are the whole
    suite's means, so the stored per-seed means divided by the baselines' re-scored means are the
    ratios a full re-score would give (to rounding). Anything else needs the per-scenario scores,
    so it is refused: re-run ``morphenv benchmark`` on the models (it re-scores a seed whose
    ``score.json`` is stale). The baselines are re-scored on the same suite (its fingerprint is
    checked), the learning curves' baselines on the same validation episodes; the aggregate and
    verdicts are recomputed with the results' own settings. ``rescored`` records what changed.
    """
    from morphenv.scoring import score_suites
    from morphenv.train import versions

    bad = [r["seed"] for r in results["per_seed"] if r["failures"]]
    if bad:
        raise ParameterError(
            f"results: seeds {bad} diverged on some scenarios, so their ratios need the per-scenario scores: re-run morphenv benchmark on the models",
            name="results",
            valid="a benchmark whose policies diverged on no scenario",
        )
    suite = _resolve_suite(results["suite"]["name"], results["suite"]["episodes"])
    if suite.fingerprint() != results["suite"]["fingerprint"]:
        raise ParameterError(f"results: suite {suite.name!r} has changed since the results were scored", name="results.suite", valid="the same suite")
    scored = score_suites(BASELINES[0], [suite], baselines=BASELINES, threads=threads, n_resamples=SCORE_RESAMPLES)
    baselines = _baseline_scores(scored)
    broken = [b for b in BASELINES if baselines[b]["failures"]]
    if broken:
        raise ParameterError(f"results: baselines {broken} diverge on some scenarios of {suite.name!r}", name="results", valid="baselines that diverge nowhere")
    seed_rows = []
    for row in results["per_seed"]:
        ratios = {b: {k: row["means"][k] / baselines[b]["means"][k] for k in INDICES} for b in BASELINES}
        seed_rows.append({**row, "ratios": ratios})
    settings = results["settings"]
    statistics = (settings["confidence"], settings["n_resamples"], settings["stats_seed"], settings["tec_margin"])
    aggregate, _, verdicts = _aggregate(seed_rows, baselines, *statistics)
    out = json.loads(json.dumps(results))
    curves = out["learning_curves"]
    if curves.get("baselines") is not None:  # (None: the training env changed the validation episodes)
        from morphenv.train import VALIDATION_SUITE

        recorded = curves.get("validation_suite")
        if recorded not in (None, VALIDATION_SUITE):
            raise ParameterError(
                f"results: learning curves on {recorded!r}, but morphenv train validates on {VALIDATION_SUITE!r}", name="results", valid=VALIDATION_SUITE
            )
        curves["baselines"] = _validation_baselines(results["env_id"], {}, curves["validation_episodes"], legacy=recorded is None)
    out.update(
        baselines=baselines,
        per_seed=seed_rows,
        aggregate=aggregate,
        verdicts=verdicts,
        failures={**results["failures"], **{b: baselines[b]["failures"] for b in BASELINES}},
        rescored={
            "what": "the baselines re-scored, the per-seed ratios recomputed from the stored means",
            "versions": {**versions(), **_more_versions()},
            "before": {b: results["baselines"][b]["means"] for b in BASELINES},
        },
    )
    return out


def rescore_baselines_dir(out: str | Path, *, threads: int = 0) -> dict[str, Any]:
    """:func:`rescore_baselines` on ``out/results.json``, rewritten in place with ``curves.png``
    (its baselines' lines); the stored ``curves.csv`` and seeds are left as they are."""
    out = Path(out)
    results = _read_json(out / "results.json")
    if results is None:
        raise ParameterError(f"results: no readable results.json in {str(out)!r}", name="results", valid="a morphenv benchmark output folder")
    new = rescore_baselines(results, threads=threads)
    from morphenv.report import to_json

    labels = {b: new["baselines"][b]["label"] for b in BASELINES}
    curves = new["learning_curves"]
    title = _curves_title(new["algo"], new["env_id"], len(new["per_seed"]))
    write_atomic(out / "curves.png", _curves_png(curves["rows"], curves["baselines"], labels, title))
    write_atomic(out / "results.json", to_json(new) + "\n")
    return json.loads(to_json(new))


def _curves_title(algo: str, env_id: str, seeds: int) -> str:
    return f"{algo.upper()} on {env_id}: validation indices over training, IQM of {seeds} seeds"


def benchmark(
    env_id: str,
    algo: str,
    seeds: int = 5,
    timesteps: int | None = None,
    out: str | Path = "runs/benchmark",
    *,
    suite: Any = "test-v0",
    scenarios: int | None = None,
    n_envs: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    algo_kwargs: Mapping[str, Any] | None = None,
    hyperparams: str | Path | Mapping[str, Any] | None = None,
    eval_freq: int | None = None,
    eval_episodes: int = 5,
    checkpoint_freq: int | None = None,
    device: str = "cpu",
    torch_threads: int | None = None,
    threads: int = 0,
    confidence: float = 0.95,
    n_resamples: int = N_RESAMPLES,
    stats_seed: int = 0,
    tec_margin: float = TEC_MARGIN,
    progress: bool | str = False,
    command: list[str] | None = None,
) -> dict[str, Any]:
    """Trains seeds 0 ... ``seeds`` - 1 of ``algo`` on ``env_id``, scores each on ``suite`` and
    aggregates (see the module docs); writes ``out/results.json``, ``curves.csv``, ``curves.png``.

    Args:
        env_id, algo, timesteps, n_envs, env_kwargs, algo_kwargs, hyperparams, eval_freq,
            eval_episodes, checkpoint_freq, device, torch_threads: as :func:`morphenv.train.train`
            (the shipped hyperparameters unless ``hyperparams`` or ``algo_kwargs`` say otherwise).
        seeds: how many seeds (K >= 1; the CIs need 2).
        suite: the suite each seed is scored on (a name or a :class:`~morphenv.suites.Suite`,
            e.g. ``suites.get("test-v0").head(10)``); ``scenarios``: only its first that many.
        threads: threads of the scoring (0: all cores).
        confidence, n_resamples, stats_seed: the across-seed bootstrap.
        tec_margin: the TEC allowance of the verdict.
        progress: train's progress display per seed.
        command: the command line to record.

    Returns:
        The ``results.json`` contents.
    """
    from morphenv import hyperparams as hp
    from morphenv.algorithms import DEFAULT_LIBRARY
    from morphenv.envs import resolve_env_id
    from morphenv.scoring import score_suites
    from morphenv.train import DEFAULT_N_ENVS, train, versions

    env_id = resolve_env_id(env_id)
    if algo != CONSTANT:
        hp.shipped_file(algo)  # refuses an unknown algorithm before anything runs
    check_int("seeds", seeds, 1)
    check_float("confidence", confidence, 0.5, 0.999999)
    check_int("n_resamples", n_resamples, 100)
    check_int("stats_seed", stats_seed, 0)
    check_float("tec_margin", tec_margin, 0.0)
    threads = check_int("threads", threads, 0)
    scored_suite = _resolve_suite(suite, scenarios)
    if algo == CONSTANT:
        n_envs = n_envs or 1  # no training envs: the search flies its own batches
    if n_envs is None:
        entry = dict(hyperparams) if isinstance(hyperparams, Mapping) else hp.entry(algo, env_id, hyperparams)
        n_envs = entry.get("n_envs", DEFAULT_N_ENVS)
    n_envs = check_int("n_envs", n_envs, 1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.time()

    seed_rows: list[dict[str, Any]] = []
    baselines: dict[str, Any] | None = None
    for k in range(int(seeds)):
        seed_dir = out / f"seed-{k}"
        before = _read_json(seed_dir / "config.json")
        t0 = time.time()
        run = _constant_seed if algo == CONSTANT else train
        config = run(
            env_id,
            algo=algo,
            timesteps=timesteps,
            n_envs=n_envs,
            seed=k * n_envs,
            out=seed_dir,
            env_kwargs=env_kwargs,
            algo_kwargs=algo_kwargs,
            hyperparams=hyperparams,
            eval_freq=eval_freq,
            eval_episodes=eval_episodes,
            checkpoint_freq=checkpoint_freq,
            resume=True,
            device=device,
            torch_threads=torch_threads,
            progress=progress,
        )
        train_call_s = time.time() - t0
        library = config.get("library")  # the constant action's runs have none
        finished_before = before is not None and before.get("status") == "finished"
        status = "done earlier" if finished_before else ("resumed" if before is not None and config.get("resumed") else "trained")
        score_path = seed_dir / "score.json"
        score = _read_json(score_path)
        t1 = time.time()
        if score is None or score.get("suite_fingerprint") != scored_suite.fingerprint() or score.get("trained_finished") != config.get("finished"):
            policy = seed_dir / CONSTANT_FILE if algo == CONSTANT else seed_dir
            result = score_suites(policy, [scored_suite], baselines=BASELINES, device=device, threads=threads, n_resamples=SCORE_RESAMPLES)
            score = {
                "suite": scored_suite.name,
                "suite_fingerprint": scored_suite.fingerprint(),
                "trained_finished": config.get("finished"),
                "result": result,
            }
            from morphenv.report import to_json

            write_atomic(score_path, to_json(score) + "\n")
            score = json.loads(to_json(score))
        score_s = time.time() - t1
        if baselines is None:
            baselines = _baseline_scores(score["result"])
        seed_rows.append(
            {
                "seed": k,
                "train_seed": k * n_envs,
                "dir": seed_dir.name,
                "status": status,
                "num_timesteps": config["num_timesteps"],
                "train_wall_s": config.get("wall_s"),
                "train_call_s": round(train_call_s, 3),
                "score_s": round(score_s, 3),
                "steps_per_s": config.get("steps_per_s"),
                **seed_score(score["result"]),
            }
        )
    assert baselines is not None
    labels = {b: baselines[b]["label"] for b in BASELINES}
    aggregate, mean_failures, verdicts = _aggregate(seed_rows, baselines, confidence, n_resamples, stats_seed, tec_margin)

    rows = learning_curves([out / r["dir"] for r in seed_rows], confidence, n_resamples, stats_seed)
    from morphenv.train import VALIDATION_SUITE as validation_name

    validation = _validation_baselines(env_id, env_kwargs or {}, eval_episodes)
    write_atomic(out / "curves.csv", _curves_csv(rows))
    title = _curves_title(algo, env_id, len(seed_rows))
    write_atomic(out / "curves.png", _curves_png(rows, validation, labels, title))

    results = {
        "command": shlex.join(command) if command else None,
        "env_id": env_id,
        "algo": algo,
        "library": library,
        "seeds": int(seeds),
        "timesteps": timesteps,
        "n_envs": n_envs,
        "suite": {"name": scored_suite.name, "episodes": len(scored_suite), "fingerprint": scored_suite.fingerprint()},
        "baselines": baselines,
        "reference": BASELINES[0],
        "per_seed": seed_rows,
        "aggregate": aggregate,
        "failures": {"policy_per_seed": [r["failures"] for r in seed_rows], "policy_mean": mean_failures, **{b: baselines[b]["failures"] for b in BASELINES}},
        "verdicts": verdicts,
        "learning_curves": {"validation_suite": validation_name, "validation_episodes": eval_episodes, "rows": rows, "baselines": validation},
        "settings": {
            "confidence": confidence,
            "n_resamples": n_resamples,
            "stats_seed": stats_seed,
            "tec_margin": tec_margin,
            "statistic": "IQM = scipy.stats.trim_mean(x, 0.25)",
            "ci": "percentile bootstrap over seeds (rliable's stratified bootstrap with one task, method='percentile')",
            "score_ci_resamples": SCORE_RESAMPLES,
        },
        "versions": {**versions(library or DEFAULT_LIBRARY), **_more_versions()},
        "wall_s": round(time.time() - started, 3),
        "files": {"curves_csv": "curves.csv", "curves_png": "curves.png", "seeds": [r["dir"] for r in seed_rows]},
    }
    from morphenv.report import to_json

    write_atomic(out / "results.json", to_json(results) + "\n")
    return json.loads(to_json(results))


def _more_versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {}
    for dist in ("scipy", "matplotlib", "PyYAML"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def format_benchmark(results: Mapping[str, Any]) -> str:
    """The text summary of ``morphenv benchmark``: one line per seed, the IQM ratios, a verdict per baseline."""
    lines = [
        f"morphenv benchmark: {results['algo'].upper()} on {results['env_id']}, {results['seeds']} seeds, "
        f"scored on {results['suite']['name']} ({results['suite']['episodes']} scenarios); ratios are policy / baseline, lower is better"
    ]
    for r in results["per_seed"]:
        ratio = r["ratios"][results["reference"]]
        lines.append(
            f"  seed {r['seed']} ({r['status']}, {r['num_timesteps']} steps, train {r['train_wall_s'] or 0:.0f} s): "
            f"ATAE {_num(ratio['atae'])}  ASE {_num(ratio['ase'])}  TEC {_num(ratio['tec'])} x MMFAC, failures {r['failures']}/{r['episodes']}"
        )
    for b, v in results["verdicts"].items():
        lines.append(f"verdict vs {results['baselines'][b]['label']}: {v['line']}")
    return "\n".join(lines)
