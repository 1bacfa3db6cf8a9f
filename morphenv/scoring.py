"""Scores a policy on scenario suites with confidence, beside the baselines on the same scenarios:
:func:`score_suites` (``morphenv score --suite``) and :func:`format_suite_report`, its text.

>>> from morphenv.scoring import format_suite_report, score_suites
>>> result = score_suites("runs/tuned/gains.json", ["paper", "test-v0"])     # doctest: +SKIP
>>> print(format_suite_report(result))                                      # doctest: +SKIP

How each kind of policy flies a suite's scenarios (:mod:`morphenv.suites`):

- a gains file or preset, or a baseline (``mmfac``, ``pd-mfac``: the paper's gains): its
  controller through :func:`morphenv.evaluation.evaluate_gains`, which runs exactly
  ``morphenv.simulate`` per scenario (with the suite's options);
- any other policy (an SB3 model, a kind a registered loader adds): through its env with
  :func:`morphenv.policies.fly`, a random scenario as env kwargs ``scenario="random"`` plus the
  suite's options, reset with the scenario's seed; a paper scenario as ``scenario="paper",
  case=ref.case``. Of the policy's training env kwargs only those that give its actions their
  meaning carry over (:data:`morphenv.policies.ACTION_KWARGS`): the suite defines the episodes, noise included.
  On a suite with sensor noise or delay the env draws its own noise stream and delays its own
  measurements, so such a policy's pairs with the baselines share the scenario but not the noise
  realisation (the result's suite carries a ``note`` saying so).

The baselines always fly through ``evaluate_gains`` on the same scenarios. Per suite and
controller the result holds each index's mean over the episodes that did not diverge with its
bootstrap CI, the failures with a Clopper-Pearson interval, and per baseline the paired
difference and relative change of each index with their CIs, Holm's decisions and the verdict of
:func:`morphenv.confidence.verdict` (its module docs state the rule). A suite of fewer than
:data:`MIN_CI_EPISODES` episodes (``paper`` has 2) gets its values and no interval: a bootstrap
over 2 episodes is not a confidence interval.
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from morphenv import _core
from morphenv._checks import check_float, check_int
from morphenv.confidence import N_RESAMPLES, TEC_MARGIN, failure_rate, holm, mean_ci, paired_difference, relative_change, verdict
from morphenv.envs import COMMON_KWARGS, core_config
from morphenv.errors import ParameterError
from morphenv.policies import ACTION_KWARGS, Policy, action_kwargs, fly, resolve, resolve_baseline
from morphenv.report import fmt

__all__ = [
    "ACTION_KWARGS",
    "DEFAULT_SUITES",
    "HELD_OUT_EPISODES",
    "HELD_OUT_SUITE",
    "INDICES",
    "MIN_CI_EPISODES",
    "format_suite_report",
    "held_out_suites",
    "score_suites",
]

#: The suites ``morphenv score`` scores on when none is named.
DEFAULT_SUITES = ("paper", "test-v0")
#: ``morphenv score --episodes N``: the paper's cases and the first N scenarios of this suite.
HELD_OUT_SUITE = "test-v0"
#: ``--episodes``' default N.
HELD_OUT_EPISODES = 20
#: Fewest episodes (or pairs) a suite needs for a confidence interval and a verdict.
MIN_CI_EPISODES = 10
#: The indices, all lower-is-better.
INDICES = ("ase", "atae", "tec")

_FORMATS = {"ase": ".6f", "atae": ".3f", "tec": ".4f"}
_HEADINGS = {"ase": "ASE (rad^2)", "atae": "ATAE (rad)", "tec": "TEC (rad)"}


# --------------------------------------------------------------------------------------------
# flying the suites


def _is_baseline(policy: Policy, baseline: Policy) -> bool:
    """Whether the policy flies the baseline's controller with its gains (then comparing is moot)."""
    if policy.kind != "controller" or policy.controller != baseline.controller:
        return False
    return policy.gains.table() == baseline.gains.table()


