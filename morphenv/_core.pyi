"""Type stubs of morphenv._core, the Rust extension. Every name here is documented; the Python
modules (morphenv.control, morphenv.simulation) are the public face.

The classes are PyO3 classes: built by ``__new__`` (there is no ``__init__`` to override) and final
(Python cannot subclass them); their attributes are read-only properties. ``python -m mypy.stubtest
morphenv._core`` (``make lint``) checks this file against the built extension."""

from typing import Any, final

import numpy as np
import numpy.typing as npt

#: Trajectory column names, in order (see morphenv.trajectory.COLUMN_DOCS for units):
#: t, V, alpha, beta, x, y, z, omega_x, omega_y, omega_z, gamma, psi, phi, gamma_ref, psi_ref,
#: phi_ref, delta_x, delta_y, delta_z, M_cmd_x, M_cmd_y, M_cmd_z, M_x, M_y, M_z, d_x, d_y, d_z,
#: span, J_x, J_y, J_z, q, mach.
COLUMNS: list[str]
#: State vector order: V, alpha, beta, x, y, z, omega_x, omega_y, omega_z, gamma, psi, phi.
STATE_NAMES: list[str]
#: RK4 substeps per 0.01 s control step by default.
DEFAULT_SUBSTEPS: int
#: Most control steps of a run or an episode (10**6: a recorded run's trajectory stays under 272 MB).
MAX_STEPS: int
#: Most RK4 substeps per control step.
MAX_SUBSTEPS: int
#: Longest measurement delay, control steps.
MAX_DELAY_STEPS: int
#: The attitude controllers' torque limit kappa, N m (the paper's).
TORQUE_LIMIT: float
#: The control step T, s (the paper's).
CONTROL_STEP: float
#: Channel names in body-axis order (x, y, z): roll, yaw, pitch.
CHANNELS: list[str]
#: Gain loops, as gains files spell them: mmfac, pd-mfac, rudder.
GAIN_LOOPS: list[str]
#: Every config's fields by config name ("env config", "run option", "randomization",
#: "reward_weights", "gains", "mmfac gains by channel", ...): dicts with name, doc, unit, type,
#: optional, valid, choices, table and default. morphenv.schema reads them.
SCHEMAS: dict[str, list[dict[str, Any]]]
#: The dispersible quantities (run options): dicts with name, nominal, valid, unit, integer, doc.
CONDITION_QUANTITIES: list[dict[str, Any]]
#: The named dispersions' specs ("none", "default-v0"), as spec dicts.
DISPERSIONS: dict[str, dict[str, Any]]
#: The fault entries a dispersion spec may hold besides the quantities.
FAULTS: list[str]
#: The faults' parameter ranges, in words.
FAULT_RANGES: dict[str, str]
__version__: str

__all__ = [
    "Mmfac",
    "PdMfac",
    "CfdlMfac",
    "RudderMfac",
    "Env",
    "EnvBatch",
    "OBS_NAMES",
    "OBS_DIM",
    "OBS_CLIP",
    "MAX_HISTORY",
    "OBS_SCALES",
    "GAIN_TUNING_SPANS",
    "MAX_NUM_ENVS",
    "TERMINATION_NAMES",
    "FAILURE_TERMINATIONS",
    "SCHEMAS",
    "CHANNELS",
    "GAIN_LOOPS",
    "gain_set",
    "env_info",
    "simulate",
    "integrate_open_loop",
    "evaluate_gains",
    "evaluate_runs",
    "scenario_fingerprint",
    "dispersion_spec",
    "scenario_conditions",
    "CONDITION_QUANTITIES",
    "DISPERSIONS",
    "FAULTS",
    "FAULT_RANGES",
    "COLUMNS",
    "STATE_NAMES",
    "DEFAULT_SUBSTEPS",
    "TORQUE_LIMIT",
    "DIVERGENCE_LIMITS",
    "CONTROL_STEP",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "MAX_DELAY_STEPS",
    "__version__",
]

