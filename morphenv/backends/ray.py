"""A Ray cluster as the backend of ``evaluate_gains`` and ``evaluate_runs``.

>>> from morphenv.backends import RayBackend
>>> backend = RayBackend()                          # a local Ray instance, one worker per core
>>> res = morphenv.evaluate_gains("mmfac", [None], "val-v0", backend=backend)
>>> RayBackend(address="10.0.0.5:6379")             # the head of a running cluster (ray start --head)

The episodes of a call are cut into chunks of consecutive episodes, one Ray task each, every
task flying its chunk with the Rust core on one thread. An episode is a pure function of its
scenario, options and gains, so the numbers equal :class:`~morphenv.evaluation.LocalBackend`'s
bit for bit whatever the chunking, the scheduling or the node. Results are put back by chunk
index: a task whose worker process died is run again (``max_retries``) and its chunk counted
once. Every node needs the same morphenv version (checked by each task) and the same NumPy
major version; see docs/ray.md.
"""

from __future__ import annotations

import logging
import math
import re
import socket
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from morphenv import _core
from morphenv._checks import check_float, check_int
from morphenv.errors import MorphenvError, ParameterError

__all__ = ["RayBackend", "RayTaskFailed"]

ADDRESS_VALID = "None (start a local Ray instance), 'auto' (the cluster `ray start` made on this machine) or 'HOST:PORT' of a Ray head's GCS"


class RayTaskFailed(MorphenvError, RuntimeError):
    """A chunk of episodes could not be computed on the cluster: its worker died more often than
    ``max_retries`` allowed, or a node runs another morphenv version. Nothing was returned."""


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise ImportError(f"{exc}: the Ray backend needs Ray: pip install 'morphenv[distributed]' (ray[default]>=2.40,<3)") from exc
    return ray


def _host_port(address: str) -> tuple[str, int]:
    """``HOST:PORT`` (``[v6]:PORT`` too) of ``address``, or a ParameterError naming it."""
    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ParameterError(f"address {address!r} is not HOST:PORT: valid addresses are {ADDRESS_VALID}", name="address", valid=ADDRESS_VALID)
    return host, int(port)


def _refused(address: str, why: str) -> ParameterError:
    port = address.rpartition(":")[2]
    return ParameterError(
        f"address {address!r}: {why}; start a head with `ray start --head --port={port}`, or give no address (address=None, no --address) for a local instance",
        name="address",
        valid=ADDRESS_VALID,
    )


def _probe(address: str, timeout_s: float) -> None:
    """Refuses ``address`` within ``timeout_s`` unless a Ray GCS answers there: ``ray.init`` has
    no timeout of its own, and where something else listens it retries for a minute or more.
    A GCS answers the empty ``CheckAlive`` request (or refuses it for want of a token: still
    a GCS); anything else is not one."""
    host, port = _host_port(address)
    if address.startswith("ray://"):  # a Ray Client server, not a GCS: only ask that it listens
        try:
            with socket.create_connection((host, port), timeout=timeout_s):
                return
        except OSError as exc:
            raise _refused(address, f"nothing answers there within {timeout_s:g} s ({exc.strerror or exc})") from exc
    import grpc

    target = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
    with grpc.insecure_channel(target) as channel:
        check_alive = channel.unary_unary("/ray.rpc.NodeInfoGcsService/CheckAlive", request_serializer=bytes, response_deserializer=bytes)
        try:
            check_alive(b"", timeout=timeout_s)
        except grpc.RpcError as exc:
            code = exc.code()
            if code in (grpc.StatusCode.UNAUTHENTICATED, grpc.StatusCode.PERMISSION_DENIED):
                return
            if code == grpc.StatusCode.DEADLINE_EXCEEDED:
                raise _refused(address, f"no answer within {timeout_s:g} s") from None
            if code == grpc.StatusCode.UNAVAILABLE:
                raise _refused(address, f"no Ray head answers there ({exc.details()})") from None
            raise _refused(address, f"something answers there but it is not a Ray head's GCS ({code.name}: {exc.details()})") from None


# --------------------------------------------------------------------------------------------
# what a task runs (on a worker; module-level so Ray pickles them by reference)


def _flown(version: str, run):
    """``("ok", run())``, or why the worker refused: a refusal travels as plain data so its
    ``name`` and ``valid`` survive the trip (a pickled ParameterError loses them)."""
    if version != _core.__version__:
        return ("version", _core.__version__)
    try:
        return ("ok", run())
    except ParameterError as exc:
        return ("refused", str(exc), exc.name, exc.valid)


