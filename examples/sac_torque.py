"""SAC commands the three torques directly (morphenv/Torque-v2); the rudder MFAC loop realises them.

    pip install 'morphenv[sb3]'
    python examples/sac_torque.py                 # 100k steps

The same run from the command line: morphenv train --env morphenv/Torque-v2 --algo sac
--timesteps 100000 --n-envs 4 --seed 0 --out runs/sac_torque
"""

import sys

import gymnasium as gym
from stable_baselines3 import SAC

import morphenv  # noqa: F401  (registers the morphenv/ ids)
from morphenv.report import format_report
from morphenv.rollout import evaluate

timesteps = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000

# One env through gym.make works as with any Gymnasium env (SB3 wraps it in Monitor + DummyVecEnv);
# morphenv.sb3.MorphVecEnv("morphenv/Torque-v2", n_envs=4, seed=0) steps several in Rust instead.
env = gym.make("morphenv/Torque-v2")
model = SAC("MlpPolicy", env, learning_starts=1_000, seed=0, device="cpu", verbose=1)
model.learn(total_timesteps=timesteps)
model.save("sac_torque.zip")

print(format_report(evaluate(model, env_id="morphenv/Torque-v2")))
