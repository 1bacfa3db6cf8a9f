"""A stand-in for ``morphenv.evaluation.evaluate_runs`` (issue 11's core API) looping over
``morphenv.simulate``, for the robustness tests until the batch lands; it is only installed where
``morphenv.evaluation`` has no ``evaluate_runs`` of its own. Run r is simulate(**ref, **overrides)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

import morphenv
from morphenv import evaluation

CHANNELS = (("gamma", "gamma_ref"), ("psi", "psi_ref"), ("phi", "phi_ref"))  # roll, yaw, pitch


def evaluate_runs(controller, runs, threads=0, backend=None, record_every=0):
    trajs = [morphenv.simulate(**ref.simulate_kwargs(), controller=controller, **overrides) for ref, overrides in runs]
    R = len(trajs)
    max_steps = max(int(o.get("steps", 3600)) for _, o in runs) if runs else 0
    T = math.ceil(max_steps / record_every) if record_every else 0
    errors = np.full((R, T, 3), np.nan, dtype=np.float32) if record_every else None
    peak = np.zeros((R, 3))
    for r, traj in enumerate(trajs):
        err = np.stack([np.asarray(traj[ref]) - np.asarray(traj[ang]) for ang, ref in CHANNELS], axis=1)
        peak[r] = np.max(np.abs(err), axis=0) if len(err) else 0.0
        if record_every:
            sub = err[::record_every]
            errors[r, : len(sub)] = sub
    return SimpleNamespace(
        ase=np.array([t.indices["ase"] for t in trajs]),
        atae=np.array([t.indices["atae"] for t in trajs]),
        tec=np.array([t.indices["tec"] for t in trajs]),
        termination=np.array([t.termination for t in trajs]),
        failed=np.array([t.termination != "none" for t in trajs]),
        steps=np.array([len(t) for t in trajs]),
        peak_error=peak,
        errors=errors,
        times=np.arange(T) * record_every * 0.01,
        seconds=0.0,
    )


def install() -> None:
    if not hasattr(evaluation, "evaluate_runs"):
        evaluation.evaluate_runs = evaluate_runs
