"""Backends of :func:`morphenv.evaluate_gains` and ``evaluate_runs`` beyond this machine's
threads (:class:`morphenv.evaluation.LocalBackend`), and :func:`resolve_backend`, the one place a
backend is made from how a user names it.

- :class:`RayBackend` (:mod:`morphenv.backends.ray`): chunks of episodes as Ray tasks on a local
  or remote Ray cluster; needs the ``distributed`` extra (``ray[default]``).

Importing this package does not import Ray; the first use of ``RayBackend`` does.
"""

from __future__ import annotations

from typing import Any

from morphenv.errors import ParameterError

__all__ = ["BACKEND_NAMES", "RayBackend", "resolve_backend"]

#: The names a backend may be given by (besides a backend object).
BACKEND_NAMES = ("local", "ray")


def resolve_backend(backend: Any = None, address: str | None = None, *, needs: str = "run") -> Any:
    """The backend ``backend`` names, as the evaluators take it (one resolver for every way a
    user names one, as Optuna's ``get_storage`` is for storages):

    - ``None`` or ``"local"``: None, the evaluators' own :class:`~morphenv.evaluation.LocalBackend`
      (this machine's threads); ``address`` is refused;
    - ``"ray"``: :class:`RayBackend` ``(address)`` (``None``: a local Ray instance), connected now,
      so that a missing Ray or an unreachable address is refused before any work or file;
    - an object with the method ``needs`` (``"run"`` for ``evaluate_gains``, ``"run_many"`` for
      ``evaluate_runs``): itself.

    Anything else is refused naming ``backend`` and what is accepted.
    """
    if backend is None or backend == "local":
        if address is not None:
            raise ParameterError("address: only with backend 'ray'", name="address")
        return None
    if backend == "ray":
        from morphenv.backends.ray import RayBackend

        try:
            return RayBackend(address).connect()
        except ImportError as exc:
            raise ParameterError(f"backend 'ray' unavailable: {exc} (pip install 'morphenv[distributed]')", name="backend") from exc
    if hasattr(backend, needs):
        return backend
    valid = ", ".join(map(repr, BACKEND_NAMES))
    raise ParameterError(f"unknown backend {backend!r}: valid backends are {valid} or an object with {needs}", name="backend", valid=", ".join(BACKEND_NAMES))


def __getattr__(name: str) -> Any:
    if name == "RayBackend":
        from morphenv.backends.ray import RayBackend

        return RayBackend
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
