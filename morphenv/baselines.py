"""The paper's controllers as policies of ``morphenv/Torque-v2``, flying from its observations alone.

:class:`MmfacPolicy` (the paper's method) and :class:`PdMfacPolicy` (its baseline) have
stable-baselines3's ``predict(observation, state=None, episode_start=None, deterministic=False)``
signature, so one harness (:mod:`morphenv.rollout`, SB3's ``evaluate_policy``) scores them and
learned agents alike:

>>> import gymnasium as gym, morphenv
>>> from morphenv.baselines import MmfacPolicy
>>> env = gym.make("morphenv/Torque-v2", scenario="paper", case=1).unwrapped
>>> policy = MmfacPolicy()
>>> obs, _ = env.reset(seed=0)
>>> action, _ = policy.predict(obs, episode_start=True)

They run one controller triple (roll, yaw, pitch; the paper's gains unless ``gains=`` names others:
any form :mod:`morphenv.gains` takes, e.g. a tuned gains file) per env of the batch they are given. The controllers keep history (the
previous input and output, the pseudo-gradient estimate), so call ``predict`` once per env step, in
order, and pass ``episode_start`` (True for an env whose episode just began, as SB3 does) to reset
that env's controllers. ``state`` is returned as ``None``: the history lives in the policy.

How the observation maps onto the controllers' inputs (obs layout: :class:`morphenv.envs.MorphEnv`;
``e`` = ``obs[0:3] * 0.1`` = ``ref(k+1) - x1(k)``, ``x2`` = ``obs[3:6] * 0.5``):

- MMFAC uses the angle only through ``x1_ref_next - x1`` and the rate ``x2`` itself, so
  ``x1 = -e``, ``x1_ref_next = 0``, ``x2_ref_next = 0`` (what ``morphenv.simulate`` passes too) is
  exact: the policy reproduces ``morphenv.simulate(case, "mmfac")`` up to the float32 rounding of
  the observation (measured: 2e-9 relative on the paper's indices, 3e-7 on randomised scenarios).
  With a measurement or input delay the closed loop amplifies that rounding instead: at
  ``delay_steps=2`` a 1e-12 rad change of the measured angles moves MMFAC's TEC by 19 % in
  ``simulate`` itself, so the policy and ``simulate`` then agree only statistically (TEC to a
  few percent on one scenario), not run by run.
- PD-MFAC also uses ``dy = y(k) - y(k-1)``, the angle's increment, which the error alone does not
  give when the reference steps. The policy reconstructs the angle: ``dy = dref - (e(k) - e(k-1))``
  with ``dref = obs[6:9] * 0.1 * T`` (``T`` = 0.01 s), exact while the reference rate observation
  is inside its clip range; on a step too large for it (``|obs[6+c]| = 10``, e.g. the paper's 5
  deg steps) ``dy`` is the trapezoidal integral of the measured rates, ``(x2(k) + x2(k-1)) T / 2``.
  PD-MFAC on this plant amplifies rounding-level differences (README: a 1e-15 change moves its
  ATAE by ~1e-3), so the policy agrees with ``morphenv.simulate(case, "pd-mfac")`` to ~1e-3 on
  the paper's indices (measured: 0.14 % on ATAE, 0.05 % on TEC), not bit for bit; fed the exact
  reference instead of the reconstruction, the float32 observation alone gives 0.13 %. Feeding
  ``y = -e`` (no reconstruction) would put every reference step into ``dy`` as a jump and kick
  the derivative terms: ATAE off by ~18 %.

Observation values are clipped to +-10 (errors beyond 1 rad, rates beyond 5 rad/s), which only
matters for runs that are diverging anyway. The action is the torque command in body-axis order
(roll, yaw, pitch) over the 200 N m torque limit, float32.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from morphenv import _core
from morphenv import gains as gains_module
from morphenv._checks import check_choice
from morphenv.control import Mmfac, PdMfac
from morphenv.envs import OBS_CLIP, OBS_DIM
from morphenv.errors import ParameterError

__all__ = ["BASELINES", "ControllerPolicy", "MmfacPolicy", "PdMfacPolicy", "make_baseline"]

#: Channels in the order of the observation's triplets and of the action (body axes x, y, z).
CHANNELS = gains_module.CHANNELS
#: Control step, s.
DT = _core.CONTROL_STEP
# The observation's scales (morphenv.envs.MorphEnv's table), from the core that applies them.
ERROR_SCALE: float = _core.OBS_SCALES["error"]
RATE_SCALE: float = _core.OBS_SCALES["rate"]
REFERENCE_RATE_SCALE: float = _core.OBS_SCALES["ref_rate"]


class ControllerPolicy:
    """One of the paper's controllers as a policy (``name``, ``gains``): batching, episode
    starts, the observation and action conventions."""

    env_id = "morphenv/Torque-v2"
    name = ""

    def __init__(self, gains: Any = None) -> None:
        self.gains = gains_module.resolve(gains)
        self.gains.attitude_loop_for(self.name)
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._torque_limit = _core.TORQUE_LIMIT
        self._controllers: list[list[Any]] = []

    def _new_controllers(self) -> list[Any]:
        raise NotImplementedError

    def _new_batch(self, n: int) -> None:
        self._controllers = [self._new_controllers() for _ in range(n)]

    def _reset_env(self, i: int) -> None:
        for c in self._controllers[i]:
            c.reset()

    def reset(self) -> None:
        """Forgets every env's history (the next ``predict`` starts fresh episodes)."""
        self._controllers = []

    @property
    def n_envs(self) -> int:
        """Number of envs the policy holds controllers for (0 before the first ``predict``)."""
        return len(self._controllers)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | bool | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, None]:
        """The torque actions for ``observation`` (``(18,)`` or ``(n, 18)``): ``(3,)`` or ``(n, 3)``
        float32, and ``None`` for the state. ``episode_start`` (bool or ``(n,)`` bools) resets
        those envs' controllers first; a batch of a new size starts ``n`` fresh controller sets.
        ``state`` and ``deterministic`` are accepted for SB3's signature (the policy is
        deterministic)."""
        obs = np.asarray(observation)
        single = obs.ndim == 1
        obs = obs.reshape(1, -1) if single else obs
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM:
            raise ParameterError(f"observation must have shape ({OBS_DIM},) or (n, {OBS_DIM}), got {np.shape(observation)}")
        obs = obs.astype(np.float64)
        if not np.isfinite(obs).all():
            raise ParameterError("observation must be finite")
        n = obs.shape[0]
        if n != len(self._controllers):
            self._new_batch(n)
        if episode_start is not None:
            starts = np.broadcast_to(np.asarray(episode_start, dtype=bool), (n,))
            for i in np.flatnonzero(starts):
                self._reset_env(int(i))
        torque = self._torques(obs)  # (n, 3), body-axis order, N m
        actions = (torque / self._torque_limit).astype(np.float32)
        return (actions[0] if single else actions), None

    def _torques(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, observation: np.ndarray, episode_start: Any = None) -> np.ndarray:
        return self.predict(observation, episode_start=episode_start)[0]

    def __repr__(self) -> str:
        changed = self.gains.overrides()
        return f"{type(self).__name__}(gains={changed!r})" if changed else f"{type(self).__name__}()"


