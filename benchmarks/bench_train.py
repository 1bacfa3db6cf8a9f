"""Training throughput, side by side in one run: ``morphenv train``'s own steps/s (collection and
updates, evaluations excluded) with the shipped hyperparameters against those of an earlier
commit (default 5ff5767, the configuration before issue 19), per env and algorithm, the two
alternating round after round (ratios: the machine is noisy).

    python benchmarks/bench_train.py                        # PPO and SAC, GainTuning-v2 and Torque-v2
    python benchmarks/bench_train.py --algos ppo --rounds 5
    python benchmarks/bench_train.py --torch-threads 1,2    # the shipped configuration, by torch threads
    python benchmarks/bench_train.py --n-envs 64,128,256    # the shipped configuration, by n_envs

Each run trains a fresh model for a few rounds of collection (PPO: ``--rollouts`` rollouts of the
configuration's own ``n_envs * n_steps``; SAC/TD3: ``--off-policy-steps`` env steps, with
``learning_starts`` 0 in both configurations so that every step pays for its gradient steps) and
reports ``steps_per_s`` from its ``config.json``. For SAC and TD3 the table gives each
configuration's gradient steps per env step (``gradient_steps / (n_envs * train_freq)``): a
ratio between configurations that differ in it is not a like-for-like speed-up, and the script
says so.
"""

from __future__ import annotations

import argparse
import functools
import statistics
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from morphenv import hyperparams as hp
from morphenv.envs import ENV_IDS
from morphenv.train import DEFAULT_N_ENVS, train

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ENVS = ("morphenv/GainTuning-v2", "morphenv/Torque-v2")


def baseline_file(ref: str, algo: str, directory: Path) -> Path:
    """The hyperparameters file of ``algo`` as it was at git commit ``ref``."""
    relative = hp.shipped_file(algo).relative_to(ROOT)
    text = subprocess.run(["git", "show", f"{ref}:{relative.as_posix()}"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    path = directory / f"{ref}-{algo}.yml"
    path.write_text(text)
    return path


def entry(algo: str, env_id: str, hyperparams: Path | None) -> dict[str, Any]:
    return hp.entry(algo, env_id, hyperparams)


def gradient_ratio(config: dict[str, Any]) -> float | None:
    """Gradient steps per env step of an off-policy entry (SB3's defaults where it is silent)."""
    if "gradient_steps" not in config and "train_freq" not in config:
        return None
    n_envs = int(config.get("n_envs", DEFAULT_N_ENVS))
    train_freq = config.get("train_freq", 1)
    train_freq = int(train_freq[0] if isinstance(train_freq, (list, tuple)) else train_freq)
    steps = int(config.get("gradient_steps", 1))
    return (steps if steps > 0 else n_envs * train_freq) / (n_envs * train_freq)


def run(env_id: str, algo: str, hyperparams: Path | None, args: argparse.Namespace, **overrides: Any) -> float:
    config = {**entry(algo, env_id, hyperparams), **overrides}
    n_envs = int(config.get("n_envs", DEFAULT_N_ENVS))
    kwargs: dict[str, Any] = {k: v for k, v in overrides.items() if k not in ("n_envs", "torch_threads")}
    if algo == "ppo":
        steps = args.rollouts * n_envs * int(config.get("n_steps", 2048))
    else:
        steps = args.off_policy_steps
        kwargs["learning_starts"] = 0
    with tempfile.TemporaryDirectory() as out:
        done = train(
            env_id,
            algo,
            timesteps=steps,
            n_envs=n_envs,
            seed=0,
            out=out,
            hyperparams=hyperparams,
            algo_kwargs=kwargs,
            torch_threads=overrides.get("torch_threads", args.threads),
            eval_freq=0,
            eval_episodes=0,
            checkpoint_freq=0,
            progress=False,
        )
    return float(done["steps_per_s"])


def compare(title: str, contenders: dict[str, Any], rounds: int) -> None:
    """Runs each contender (a no-argument callable) once a round, in a rotating order."""
    names = list(contenders)
    rates: dict[str, list[float]] = {n: [] for n in names}
    for k in range(rounds):
        for name in names[k % len(names) :] + names[: k % len(names)]:
            rates[name].append(contenders[name]())
    base = names[0]
    print(title)
    for name in names:
        ratios = [r / b for r, b in zip(rates[name], rates[base], strict=True)]
        print(
            f"  {name:<34} {statistics.median(rates[name]):9.0f} steps/s (median of {rounds}), "
            f"{statistics.median(ratios):5.2f}x {base} (rounds {', '.join(f'{r:.2f}' for r in ratios)})",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", default=",".join(DEFAULT_ENVS), help="comma-separated env ids")
    parser.add_argument("--algos", default="ppo,sac", help="comma-separated: ppo, sac, td3")
    parser.add_argument("--baseline", default="5ff5767", help="git commit whose hyperparameters are the baseline")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--rollouts", type=int, default=4, help="PPO: rollouts (n_envs * n_steps) per run")
    parser.add_argument("--off-policy-steps", type=int, default=8192, help="SAC/TD3: env steps per run")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default morphenv train's)")
    parser.add_argument("--torch-threads", default="", help="instead: the shipped configuration by torch threads (e.g. 1,2)")
    parser.add_argument("--n-envs", default="", help="instead: the shipped configuration by n_envs (e.g. 64,128,256)")
    args = parser.parse_args()
    envs = [e for e in args.envs.split(",") if e]
    for env_id in envs:
        if env_id not in ENV_IDS:
            raise SystemExit(f"unknown env id {env_id!r}: one of {', '.join(ENV_IDS)}")
    with tempfile.TemporaryDirectory() as tmp:
        for algo in args.algos.split(","):
            for env_id in envs:
                if args.torch_threads or args.n_envs:
                    key, values = ("torch_threads", args.torch_threads) if args.torch_threads else ("n_envs", args.n_envs)
                    contenders = {f"shipped, {key} {v}": functools.partial(run, env_id, algo, None, args, **{key: int(v)}) for v in values.split(",")}
                    compare(f"{env_id} {algo}, the shipped configuration by {key}", contenders, args.rounds)
                    continue
                old = baseline_file(args.baseline, algo, Path(tmp))
                old_entry, new_entry = entry(algo, env_id, old), entry(algo, env_id, None)
                envs = old_entry.get("n_envs", DEFAULT_N_ENVS), new_entry.get("n_envs", DEFAULT_N_ENVS)
                line = f"{env_id} {algo}: {args.baseline} (n_envs {envs[0]}) against shipped (n_envs {envs[1]})"
                if algo != "ppo":
                    ratios = gradient_ratio(old_entry), gradient_ratio(new_entry)
                    line += f"; gradient steps per env step {ratios[0]} and {ratios[1]}"
                    if ratios[0] != ratios[1]:
                        line += " (NOT the same: not a like-for-like speed-up)"
                contenders = {args.baseline: functools.partial(run, env_id, algo, old, args), "shipped": functools.partial(run, env_id, algo, None, args)}
                compare(line, contenders, args.rounds)


if __name__ == "__main__":
    main()
