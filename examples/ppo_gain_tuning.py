"""PPO tunes MMFAC's gains on line while MMFAC flies the morphing vehicle (morphenv/GainTuning-v2).

    pip install 'morphenv[sb3]'
    python examples/ppo_gain_tuning.py            # 200k steps, a few minutes on a laptop CPU

The same run from the command line: morphenv train --env morphenv/GainTuning-v2 --algo ppo
--timesteps 200000 --n-envs 8 --seed 0 --out runs/ppo_gain_tuning
"""

import sys

from stable_baselines3 import PPO

from morphenv.report import format_report
from morphenv.rollout import evaluate
from morphenv.sb3 import MorphVecEnv

timesteps = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000

# 8 randomised scenarios stepped together in Rust; sub-env i is seeded 0 + i.
env = MorphVecEnv("morphenv/GainTuning-v2", n_envs=8, seed=0)
model = PPO("MlpPolicy", env, n_steps=256, batch_size=256, seed=0, device="cpu", verbose=1)
model.learn(total_timesteps=timesteps)
model.save("ppo_gain_tuning.zip")

# The paper's two cases and 20 held-out random scenarios, beside MMFAC and PD-MFAC.
print(format_report(evaluate(model, env_id="morphenv/GainTuning-v2")))
