"""How far the adaptive observation's estimates move when a channel loses control effectiveness:
the signal an adaptive agent has to infer the fault from (docs/rl.md, "The observation (v3)").

    python benchmarks/estimate_response.py [--scale 0.5] [--scenario paper] [--seeds 1]

MMFAC flies (``morphenv/Residual-v3``, zero residual) each episode once nominal and once with
``vehicle_scale`` ``C_l_delta``, ``C_n_delta`` or ``C_m_delta`` (roll, yaw, pitch) at ``--scale``;
the table gives the mean over the episode's second half of the observed rudder-loop estimates
(``rudder_estimate_*``, 1 = the initial estimate) and MMFAC's (``mmfac_estimate_*``), averaged
over the seeds.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import morphenv  # noqa: F401  (registers the ids)
from morphenv.envs import OBS_DIM, env_info

ENV_ID = "morphenv/Residual-v3"
CHANNELS = ("roll", "yaw", "pitch")
SCALES = ("C_l_delta", "C_n_delta", "C_m_delta")


def second_half(seed: int, scenario: str, vehicle_scale: dict[str, float]) -> np.ndarray:
    env = gym.make(ENV_ID, scenario=scenario, vehicle_scale=vehicle_scale)
    env.reset(seed=seed)
    values = []
    while True:
        obs, _, terminated, truncated, _ = env.step(np.zeros(3))
        values.append(obs[OBS_DIM : OBS_DIM + 6])
        if terminated or truncated:
            break
    return np.mean(values[len(values) // 2 :], axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=0.5)
    parser.add_argument("--scenario", choices=("paper", "random"), default="paper")
    parser.add_argument("--seeds", type=int, default=1)
    args = parser.parse_args()
    names = env_info(ENV_ID)["obs_names"][OBS_DIM : OBS_DIM + 6]
    rows = {"nominal": {}}
    rows.update({f"{s} x{args.scale:g}": {s: args.scale} for s in SCALES})
    print(f"{ENV_ID}, scenario={args.scenario}, seeds 0-{args.seeds - 1}: second-half means")
    print(f"{'vehicle':<18}" + "".join(f"{n:>24}" for n in names))
    for label, scale in rows.items():
        mean = np.mean([second_half(seed, args.scenario, scale) for seed in range(args.seeds)], axis=0)
        print(f"{label:<18}" + "".join(f"{v:>24.4f}" for v in mean))


if __name__ == "__main__":
    main()