def _env_kwargs(suite: Any, ref: Any, base: Mapping[str, Any]) -> dict[str, Any]:
    """The env kwargs of one scenario of ``suite`` for a policy flying its env."""
    unknown = sorted(set(suite.options) - set(COMMON_KWARGS))
    if unknown:
        raise ParameterError(f"suite {suite.name!r}: option {unknown[0]!r} has no env counterpart, so a policy cannot fly it through its env", name="suite")
    kwargs = {**base, **suite.options}
    if ref.kind == "paper":
        return {**kwargs, "scenario": "paper", "case": ref.case}
    return {**kwargs, "scenario": "random"}


def _fly_env(loaded: Policy, suite: Any, base: Mapping[str, Any], deterministic: bool, threads: int) -> dict[str, np.ndarray]:
    # Scenarios that share env kwargs share one batch (a random suite: one batch of every seed).
    groups: dict[str, tuple[dict[str, Any], list[int], list[int]]] = {}
    for s, ref in enumerate(suite.refs):
        kwargs = _env_kwargs(suite, ref, base)
        key = json.dumps(kwargs, sort_keys=True, default=str)
        groups.setdefault(key, (kwargs, [], []))
        groups[key][1].append(int(ref.seed))
        groups[key][2].append(s)
    order = list(groups.values())
    records = fly(loaded, [(k, seeds) for k, seeds, _ in order], deterministic=deterministic, threads=threads)
    n = len(suite)
    out = {k: np.zeros(n) for k in INDICES}
    out["failed"] = np.zeros(n, dtype=bool)
    out["termination"] = np.empty(n, dtype=object)
    for (_, _, where), recs in zip(order, records, strict=True):
        for s, r in zip(where, recs, strict=True):
            for k in INDICES:
                out[k][s] = r[k]
            out["failed"][s] = r["diverged"]
            out["termination"][s] = r["termination"]
    return out


def _fly_gains(controller: str, gains: Any, suite: Any, threads: int) -> dict[str, np.ndarray]:
    from morphenv.evaluation import evaluate_gains

    res = evaluate_gains(controller, [gains], suite, threads=threads)
    out = {k: np.asarray(getattr(res, k))[0].astype(np.float64) for k in INDICES}
    out["failed"] = np.asarray(res.failed)[0].astype(bool)
    out["termination"] = np.asarray(res.termination)[0].astype(object)
    return out


# --------------------------------------------------------------------------------------------
# the statistics of one suite


