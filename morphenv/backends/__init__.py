"""Backends of :func:`morphenv.evaluate_gains` and ``evaluate_runs`` beyond this machine's
threads (:class:`morphenv.evaluation.LocalBackend`).

- :class:`RayBackend` (:mod:`morphenv.backends.ray`): chunks of episodes as Ray tasks on a local
  or remote Ray cluster; needs the ``distributed`` extra (``ray[default]``).

Importing this package does not import Ray; the first use of ``RayBackend`` does.
"""

from __future__ import annotations

from typing import Any

__all__ = ["RayBackend"]


def __getattr__(name: str) -> Any:
    if name == "RayBackend":
        from morphenv.backends.ray import RayBackend

        return RayBackend
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