def _gains_chunk(version, controller, options, segments):
    """Episodes ``(table, scenario)`` for each ``(table, scenarios)`` of ``segments``, in order."""

    def run():
        parts = [_core.evaluate_gains(controller, [table], scenarios, options, 1) for table, scenarios in segments]
        return tuple(np.concatenate([np.asarray(p[k]).reshape((-1, 3) if k == 0 else (-1,)) for p in parts]) for k in range(3))

    return _flown(version, run)


def _runs_chunk(version, controller, runs_core, record_every, first):
    """Runs ``first..first + len(runs_core)``; a refusal names the run by its index in the call."""

    def run():
        try:
            return _core.evaluate_runs(controller, runs_core, 1, record_every)
        except ParameterError as exc:
            match = re.match(r"runs\[(\d+)\]", exc.name or "")
            if not match:
                raise
            local, call = match.group(0), f"runs[{first + int(match.group(1))}]"
            raise ParameterError(str(exc).replace(local, call, 1), name=call + exc.name[len(local) :], valid=exc.valid) from None

    return _flown(version, run)


# --------------------------------------------------------------------------------------------


class RayBackend:
    """Runs ``evaluate_gains`` batches and ``evaluate_runs`` studies as Ray tasks.

    Args:
        address: None starts a new local Ray instance (``ray.init(address="local",
            num_cpus=...)``), even where ``ray start`` runs on this machine; ``"auto"``
            joins the cluster ``ray start`` made on this machine; ``"HOST:PORT"`` the head at
            that address. If this process already called ``ray.init``, that connection is used.
        chunk: episodes per task at most (fewer when a batch is too small to keep every CPU
            of the cluster busy).
        num_cpus: CPUs of the local instance (None: every core); only with ``address=None``.
        max_retries: how often a task whose worker died is run again before the call fails.
        connect_timeout_s: how long an address may take to answer before it is refused.

    Raises:
        ParameterError: an argument out of range; on first use (:meth:`connect`), an
            ``address`` where no Ray head answers (named ``address``).
    """

    def __init__(
        self,
        address: str | None = None,
        chunk: int = 256,
        num_cpus: int | None = None,
        max_retries: int = 3,
        connect_timeout_s: float = 10,
    ) -> None:
        if address is not None and not isinstance(address, str):
            raise ParameterError(f"address: expected a string, got {type(address).__name__}", name="address", valid=ADDRESS_VALID)
        if address is not None and address != "auto":
            _host_port(address)
        self.address = address
        self.chunk = check_int("chunk", chunk, 1)
        if num_cpus is not None:
            num_cpus = check_int("num_cpus", num_cpus, 1)
            if address is not None:
                raise ParameterError("num_cpus: only for a local instance (address=None); a cluster's nodes declare their CPUs at ray start", name="num_cpus")
        self.num_cpus = num_cpus
        self.max_retries = check_int("max_retries", max_retries, 0)
        self.connect_timeout_s = check_float("connect_timeout_s", connect_timeout_s, 0.001, 3600)
        self._cpus = 0
        self._started = False
        self._tasks: dict[str, Any] = {}

    def __repr__(self) -> str:
        return f"RayBackend(address={self.address!r}, chunk={self.chunk}, num_cpus={self.num_cpus}, max_retries={self.max_retries})"

    # connection -----------------------------------------------------------------------------

    def connect(self) -> RayBackend:
        """Connects now (otherwise the first batch does); idempotent."""
        ray = _import_ray()
        if self.address not in (None, "auto"):
            _probe(self.address, self.connect_timeout_s)
        if not ray.is_initialized():
            try:
                if self.address is None:
                    # "local": a new instance even where `ray start` left one (or its stale address) behind
                    ray.init(address="local", num_cpus=self.num_cpus, include_dashboard=False, logging_level=logging.WARNING)
                else:
                    ray.init(address=self.address, logging_level=logging.WARNING)
            except ConnectionError as exc:
                raise ParameterError(f"address {self.address!r}: cannot join a Ray cluster there: {exc}", name="address", valid=ADDRESS_VALID) from exc
            self._started = True
        if not self._cpus:
            self._cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        if not self._tasks:
            options = {"max_retries": self.max_retries, "num_cpus": 1}
            self._tasks = {"gains": ray.remote(_gains_chunk).options(**options), "runs": ray.remote(_runs_chunk).options(**options)}
        return self

    def close(self) -> None:
        """Shuts Ray down in this process if :meth:`connect` started or joined it."""
        if self._started:
            _import_ray().shutdown()
            self._started = False
        self._tasks = {}
        self._cpus = 0

    def __enter__(self) -> RayBackend:
        return self.connect()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # the two batch methods of morphenv.evaluation.Backend -----------------------------------

    def _chunks(self, n: int) -> list[tuple[int, int]]:
        size = max(1, min(self.chunk, math.ceil(n / self._cpus)))
        return [(a, min(a + size, n)) for a in range(0, n, size)]

    def _gather(self, refs: list[Any]) -> list[Any]:
        """Every chunk's result, by chunk index. When one fails (or on Ctrl-C) the others still
        running are cancelled: the call returns nothing, so their work would be wasted."""
        ray = _import_ray()
        try:
            answers = ray.get(refs)
        except BaseException as exc:
            for ref in refs:
                ray.cancel(ref, force=True)
            if isinstance(exc, ray.exceptions.RayTaskError):
                raise exc.cause if isinstance(exc.cause, Exception) else RayTaskFailed(str(exc)) from exc
            if isinstance(exc, ray.exceptions.RayError):
                raise RayTaskFailed(f"a chunk of episodes failed on the cluster after max_retries = {self.max_retries} retries: {exc}") from exc
            raise
        out = []
        for answer in answers:
            if answer[0] == "version":
                raise RayTaskFailed(f"a Ray worker runs morphenv {answer[1]}, this process {_core.__version__}: install the same version on every node")
            if answer[0] == "refused":
                raise ParameterError(answer[1], name=answer[2], valid=answer[3])
            out.append(answer[1])
        return out

    def run(self, controller: str, gain_tables: Sequence[Mapping[str, Any]], scenarios: Sequence[tuple[str, int, int]], options: Mapping[str, Any]):
        """``evaluate_gains``' batch: ``(indices (G, S, 3), codes (G, S), steps (G, S))``."""
        self.connect()
        ray = _import_ray()
        tables, scenarios = list(gain_tables), [tuple(s) for s in scenarios]
        g_count, s_count = len(tables), len(scenarios)
        n = g_count * s_count
        if n == 0:
            return np.zeros((g_count, s_count, 3)), np.zeros((g_count, s_count), np.uint8), np.zeros((g_count, s_count), np.uint64)
        # each task carries only its own tables and scenarios: what it deserialises grows with
        # the chunk, not with the batch
        options = ray.put(dict(options))
        refs = []
        for a, b in self._chunks(n):
            segments = [(tables[g], scenarios[lo:hi]) for g, lo, hi in _segments(a, b, s_count)]
            refs.append(self._tasks["gains"].remote(_core.__version__, controller, options, segments))
        parts = self._gather(refs)
        indices, codes, steps = (np.concatenate([p[k] for p in parts]) for k in range(3))
        return indices.reshape(g_count, s_count, 3), codes.reshape(g_count, s_count), steps.reshape(g_count, s_count)

    def run_many(self, controller: str, runs_core: Sequence[tuple[Any, Mapping[str, Any]]], record_every: int):
        """``evaluate_runs``' batch: ``(indices (R, 3), codes (R,), steps (R,), peak (R, 3),
        errors (R, T, 3) or None)``."""
        self.connect()
        runs = [(tuple(ref), dict(options)) for ref, options in runs_core]
        refs = [self._tasks["runs"].remote(_core.__version__, controller, runs[a:b], record_every, a) for a, b in self._chunks(len(runs))]
        parts = self._gather(refs)
        if not parts:
            return _core.evaluate_runs(controller, [], 1, record_every)
        indices, codes, steps, peak = (np.concatenate([p[k] for p in parts]) for k in range(4))
        return indices, codes, steps, peak, _stack_errors([p[4] for p in parts])


def _segments(a: int, b: int, s_count: int) -> list[tuple[int, int, int]]:
    """Episodes ``a..b`` of the gain-set-major order as ``(g, lo, hi)``: scenarios ``lo..hi`` of
    gain set ``g``."""
    return [(g, max(a, g * s_count) - g * s_count, min(b, (g + 1) * s_count) - g * s_count) for g in range(a // s_count, (b - 1) // s_count + 1)]


def _stack_errors(parts: list[Any]) -> np.ndarray | None:
    """The chunks' error series as one ``(R, T, 3)`` array; a chunk whose runs are all shorter
    than the longest run of the call has fewer samples, NaN-padded as a finished run's are."""
    if all(p is None for p in parts):
        return None
    t = max(np.asarray(p).shape[1] for p in parts)
    padded = []
    for p in parts:
        p = np.asarray(p)
        if p.shape[1] < t:
            p = np.concatenate([p, np.full((p.shape[0], t - p.shape[1], 3), np.nan, dtype=p.dtype)], axis=1)
        padded.append(p)
    return np.concatenate(padded)
