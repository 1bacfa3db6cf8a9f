"""``morphenv.simulate``: one closed-loop run of a scenario, in Rust, returned as a Trajectory."""

from __future__ import annotations

import contextlib
import secrets
from collections.abc import Iterator, Mapping
from typing import Any

from morphenv import _core, conditions
from morphenv import gains as gains_module
from morphenv._checks import check_choice, check_int
from morphenv.errors import ParameterError
from morphenv.schema import field_line, fields
from morphenv.trajectory import Trajectory

SCENARIOS = ("paper", "random")
CASES = (1, 2)
CONTROLLERS = tuple(gains_module.CONTROLLERS)

#: Keyword overrides accepted by :func:`simulate`, with their meaning, unit, range and default,
#: rendered from the core's schema (``morphenv.schema.fields("run option")``), plus
#: ``sensor_noise``, a shorthand for the two noise fields.
OVERRIDES: dict[str, str] = {
    **{name: field_line(f) for name, f in fields("run option").items()},
    "sensor_noise": "``sensor_noise``: shorthand for ``sensor_angle_std`` (a float) or ``(sensor_angle_std, sensor_rate_std)`` (a pair)",
}
OVERRIDES["gains"] = (
    "``gains``: the controllers' gains: a GainSet, a gains file's content, a gains table "
    "{loop: {channel: {gain: value}}} overriding the paper's, a preset name or a gains file path "
    "(see morphenv.gains)"
)


def resolve_seed(seed: Any) -> int:
    """``None`` draws a fresh seed (recorded in ``meta`` so the run can be repeated)."""
    if seed is None:
        return secrets.randbits(63)
    return check_int("seed", seed, 0, 2**64 - 1)


def split_sensor_noise(noise: Any) -> dict[str, Any]:
    """The ``sensor_noise`` shorthand as the core's two fields: a float is the angle noise std
    (rad), a pair ``(angle std rad, rate std rad/s)`` both."""
    if isinstance(noise, (tuple, list)):
        if len(noise) != 2:
            raise ParameterError(f"sensor_noise must be a float or (angle_std, rate_std), got {noise!r}", name="sensor_noise")
        return {"sensor_angle_std": noise[0], "sensor_rate_std": noise[1]}
    return {"sensor_angle_std": noise}


@contextlib.contextmanager
def shorthand_names(given: Mapping[str, Any]) -> Iterator[None]:
    """Re-raises a core refusal of a field set through the ``sensor_noise`` shorthand under the
    name the caller used (``sensor_noise``, ``sensor_noise[1]``)."""
    try:
        yield
    except ParameterError as exc:
        if "sensor_noise" not in given or exc.name not in ("sensor_angle_std", "sensor_rate_std"):
            raise
        pair = isinstance(given["sensor_noise"], (tuple, list))
        name = f"sensor_noise[{0 if exc.name == 'sensor_angle_std' else 1}]" if pair else "sensor_noise"
        raise ParameterError(str(exc).replace(exc.name, name, 1), name=name, valid=exc.valid) from None


def run_options(overrides: Mapping[str, Any], controller: str | None = None) -> dict[str, Any]:
    """``overrides`` as the core's run options (the core checks every type and range)."""
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise ParameterError(f"unknown override {unknown[0]!r}: valid overrides are {', '.join(OVERRIDES)}", name=unknown[0], valid=", ".join(OVERRIDES))
    options = dict(overrides)
    if "sensor_noise" in options:
        clash = [k for k in ("sensor_angle_std", "sensor_rate_std") if k in options]
        if clash:
            raise ParameterError(f"sensor_noise and {clash[0]} set the same thing: give one", name="sensor_noise")
        options.update(split_sensor_noise(options.pop("sensor_noise")))
    if "dispersion" in options:
        options["dispersion"] = conditions.resolve(options["dispersion"])
    for key in ("gains", "fault_gains"):
        if options.get(key) is not None:
            try:
                gain_set = gains_module.resolve(options[key])
                if controller is not None:
                    gain_set.attitude_loop_for(controller)
            except ParameterError as exc:
                if key == "gains":
                    raise
                # The same refusal as of gains=, under the name the caller used.
                text, inner = str(exc), (exc.name or "gains").removeprefix("gains").lstrip(".")
                text = "fault_" + text if text.startswith("gains") else f"fault_gains: {text}"
                raise ParameterError(text, name="fault_gains" + (f".{inner}" if inner else ""), valid=exc.valid) from exc
            options[key] = gain_set.table()
    return options


def simulate(scenario: str = "paper", case: int | None = None, controller: str = "mmfac", seed: int | None = None, **overrides: Any) -> Trajectory:
    """Runs one closed-loop episode in Rust and returns its :class:`~morphenv.trajectory.Trajectory`.

    Args:
        scenario: ``"paper"``: the paper's five phases A-E (36 s, morphing State I to II and back,
            attitude steps), its initial state (Table 2) and the ``paper-surrogate`` vehicle.
            ``"random"``: exactly the random scenario the envs draw when reset with ``seed``
            (``gym.make("morphenv/Torque-v2", scenario="random").reset(seed=seed)``: initial
            state, morphing, reference, disturbance and sensor-noise stream, default
            randomization ranges), ``steps`` long.
        case: ``1`` (no disturbance, the default) or ``2`` (the paper's eq. 43 disturbance
            torques); paper scenario only.
        controller: ``"mmfac"`` (the paper's method) or ``"pd-mfac"`` (its baseline), with the
            paper's gains (Tables 3-5) and the rudder MFAC loop.
        seed: paper scenario: seeds the sensor-noise stream (the paper scenario has no noise, so
            it only matters with ``sensor_noise``); random scenario: the reset seed the scenario
            and its noise stream are drawn from. ``None`` draws one and records it in
            ``traj.meta["seed"]``.
        **overrides: any of :data:`OVERRIDES`.

    Raises:
        ParameterError: (a ``ValueError``) for an unknown scenario, case, controller or override
            key, or any value outside its range; the message names it and what is valid.
    """
    check_choice("scenario", scenario, SCENARIOS)
    if scenario == "random" and case is not None:
        raise ParameterError('case applies only to scenario="paper"', name="case", valid='None with scenario="random"')
    case = 1 if case is None else check_choice("case", case, CASES)
    check_choice("controller", controller, CONTROLLERS)
    seed = resolve_seed(seed)
    options = run_options(overrides, controller)
    with shorthand_names(overrides):
        data, (ase, atae, tec), termination = _core.simulate(case, controller, seed, options, scenario)
    columns = dict(zip(_core.COLUMNS, data, strict=True))
    meta = {"scenario": scenario, "case": case if scenario == "paper" else None, "controller": controller, "seed": seed, "overrides": dict(overrides)}
    return Trajectory(columns=columns, indices={"ase": ase, "atae": atae, "tec": tec}, termination=termination, meta=meta)