def _records(suite: Any, run: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    return [
        {
            "label": ref.label,
            "seed": int(ref.seed),
            **{k: float(run[k][s]) for k in INDICES},
            "termination": str(run["termination"][s]),
            "diverged": bool(run["failed"][s]),
        }
        for s, ref in enumerate(suite.refs)
    ]


def _controller_scores(run: Mapping[str, np.ndarray], with_ci: bool, stats: Mapping[str, Any]) -> dict[str, Any]:
    ok = ~run["failed"]
    out: dict[str, Any] = {}
    for k in INDICES:
        x = run[k][ok]
        if with_ci:
            out[k] = mean_ci(x, **stats)
        else:
            out[k] = {"mean": float(x.mean()) if x.size else None, "low": None, "high": None, "n": int(x.size), "method": None}
    n = int(run["failed"].size)
    out["failures"] = failure_rate(int(run["failed"].sum()), n, confidence=stats["confidence"])
    return out


def _comparison(run: Mapping[str, np.ndarray], base: Mapping[str, np.ndarray], stats: Mapping[str, Any]) -> dict[str, Any]:
    """Paired difference and relative change of each index, over the pairs where neither diverged."""
    keep = ~run["failed"] & ~base["failed"]
    pairs = int(keep.sum())
    out: dict[str, Any] = {"pairs": pairs, "dropped": int(keep.size - pairs), "ci": pairs >= MIN_CI_EPISODES}
    for k in INDICES:
        a, b = run[k][keep], base[k][keep]
        if out["ci"]:
            diff, rel = paired_difference(a, b, **stats), relative_change(a, b, **stats)
        else:
            diff = {"mean": float((a - b).mean()) if pairs else None, "low": None, "high": None, "n": pairs, "method": None, "p": None}
            change = float(a.mean() / b.mean() - 1.0) if pairs and b.mean() != 0.0 else None
            rel = {"change": change, "low": None, "high": None, "n": pairs, "method": None}
            diff["lower_in"] = int((a < b).sum())
        out[k] = {"difference": diff, "relative": rel}
    return out


def _small_suite_line(label: str, c: Mapping[str, Any], failures: int, base_failures: int) -> str:
    """The verdict line where there are too few episodes for one: what the values say."""
    if c["pairs"] == 0:
        return f"no verdict against {label}: no episode pair where neither diverged"
    n = c["pairs"]
    parts = [f"{k.upper()} lower in {c[k]['difference']['lower_in']}/{n}" for k in ("ase", "atae")]
    change = c["tec"]["relative"]["change"]
    parts.append(f"TEC {'n/a' if change is None else f'{change * 100:+.1f}'} % (ratio of means)")
    parts.append(f"failures {failures} vs {base_failures}")
    return f"n={n}, no CI, no verdict against {label}: " + ", ".join(parts)


def _score_suite(
    suite: Any, runs: Mapping[str, Mapping[str, np.ndarray]], compared: Sequence[str], labels: Mapping[str, str], settings: Mapping[str, Any]
) -> dict[str, Any]:
    stats = {k: settings[k] for k in ("confidence", "seed", "n_resamples")}
    n = len(suite)
    with_ci = n >= MIN_CI_EPISODES
    scores = {c: {**_controller_scores(run, with_ci, stats), "records": _records(suite, run)} for c, run in runs.items()}
    comparisons = {b: _comparison(runs["policy"], runs[b], stats) for b in compared}

    # The Holm family: ASE and ATAE against every compared baseline on this suite.
    family = [(b, k) for b in compared for k in ("ase", "atae")]
    tested = [(b, k) for b, k in family if comparisons[b]["ci"]]
    rejected = holm([comparisons[b][k]["difference"]["p"] for b, k in tested], alpha=settings["alpha"])
    for (b, k), flag in zip(tested, rejected, strict=True):
        comparisons[b][k]["difference"]["holm_rejects"] = flag
    failures = {c: scores[c]["failures"]["failures"] for c in runs}
    for b, c in comparisons.items():
        if c["ci"]:
            c["verdict"] = verdict(
                labels[b],
                c,
                failures["policy"],
                failures[b],
                comparisons=len(tested),
                alpha=settings["alpha"],
                confidence=settings["confidence"],
                tec_margin=settings["tec_margin"],
            )
        else:
            c["verdict"] = {"beats": None, "line": _small_suite_line(labels[b], c, failures["policy"], failures[b])}
    return {
        "name": suite.name,
        "split": getattr(suite, "split", None),
        "description": getattr(suite, "description", ""),
        "options": dict(suite.options),
        "episodes": n,
        "ci": with_ci,
        "holm_comparisons": len(tested),
        "scores": scores,
        "comparisons": comparisons,
    }


# --------------------------------------------------------------------------------------------
# the entry point


def _resolve_suites(suites: Any) -> list[Any]:
    from morphenv import suites as suites_module

    if isinstance(suites, str) or not isinstance(suites, Sequence):
        suites = [suites]
    if not suites:
        raise ParameterError("suite: give at least one suite", name="suite", valid=", ".join(suites_module.names()))
    return [suites_module.get(s) if isinstance(s, str) else s for s in suites]


def held_out_suites(episodes: int = HELD_OUT_EPISODES, seed: int | None = None) -> list[Any]:
    """The suites of ``morphenv score --episodes N [--seed S]``: ``paper`` and the first
    ``episodes`` scenarios of :data:`HELD_OUT_SUITE` (``episodes`` 0: the paper only); with
    ``seed``, the random scenarios reset with ``seed + i`` instead, which must lie in the test
    split's seed range (:data:`morphenv.suites.SEED_RANGES`): held out from every tuner and from
    RL training."""
    from morphenv import suites as suites_module

    episodes = check_int("episodes", episodes, 0)
    test = suites_module.SEED_RANGES["test"]
    base = suites_module.get(HELD_OUT_SUITE)
    out = [suites_module.get("paper")]
    if seed is not None:
        seed = check_int("seed", seed, 0)
        last = test.stop - max(episodes, 1)
        if not test.start <= seed <= last:
            valid = f"an integer in [{test.start}, {last}] (the test split's seeds, held out; default {test.start}: {HELD_OUT_SUITE}'s first)"
            raise ParameterError(f"seed = {seed} is outside the held-out test seeds: valid range is {valid}", name="seed", valid=valid)
    if episodes == 0:
        return out
    if (seed is None or seed == base.seeds[0]) and episodes <= len(base):
        return [*out, base.head(episodes)]
    seed = base.seeds[0] if seed is None else seed
    held = suites_module.Suite(
        f"test seeds {seed}+{episodes}",
        "test",
        f"held-out random scenarios reset with seeds {seed} + i",
        seeds=range(seed, seed + episodes),
        options=dict(base.options),
    )
    return [*out, held]


def score_suites(
    policy: Any,
    suites: Any = DEFAULT_SUITES,
    *,
    baselines: Sequence[str] = ("mmfac", "pd-mfac"),
    env_id: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    device: str = "cpu",
    threads: int = 0,
    confidence: float = 0.95,
    alpha: float = 0.05,
    tec_margin: float = TEC_MARGIN,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
    deterministic: bool = True,
) -> dict[str, Any]:
    """Scores ``policy`` on each suite beside ``baselines``, with confidence (see the module docs).

    Args:
        policy: anything :func:`~morphenv.policies.resolve` takes.
        suites: suite names or :class:`~morphenv.suites.Suite` objects (e.g. ``suites.get("test-v0").head(20)``).
        baselines: controller specs (:func:`~morphenv.policies.resolve_baseline`): ``mmfac``,
            ``pd-mfac`` (the paper's gains) or gains presets or files (e.g.
            ``tuned-pd-mfac-v0``); one the policy is itself (the same controller and gains) is
            scored but not compared.
        env_id: the env an SB3 model flies (default: the loader's choice).
        env_kwargs: overrides of :data:`ACTION_KWARGS` for a policy that flies its env.
        threads: threads of ``evaluate_gains`` and of the env batch (0: all cores).
        confidence, alpha, tec_margin: the CI level, the Holm family-wise level, the TEC allowance.
        n_resamples, seed: the bootstrap's resamples and seed.

    Returns:
        A JSON-serialisable dict (NaN-free once through :func:`morphenv.report.to_json`):
        ``command``, ``policy``, ``source``, ``algo``, ``flown`` (``"evaluate_gains"`` or
        ``"env"``), ``env_id``, ``env_kwargs``, ``controllers`` (the baselines, then
        ``"policy"``), ``compared``, ``labels``, ``settings``, ``rule``, ``suites`` (per suite:
        ``name``, ``split``, ``options``, ``episodes``, ``ci``, ``holm_comparisons``, ``scores``
        per controller, ``comparisons`` per compared baseline with its ``verdict``), ``version``.
    """
    suite_list = _resolve_suites(suites)
    baselines = list(baselines)
    specs = {b: resolve_baseline(b) for b in baselines}
    if len(set(baselines)) != len(baselines):
        raise ParameterError(f"baselines {baselines} name one twice", name="baselines")
    check_float("confidence", confidence, 0.5, 0.999999)
    check_float("alpha", alpha, 0.0, 1.0)
    check_float("tec_margin", tec_margin, 0.0)
    check_int("n_resamples", n_resamples, 100)
    check_int("seed", seed, 0, 2**64 - 1)
    threads = check_int("threads", threads, 0)
    loaded = resolve(policy, env_id=env_id, device=device)
    # one of the paper's controllers flies evaluate_gains, exactly morphenv.simulate per scenario
    controller = loaded if loaded.kind == "controller" else None
    extra = dict(env_kwargs or {})
    clash = sorted(set(extra) - set(ACTION_KWARGS))
    if clash:
        raise ParameterError(
            f"env_kwargs: {clash[0]!r} is set by the evaluation sets (the suite defines the scenarios): valid keys with a suite are {', '.join(ACTION_KWARGS)}",
            name=f"env_kwargs.{clash[0]}",
            valid=", ".join(ACTION_KWARGS),
        )
    if controller is not None and extra:
        raise ParameterError("env_kwargs: a gains file or baseline flies morphenv.simulate's episodes, which take no env kwargs", name="env_kwargs")
    base = action_kwargs(loaded)
    base.update(extra)
    if controller is None:
        core_config(loaded.env_id, **base)  # refuses what the kind does not take, before any episode
    compared = [b for b in baselines if not _is_baseline(loaded, specs[b])]
    labels = {**{b: specs[b].label for b in baselines}, "policy": loaded.label}
    settings = {"confidence": confidence, "alpha": alpha, "tec_margin": tec_margin, "n_resamples": n_resamples, "seed": seed}

    results = []
    for suite in suite_list:
        runs = {b: _fly_gains(specs[b].controller, specs[b].gains, suite, threads) for b in baselines}
        same = [b for b in baselines if b not in compared]  # the policy is this baseline: the same episodes
        if same:
            runs["policy"] = runs[same[0]]
        elif controller is not None:
            runs["policy"] = _fly_gains(controller.controller, controller.gains, suite, threads)
        else:
            runs["policy"] = _fly_env(loaded, suite, base, deterministic, threads)
        scored = _score_suite(suite, runs, compared, labels, settings)
        if controller is None and suite.options:
            scored["note"] = (
                "the policy flies its env, whose sensor-noise stream and measurement delay are the env's, not "
                "morphenv.simulate's: the pairs share each scenario, not its noise realisation"
            )
        results.append(scored)

    return {
        "command": "score",
        "policy": loaded.label,
        "source": loaded.source,
        "algo": loaded.algo,
        "flown": "evaluate_gains" if controller is not None else "env",
        "env_id": loaded.env_id,
        "env_kwargs": base if controller is None else {},
        "controllers": [*baselines, "policy"],
        "compared": compared,
        "labels": labels,
        "settings": {**settings, "min_ci_episodes": MIN_CI_EPISODES},
        "rule": _rule(settings),
        "suites": results,
        "version": _core.__version__,
    }


def _rule(settings: Mapping[str, Any]) -> str:
    level = f"{settings['confidence'] * 100:g} %"
    return (
        f"'beats B': for ASE and ATAE the paired {level} bootstrap CI of mean(policy - B) lies below 0 and Holm's "
        f"step-down over the suite's ASE and ATAE comparisons (two-sided Wilcoxon signed-rank p-values) rejects at "
        f"{settings['alpha'] * 100:g} %; TEC within +{settings['tec_margin'] * 100:g} %: the upper {level} CI bound of "
        f"mean(policy) / mean(B) - 1 is at most +{settings['tec_margin'] * 100:g} %; and no more diverged episodes than B. "
        "Pairs where either side diverged are left out of the comparison."
    )


# --------------------------------------------------------------------------------------------
# text


def _ci(value: Mapping[str, Any], key: str, spec: str, scale: float = 1.0) -> str:
    def num(v: float | None) -> str:
        return fmt(None if v is None else v * scale, spec)

    if value["low"] is None:
        return num(value[key])
    return f"{num(value[key])} [{num(value['low'])}, {num(value['high'])}]"


def format_suite_report(result: Mapping[str, Any]) -> str:
    """The text report of ``morphenv score --suite`` (:func:`score_suites`'s result)."""
    settings = result["settings"]
    level = f"{settings['confidence'] * 100:g} %"
    flown = (
        "evaluate_gains (exactly morphenv.simulate per scenario)"
        if result["flown"] == "evaluate_gains"
        else f"{result['env_id']}" + (f", env kwargs {json.dumps(result['env_kwargs'], sort_keys=True)}" if result["env_kwargs"] else "")
    )
    lines = [
        f"morphenv score --policy {result['source']}: {result['policy']} through {flown}",
        "Baselines fly evaluate_gains on the same scenarios. Vehicle: paper-surrogate (docs/vehicle.md), a calibrated surrogate, not the paper's data.",
        "",
    ]
    label_w = max(12, *(len(v) + 2 for v in result["labels"].values()))
    for s in result["suites"]:
        opts = f", options {json.dumps(s['options'], sort_keys=True)}" if s["options"] else ""
        ci_note = f"means [{level} CI, bootstrap]" if s["ci"] else f"n={s['episodes']}, no CI"
        lines.append(f"suite {s['name']} ({s['episodes']} scenarios{opts}): {ci_note}")
        if s["description"]:
            lines += textwrap.wrap(s["description"], width=100, initial_indent="  ", subsequent_indent="  ")
        width = 30 if s["ci"] else 12
        head = f"  {'controller':<{label_w}} | " + " ".join(f"{_HEADINGS[k]:>{width}}" for k in INDICES) + f" | {'failed':>8} {'CP upper':>8}"
        lines += [head, "  " + "-" * (len(head) - 2)]
        for c in result["controllers"]:
            sc = s["scores"][c]
            label = result["labels"][c] + (" *" if c == "policy" else "")
            f = sc["failures"]
            cells = " ".join(f"{_ci(sc[k], 'mean', _FORMATS[k]):>{width}}" for k in INDICES)
            lines.append(f"  {label:<{label_w}} | {cells} | {f['failures']:>4}/{f['n']:<3} {fmt(f['high'], '.4f'):>8}")
        if not s["ci"]:
            lines.append("  per scenario:")
            for c in result["controllers"]:
                for r in s["scores"][c]["records"]:
                    status = "" if r["termination"] == "none" else f"  DIVERGED: {r['termination']}"
                    values = "  ".join(f"{k.upper()} {fmt(r[k], _FORMATS[k])}" for k in INDICES)
                    lines.append(f"    {result['labels'][c]:<{label_w}} {r['label']:<16} {values}{status}")
        for b in result["controllers"][:-1]:
            if b not in result["compared"]:
                lines.append(f"  (the policy is the {result['labels'][b]} baseline: scored beside it, not compared with itself)")
        if s.get("note"):
            lines += textwrap.wrap(f"note: {s['note']}", width=100, initial_indent="  ", subsequent_indent="    ")
        for b, c in s["comparisons"].items():
            lines.append(
                f"  policy - {result['labels'][b]} ({c['pairs']} pairs" + (f", {c['dropped']} dropped: a side diverged" if c["dropped"] else "") + "):"
            )
            for k in INDICES:
                d, r = c[k]["difference"], c[k]["relative"]
                spec = "+" + _FORMATS[k]
                test = ""
                if d.get("p") is not None:
                    holm_text = "" if "holm_rejects" not in d else (", Holm rejects" if d["holm_rejects"] else ", Holm keeps")
                    test = f"  Wilcoxon p {d['p']:.2g}{holm_text}"
                lines.append(f"    {k.upper():<5} difference {_ci(d, 'mean', spec)}  change {_ci(r, 'change', '+.1f', 100.0)} %{test}")
            lines.append(f"  verdict: {c['verdict']['line']}")
        methods = {sc[k]["method"] for sc in s["scores"].values() for k in INDICES}
        methods |= {c[k][part]["method"] for c in s["comparisons"].values() for k in INDICES for part in ("difference", "relative")}
        methods = sorted(m for m in methods if m)
        if s["ci"]:
            lines.append(
                f"  (bootstrap: {', '.join(methods) or 'n/a'}; {settings['n_resamples']} resamples, seed {settings['seed']}; "
                f"CP upper = Clopper-Pearson {level} upper bound of the failure rate)"
            )
        lines.append("")
    lines += textwrap.wrap("* the policy.  " + result["rule"], width=100, subsequent_indent="  ")
    return "\n".join(lines)
