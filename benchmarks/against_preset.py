"""A ``morphenv benchmark`` row's seeds against a gains preset on the row's own suite (its first
``episodes`` scenarios, the fingerprint checked): each seed's mean ATAE, ASE and TEC over the
preset's, and across seeds the IQM of those ratios with its 95 % CI
(``morphenv.confidence.iqm_ci``); the failures per seed beside the preset's. For a preset the
benchmark does not score beside (e.g. ``tuned-robust-mmfac-v0``).

The preset flies two ways, each printed:

- ``evaluate_gains``: exactly ``morphenv.simulate`` per scenario, as ``morphenv score`` flies its
  baselines. On a suite with sensor noise or delay its noise stream is not the env's, so a
  seed's pairs with it share the scenario, not the noise realisation.
- ``zero action``, when the row's env is centred on the preset (its ``gains`` env kwarg): the
  row's own env with the zero action (GainTuning: the centre gains; Residual: no residual), which
  flies the preset in the policy's env with the policy's noise stream. Like with like. Where its
  means are ``evaluate_gains``'s (GainTuning-v3 on test-dispersed-v0: the same bits) one line
  says so.

``--headroom DIR`` (a ``morphenv headroom`` run of the same preset on the same suite) adds the
fraction of the clairvoyant headroom the row captures, on ATAE, on the headroom's scenarios:
``captured = (1 - mean_i a_i) / (1 - mean_i h_i)``, with ``h_i`` the headroom's best / fixed ATAE
of scenario ``i`` (``per_scenario`` of its ``headroom.json``, both flown by ``evaluate_gains``)
and ``a_i`` the row's ATAE over the zero action's on the same scenario (both in the env: the same
noise realisation), the mean over seeds. Its 95 % CI is the per-episode paired bootstrap over
scenarios (``morphenv.confidence.bootstrap_ci``: the two ratios resampled together); per seed
the point value.

    python benchmarks/against_preset.py runs/bench20-ppo-gaintuning-v3/results.json tuned-robust-mmfac-v0
    python benchmarks/against_preset.py runs/bench20-res/results.json tuned-robust-mmfac-v0 --headroom runs/headroom-test-dispersed-v0-flown
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import morphenv
from morphenv import suites
from morphenv.confidence import PER_EPISODE, bootstrap_ci, iqm_ci
from morphenv.envs import ACTION_DIMS
from morphenv.scoring import score_suites

INDICES = ("atae", "ase", "tec")


def _row_suite(results: dict) -> suites.Suite:
    whole = suites.get(results["suite"]["name"].split("[:")[0])
    suite = whole.head(results["suite"]["episodes"]) if results["suite"]["episodes"] < len(whole) else whole
    if suite.fingerprint() != results["suite"]["fingerprint"]:
        raise SystemExit(f"the row's suite {results['suite']['name']} has changed since it was scored")
    return suite


def _seed_dirs(results_path: Path, results: dict) -> list[Path]:
    return [results_path.parent / d for d in results["files"]["seeds"]]


def _zero_action(results_path: Path, results: dict, preset: str) -> dict | None:
    """The row's zero action as a constant-action policy, if the row's env is centred on ``preset``."""
    config = json.loads((_seed_dirs(results_path, results)[0] / "config.json").read_text())
    centre = config["env_kwargs"].get("gains")
    if centre is None or morphenv.gains.resolve(centre).table() != morphenv.gains.resolve(preset).table():
        return None
    env_id = results["env_id"]
    return {"constant_action": [0.0] * ACTION_DIMS[env_id], "env_id": env_id, "env_kwargs": config["env_kwargs"]}


def _policy_records(policy, suite: suites.Suite) -> list[dict]:
    scored = score_suites(policy, [suite], baselines=(), threads=1, n_resamples=1000)
    return scored["suites"][0]["scores"]["policy"]["records"]


def _means(records: list[dict]) -> tuple[dict[str, float], int]:
    ok = [r for r in records if not r["diverged"]]
    return {k: float(np.mean([r[k] for r in ok])) for k in INDICES}, len(records) - len(ok)


def _against(label: str, preset: dict[str, float], failures: int, results: dict, name: str) -> None:
    print(f"{name} flown by {label}: " + ", ".join(f"{k.upper()} {v:.6g}" for k, v in preset.items()) + f", failures {failures}")
    ratios = {k: [s["means"][k] / preset[k] for s in results["per_seed"]] for k in INDICES}
    for s in results["per_seed"]:
        ratio = ", ".join(f"{k.upper()} {s['means'][k] / preset[k]:.4f}" for k in INDICES)
        print(f"  seed {s['seed']}: {ratio} x {name}, failures {s['failures']}")
    for k in INDICES:
        c = iqm_ci(np.array(ratios[k]))
        print(f"  IQM {k.upper()} ratio over {len(ratios[k])} seeds: {c['iqm']:.4f} [{c['low']:.4f}, {c['high']:.4f}]")


def _captured(a: np.ndarray, h: np.ndarray, axis: int = -1) -> np.ndarray:
    return (1.0 - np.mean(a, axis=axis)) / (1.0 - np.mean(h, axis=axis))


def _headroom(results_path: Path, results: dict, zero: dict, headroom_dir: Path) -> None:
    head = json.loads((headroom_dir / "headroom.json").read_text())
    if head["suite"] != results["suite"]["name"].split("[:")[0]:
        raise SystemExit(f"the headroom run is on {head['suite']}, the row on {results['suite']['name']}")
    rows = head["per_scenario"]
    suite = suites.get(head["suite"]).head(len(rows))
    seeds = [int(r["scenario"]["seed"]) for r in rows]
    if [int(ref.seed) for ref in suite.refs] != seeds:
        raise SystemExit("the headroom's scenarios are not its suite's first ones")
    h = np.array([r["best"]["atae"] / r["fixed"]["atae"] for r in rows])
    base = np.array([r["atae"] for r in _policy_records(zero, suite)])
    per_seed = []
    for seed_dir in _seed_dirs(results_path, results):
        records = _policy_records(seed_dir, suite)
        if any(r["diverged"] for r in records):
            print(f"  {seed_dir.name}: diverged on a headroom scenario; its ratio there is its ATAE at divergence")
        per_seed.append(np.array([r["atae"] for r in records]) / base)
    a = np.mean(per_seed, axis=0)
    low, high, method = bootstrap_ci((a, h), _captured, preset=PER_EPISODE, paired=True)
    print(
        f"headroom ({headroom_dir.name}, {len(rows)} scenarios of {head['suite']}): best / {head['gains']} ATAE, mean {np.mean(h):.4f}; "
        f"the row / the zero action, mean over seeds {np.mean(a):.4f}"
    )
    for k, r in enumerate(per_seed):
        print(f"  seed {k}: ATAE ratio {np.mean(r):.4f}, captured {_captured(r, h):.3f}")
    print(f"  captured fraction of the headroom: {_captured(a, h):.3f} [{low:.3f}, {high:.3f}] (95 % paired bootstrap over scenarios, {method})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results")
    parser.add_argument("preset")
    parser.add_argument("--controller", default="mmfac")
    parser.add_argument("--headroom", type=Path, metavar="DIR", help="a morphenv headroom run of PRESET on the row's suite: the captured fraction")
    args = parser.parse_args()
    results_path = Path(args.results)
    results = json.loads(results_path.read_text())
    suite = _row_suite(results)
    res = morphenv.evaluate_gains(args.controller, [morphenv.gains.resolve(args.preset)], suite)
    ok = ~np.asarray(res.failed[0], dtype=bool)
    preset = {k: float(np.mean(np.asarray(getattr(res, k)[0])[ok])) for k in INDICES}
    _against(f"evaluate_gains on {suite.name}", preset, int((~ok).sum()), results, args.preset)
    zero = _zero_action(results_path, results, args.preset)
    if zero is None:
        print(f"(the row's env is not centred on {args.preset}: no zero-action comparison)")
    else:
        means, failures = _means(_policy_records(zero, suite))
        label = f"the row's zero action in {results['env_id']} on {suite.name}"
        if all(np.isclose(means[k], preset[k], rtol=1e-12, atol=0.0) for k in INDICES) and failures == int((~ok).sum()):
            print(f"{args.preset} flown by {label}: the same means (the env flies the preset as evaluate_gains does)")
        else:
            _against(label, means, failures, results, args.preset)
    if args.headroom is not None:
        if zero is None:
            raise SystemExit("--headroom needs the row's env centred on the preset")
        _headroom(results_path, results, zero, args.headroom)


if __name__ == "__main__":
    main()