def gain_set(overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The paper's gains with ``overrides`` ({loop: {channel: {gain: value}}}, any subset), validated:
    the whole table. ParameterError names a bad gain as loop.channel.name."""

@final
class Mmfac:
    """MMFAC, one channel: ``u = phi_hat (rho1 (x2d - x2) + rho2 (x2*(k+1) - x2)) / (lam + phi_hat^2)``
    saturated to ``u_max``, with ``x2d = (x1*(k+1) - x1) / dt``.

    eta in (0, 1], mu > 0, rho1 and rho2 in (0, 1], lam > 0, phi_init > eps, u_max > 0 (N m),
    dt > 0 (s), eps >= 0."""

    def __new__(
        cls,
        eta: float,
        mu: float,
        rho1: float,
        rho2: float,
        lam: float,
        phi_init: float,
        u_max: float | None = None,
        dt: float | None = None,
        eps: float | None = None,
    ) -> Mmfac:
        """None: the paper's torque limit (TORQUE_LIMIT), control step (CONTROL_STEP), eps 1e-10."""
    @staticmethod
    def paper(channel: str) -> Mmfac:
        """Table 3 gains for "pitch", "yaw" or "roll"."""
    def step(self, x1: float, x2: float, x1_ref_next: float, x2_ref_next: float) -> float:
        """Torque (N m) from angle x1 (rad), its rate x2 (rad/s) and the references at k+1."""
    @property
    def phi_hat(self) -> float:
        """Current pseudo-partial-derivative estimate."""
    @property
    def params(self) -> dict[str, float]: ...
    def reset(self) -> None:
        """Back to the start-up state (phi_hat = phi_init, no history)."""

@final
class PdMfac:
    """PD-MFAC, one channel. eta in (0, 1], mu > 0, rho in (0, 1], lam > 0, k_y >= 0, k_dy >= 0,
    |xi_init| > eps, u_max > 0 (N m), dt > 0 (s), eps >= 0 (default 1e-4: see docs/model.md#112-pd-mfac)."""

    def __new__(
        cls,
        eta: float,
        mu: float,
        rho: float,
        lam: float,
        k_y: float,
        k_dy: float,
        xi_init: float,
        u_max: float | None = None,
        dt: float | None = None,
        eps: float | None = None,
    ) -> PdMfac:
        """None: the paper's torque limit (TORQUE_LIMIT), control step (CONTROL_STEP), eps 1e-4."""
    @staticmethod
    def paper(channel: str) -> PdMfac:
        """Table 5 gains for "pitch", "yaw" or "roll"."""
    def step(self, y: float, y_ref_next: float) -> float:
        """Torque (N m) from angle y (rad) and the reference at k+1."""
    @property
    def xi_hat(self) -> float: ...
    @property
    def params(self) -> dict[str, float]: ...
    def reset(self) -> None: ...

@final
class CfdlMfac:
    """CFDL-MFAC: ``u(k) = u(k-1) + rho phi_hat (y*(k+1) - y(k)) / (lam + phi_hat^2)``.
    eta in (0, 1], mu > 0, rho in (0, 1], lam > 0, |phi_init| > eps, u_max > 0 or None (no limit)."""

    def __new__(
        cls,
        eta: float,
        mu: float,
        rho: float,
        lam: float,
        phi_init: float,
        eps: float | None = None,
        u_max: float | None = None,
    ) -> CfdlMfac: ...
    def step(self, y: float, y_ref_next: float) -> float: ...
    @property
    def phi_hat(self) -> float: ...
    @property
    def params(self) -> dict[str, float]: ...
    def reset(self) -> None: ...

@final
class RudderMfac:
    """Rudder loop: ``delta(k) = delta(k-1) - rho phi_c e_M / (lam + phi_c^2)``, ``e_M = torque_cmd - torque``.
    eta in (0, 1], mu > 0, rho in (0, 1], lam > 0, phi_init > eps (N m/rad), delta_max > 0 (rad) or None."""

    def __new__(
        cls,
        eta: float,
        mu: float,
        rho: float,
        lam: float,
        phi_init: float,
        eps: float | None = None,
        delta_max: float | None = None,
    ) -> RudderMfac: ...
    @staticmethod
    def paper(channel: str) -> RudderMfac:
        """Table 4 gains for "pitch", "yaw" or "roll", delta_max = 0.52 rad."""
    def step(self, torque: float, torque_cmd: float) -> float:
        """Deflection (rad) from the measured and the commanded moment (N m)."""
    @property
    def phi_hat(self) -> float: ...
    @property
    def params(self) -> dict[str, float]: ...
    def reset(self) -> None: ...

def simulate(
    case: int, controller: str, seed: int, options: dict[str, Any] | None, scenario: str = "paper"
) -> tuple[npt.NDArray[np.float64], tuple[float, float, float], str]:
    """One closed-loop run, GIL released: the paper's Case ``case`` (noise seeded ``seed``) or, with
    ``scenario="random"``, the random scenario an env's reset with ``seed`` draws. ``options``:
    fields of SCHEMAS["run option"] (morphenv.simulation.run_options builds them). Returns
    ``(data (len(COLUMNS), rows), (ase, atae, tec), termination)``."""

def evaluate_gains(
    controller: str,
    gain_sets: list[Any],
    scenarios: list[tuple[str, int, int]],
    options: dict[str, Any] | None = None,
    threads: int = 0,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8], npt.NDArray[np.uint64]]:
    """Every gain table (overriding the paper's) flown on every scenario ``(kind, case, seed)``
    across ``threads`` threads (0: one per core), GIL released, indices only. Returns
    ``(indices (G, S, 3), termination codes (G, S), control steps flown (G, S))``; Ctrl-C raises
    KeyboardInterrupt between episodes; the options' ``fault_gains`` (if any) follow every gain
    set. morphenv.evaluate_gains wraps it."""

