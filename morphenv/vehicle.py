"""The vehicle's uncertain quantities: :data:`PARAMETERS`, the names ``vehicle_scale=`` takes
(``morphenv.simulate``, every env, dispersion specs), each a multiplicative factor on the
nominal ``paper-surrogate`` (1.0), applied afresh to the nominal vehicle at every reset.

The names, meanings and ranges are the core's (``morphenv.schema.fields("vehicle_scale")``); the
nominal values are ``morphenv.schema.fields("vehicle")`` (docs/vehicle.md explains them).
"""

from __future__ import annotations

from morphenv.schema import fields

__all__ = ["PARAMETERS"]

#: ``{name: meaning}`` of every quantity ``vehicle_scale`` scales, in the core's order.
PARAMETERS: dict[str, str] = {name: f["doc"] for name, f in fields("vehicle_scale").items()}