class MmfacPolicy(ControllerPolicy):
    """MMFAC (the paper's method, Table 3 gains) flying ``Torque-v2`` from its observations.

    Reproduces ``morphenv.simulate(case, "mmfac")`` on ``scenario="paper"`` up to float32
    observation rounding (see the module docs)."""

    name = "mmfac"

    def _new_controllers(self) -> list[Mmfac]:
        return [Mmfac(**self.gains["mmfac"][c], u_max=self._torque_limit, dt=DT) for c in CHANNELS]

    def _torques(self, obs: np.ndarray) -> np.ndarray:
        x1 = obs[:, 0:3] * -ERROR_SCALE  # relative to x1_ref_next = 0
        x2 = obs[:, 3:6] * RATE_SCALE
        out = np.empty((obs.shape[0], 3))
        for i, triple in enumerate(self._controllers):
            a, b = x1[i].tolist(), x2[i].tolist()
            out[i] = [triple[c].step(a[c], b[c], 0.0, 0.0) for c in range(3)]
        return out


class PdMfacPolicy(ControllerPolicy):
    """PD-MFAC (the paper's baseline, Table 5 gains) flying ``Torque-v2`` from its observations.

    The angle increment PD-MFAC needs is reconstructed from the observation (see the module docs);
    agrees with ``morphenv.simulate(case, "pd-mfac")`` to ~1e-3 on the paper's indices."""

    name = "pd-mfac"

    def _new_controllers(self) -> list[PdMfac]:
        return [PdMfac(**self.gains["pd-mfac"][c], u_max=self._torque_limit, dt=DT) for c in CHANNELS]

    def _new_batch(self, n: int) -> None:
        super()._new_batch(n)
        self._y = np.zeros((n, 3))  # reconstructed angle, up to a per-env constant
        self._prev = np.full((n, 6), np.nan)  # previous (error, rate), rad and rad/s; NaN: none yet

    def _reset_env(self, i: int) -> None:
        super()._reset_env(i)
        self._y[i] = 0.0
        self._prev[i] = np.nan

    def _torques(self, obs: np.ndarray) -> np.ndarray:
        e = obs[:, 0:3] * ERROR_SCALE
        rate = obs[:, 3:6] * RATE_SCALE
        ref_rate = obs[:, 6:9]
        prev_e, prev_rate = self._prev[:, 0:3], self._prev[:, 3:6]
        exact = ref_rate * (REFERENCE_RATE_SCALE * DT) - (e - prev_e)
        trapezoid = 0.5 * (rate + prev_rate) * DT
        dy = np.where(np.abs(ref_rate) < OBS_CLIP, exact, trapezoid)
        started = ~np.isnan(prev_e[:, 0])
        self._y[started] += dy[started]
        self._prev[:, 0:3], self._prev[:, 3:6] = e, rate
        y, target = self._y, self._y + e
        out = np.empty((obs.shape[0], 3))
        for i, triple in enumerate(self._controllers):
            a, b = y[i].tolist(), target[i].tolist()
            out[i] = [triple[c].step(a[c], b[c]) for c in range(3)]
        return out


#: Baseline names (as ``morphenv score --policy`` takes them) and their classes.
BASELINES: dict[str, type[ControllerPolicy]] = {"mmfac": MmfacPolicy, "pd-mfac": PdMfacPolicy}

#: Display names, Table 6 style.
LABELS = {"mmfac": "MMFAC", "pd-mfac": "PD-MFAC"}


def make_baseline(name: str, gains: Any = None) -> ControllerPolicy:
    """A fresh :class:`MmfacPolicy` (``"mmfac"``) or :class:`PdMfacPolicy` (``"pd-mfac"``),
    flying ``gains`` (the paper's by default)."""
    return BASELINES[check_choice("baseline", name, BASELINES)](gains)
