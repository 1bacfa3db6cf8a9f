"""One training-time evaluation (the paper's two cases and 5 validation episodes, one batch per set,
as ``morphenv train`` flies them) of a saved model, with the model's own ``predict`` and through
``fast_predictor``, alternating after a warm-up (docs/rl.md, "Evaluations"). The actions are the
same bit for bit (tests/test_train.py), so the episodes are too; only the time differs.

    taskset -c 0 python benchmarks/fast_predictor_speed.py                              # the Torque-v2 reference row's seed 0 (sbx)
    taskset -c 0 python benchmarks/fast_predictor_speed.py --model docs/results/ppo-residual/seed-0   # an SB3 one
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="docs/results/ppo-torque/seed-0", help="a run directory with model.zip (and vecnormalize.pkl)")
    parser.add_argument("--repeats", type=int, default=3, help="timed evaluations of each, after one warm-up of each")
    args = parser.parse_args()

    from morphenv.policies import resolve
    from morphenv.policies.sb3 import NormalizedObservations, fast_predictor
    from morphenv.rollout import eval_kwargs, evaluation_sets, rollout
    from morphenv.train import validation_suite

    loaded = resolve(args.model)  # [NormalizedObservations of] fast_predictor(the library's model)
    stats = loaded.policy.stats if isinstance(loaded.policy, NormalizedObservations) else None
    fast = loaded.policy.model if stats is not None else loaded.policy
    model = getattr(fast, "model", fast)  # the library's own model, unwrapped
    sets = evaluation_sets(eval_kwargs(loaded.env_id, loaded.env_kwargs), episodes=5, seed=validation_suite(5).seeds[0])

    def evaluate(policy):
        policy = policy if stats is None else NormalizedObservations(policy, stats)
        t0 = time.perf_counter()
        episodes = [rollout(policy, loaded.env_id, [(s["kwargs"], s["seeds"])], deterministic=True)[0] for s in sets]
        return time.perf_counter() - t0, sum(r["length"] for records in episodes for r in records)

    contenders = {"predict": model, "fast_predictor": fast_predictor(model)}
    for policy in contenders.values():
        evaluate(policy)  # warm-up: compilation, caches
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(args.repeats):
        for name, policy in contenders.items():
            seconds, steps = evaluate(policy)
            times[name].append(seconds)
    for name, seconds in times.items():
        print(f"{name:<15} {', '.join(f'{s:.2f}' for s in seconds)} s an evaluation ({steps} episode steps)")
    print(f"fast_predictor / predict: {min(times['fast_predictor']) / min(times['predict']):.2f} (best of each)")


if __name__ == "__main__":
    main()