def evaluate_runs(
    controller: str,
    runs: list[tuple[tuple[str, int, int], dict[str, Any] | None]],
    threads: int = 0,
    record_every: int = 0,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8], npt.NDArray[np.uint64], npt.NDArray[np.float64], npt.NDArray[np.float32] | None]:
    """Every run ``((kind, case, seed), run options)`` flown with its own options, GIL released.
    Returns ``(indices (R, 3), termination codes (R,), steps (R,), peak |attitude error| (R, 3),
    errors (R, T, 3) float32 every ``record_every`` steps or None)``. morphenv.evaluation.evaluate_runs wraps it."""

def scenario_fingerprint(scenario: tuple[str, int, int], options: dict[str, Any] | None = None) -> int:
    """A 64-bit digest of the scenario ``(kind, case, seed)`` with the run ``options``: its initial
    state, sensors, actuator and, every control step, span, disturbance and reference; and, with a
    dispersion, the conditions drawn (faults included)."""

def dispersion_spec(spec: Any) -> Any:
    """``spec`` (a dispersion's name or spec dict) checked by the core and returned as a spec dict
    (a named one's table); ParameterError naming a bad entry and its valid range."""

def scenario_conditions(scenario: tuple[str, int, int], options: dict[str, Any] | None = None) -> Any:
    """The hidden conditions the scenario ``(kind, case, seed)`` draws with the run ``options``
    (a dict; None without a dispersion): exactly those simulate and evaluate_gains fly."""

def integrate_open_loop(case: int, deflections: npt.NDArray[np.float64], substeps: int | None = None) -> npt.NDArray[np.float64]:
    """The paper plant with ``deflections`` ``(N, 3)`` (rad, x/y/z) held per step, no controllers:
    the states ``(N + 1, 12)`` in STATE_NAMES order."""

#: The blind frame's observation names in order (v2's whole observation; see morphenv.envs.MorphEnv for
#: the table and scales, and env_info(config)["obs_names"] for any config's).
OBS_NAMES: list[str]
OBS_DIM: int
#: Every observation value is clipped to [-OBS_CLIP, OBS_CLIP].
OBS_CLIP: float
#: Most frames an env config's ``history`` stacks.
MAX_HISTORY: int
#: What the observation divides by: error (rad), rate (rad/s), ref_rate (rad/s), morph_rate (1/s).
OBS_SCALES: dict[str, float]
#: GainTuning's action per channel, in order: (MMFAC gain, span); value a sets gain = base * span**a.
GAIN_TUNING_SPANS: list[tuple[str, float]]
#: Most sub-envs of an EnvBatch.
MAX_NUM_ENVS: int
#: Termination reasons, indexed by EnvBatch.termination_codes(): "none" (the run reached its end)
#: first, then the divergence limits.
TERMINATION_NAMES: list[str]
#: The reasons that make a run a failure (the core's one definition: a divergence limit ended it).
FAILURE_TERMINATIONS: list[str]

def env_info(config: dict[str, Any] | None = None) -> dict[str, Any]:
    """What an Env config (fields of SCHEMAS["env config"]) means, without building an env:
    config (every field), act_dim, action_names, obs_dim, obs_names (oldest frame first, an older
    frame's names suffixed @t-j), frame_dim, episode_control_steps, control_steps_per_env_step,
    env_steps_per_episode."""

@final
class Env:
    """One RL environment (kind torque, gain_tuning or residual); see morphenv.envs for the spec.
    ``config``: fields of SCHEMAS["env config"]. Bad config keys or values raise ParameterError
    naming them; a step before reset or after the end raises StateError."""

    def __new__(cls, config: dict[str, Any] | None = None) -> Env: ...
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]:
        """Starts an episode; a seed reseeds the episode stream, None continues it. Returns (obs_dim,)."""
    def step(self, action: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """(obs, reward, terminated, truncated, info); info has "termination" and, at the end,
        "ase", "atae", "tec". A NaN/inf or wrong-shaped action raises ParameterError, no change."""
    def observe(self) -> npt.NDArray[np.float32]: ...
    def conditions(self) -> Any:
        """The current episode's hidden conditions (a dict; None without a dispersion)."""
    def snapshot(self) -> dict[str, Any]:
        """t, state, attitude, reference, deflection, torque_command, span: for rendering."""
    def episode_stream_state(self) -> tuple[int, int, int, int]:
        """The episode stream just before this episode was drawn (for pickling)."""
    def reset_from_stream_state(self, state: tuple[int, int, int, int]) -> npt.NDArray[np.float32]:
        """Restarts the episode episode_stream_state() described."""
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def indices(self) -> dict[str, float]: ...
    @property
    def time(self) -> float: ...
    @property
    def step_index(self) -> int: ...
    @property
    def episode_steps(self) -> int:
        """Env steps of an episode that runs to its end (max_episode_steps included)."""
    @property
    def episode_control_steps(self) -> int:
        """Control steps of the current episode's scenario."""
    @property
    def episode_seed(self) -> int: ...
    @property
    def episode_return(self) -> float: ...
    @property
    def needs_reset(self) -> bool: ...
    @property
    def kind(self) -> str: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def torque_limit(self) -> tuple[float, float, float]: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class EnvBatch:
    """num_envs Envs stepped together in Rust (GIL released, a persistent thread pool, results
    identical for any thread count); autoreset "next_step" or "same_step". Sub-env i of a batch
    reset with seed s follows an Env reset with s + i."""

    def __new__(cls, config: dict[str, Any] | None = None, num_envs: int = 1, threads: int = 0, autoreset: str = "next_step") -> EnvBatch: ...
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]:
        """(num_envs, obs_dim) first observations."""
    def reset_each(self, seeds: list[int]) -> npt.NDArray[np.float32]:
        """Resets sub-env i with seeds[i]."""
    def step(self, actions: npt.ArrayLike) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """(obs, rewards, terminated, truncated) for actions (num_envs, act_dim). A NaN anywhere or a
        wrong shape raises ParameterError and no env moves."""
    def final_observations(self) -> npt.NDArray[np.float32]:
        """same_step: the last observation of the episodes that ended at this step."""
    def has_final(self) -> npt.NDArray[np.bool_]: ...
    def episode_indices(self) -> npt.NDArray[np.float64]:
        """(num_envs, 3) ASE, ATAE, TEC of each env's last finished episode (NaN before one)."""
    def attitude_errors(self) -> npt.NDArray[np.float64]:
        """(num_envs, 3) true attitude error (reference - attitude, rad) of each env at its next step."""
    def episode_returns(self) -> npt.NDArray[np.float64]: ...
    def conditions(self) -> list[Any]:
        """Each sub-env's current episode's hidden conditions (dicts; None without a dispersion)."""
    def episode_lengths(self) -> npt.NDArray[np.uint64]: ...
    def episode_seeds(self) -> npt.NDArray[np.uint64]: ...
    def terminations(self) -> list[str]:
        """Reasons for the envs that ended at this step, in index order."""
    def termination_codes(self) -> npt.NDArray[np.uint8]: ...
    def next_step_info(self) -> dict[str, npt.NDArray[Any]]:
        """``next_step`` only: the last step's info as Gymnasium's SyncVectorEnv gives it."""
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def act_dim(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def autoreset(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def episode_steps(self) -> int: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def config(self) -> dict[str, Any]: ...

#: The default divergence limits (rad, rad/s, m): alpha_max, beta_max, psi_max, altitude_min,
#: altitude_max, attitude_error_max, body_rate_max. A run past any of them has failed.
DIVERGENCE_LIMITS: dict[str, float]
