"""Golden trajectories: sampled rows of the paper scenario, both cases and controllers, pinned.

A change that moves them fails here. Columns are matched by name, so reordering them moves
nothing. If a move is intended (a physics fix, a new default), regenerate with
``python tests/test_golden.py`` and say why in the commit. (Never from inside pytest: a test
that rewrites its own golden file before comparing against it cannot fail.)
"""

import csv
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import morphenv

GOLDEN = pathlib.Path(__file__).parent / "golden" / "paper_trajectories.csv"
RUNS = [(1, "mmfac"), (1, "pd-mfac"), (2, "mmfac"), (2, "pd-mfac")]
EVERY = 100  # rows sampled: t = 0, 1, ..., 35 s


def sampled(case, controller):
    traj = morphenv.simulate(scenario="paper", case=case, controller=controller)
    return np.stack([traj[n][::EVERY] for n in morphenv.COLUMNS], axis=1)


def write_golden():
    GOLDEN.parent.mkdir(exist_ok=True)
    with open(GOLDEN, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case", "controller", *morphenv.COLUMNS])
        for case, controller in RUNS:
            for row in sampled(case, controller):
                w.writerow([case, controller, *map(repr, row.tolist())])


def read_golden():
    """``{(case, controller): rows}``, the columns in ``morphenv.COLUMNS`` order whatever the file's."""
    with open(GOLDEN, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert sorted(header[2:]) == sorted(morphenv.COLUMNS), "golden file columns differ from morphenv.COLUMNS"
    order = [header.index(n) for n in morphenv.COLUMNS]
    out = {}
    for case, controller in RUNS:
        mine = [[r[i] for i in order] for r in body if r[0] == str(case) and r[1] == controller]
        out[(case, controller)] = np.array(mine, dtype=float)
    return out


@pytest.mark.parametrize("case,controller", RUNS)
def test_paper_trajectory_matches_golden(case, controller):
    golden = read_golden()[(case, controller)]
    now = sampled(case, controller)
    assert now.shape == golden.shape == (36, len(morphenv.COLUMNS))
    scale = np.maximum(np.max(np.abs(golden), axis=0), 1e-300)
    err = np.max(np.abs(now - golden), axis=0) / scale
    moved = {n: float(e) for n, e in zip(morphenv.COLUMNS, err) if e > 1e-9}
    assert not moved, f"golden trajectory moved (relative to each column's range): {moved}"


PAPER_RUNS_AS_ONE_ARRAY = """
import sys
import numpy as np
import morphenv
runs = [(1, "mmfac"), (1, "pd-mfac"), (2, "mmfac"), (2, "pd-mfac")]
def columns(traj):
    return np.stack([traj[n] for n in morphenv.COLUMNS])
# The paper runs, and the paths they do not take: extra substeps, sensor noise, the ideal actuator.
slower = [
    dict(case=2, steps=600, substeps=2, sensor_noise=(1e-4, 1e-4), seed=3),
    dict(case=2, steps=600, actuator="ideal", seed=0),
]
np.savez(
    sys.argv[1],
    paper=np.stack([columns(morphenv.simulate(case=c, controller=k, seed=0)) for c, k in runs]),
    slower=np.stack([columns(morphenv.simulate(**o)) for o in slower]),
)
"""


def test_portable_copy_of_the_step_gives_the_same_bits(tmp_path):
    """On x86-64 the core steps with a copy compiled for AVX2 and FMA when the CPU has them (one
    rounding per fused multiply-add, the same on every machine); ``MORPHENV_PORTABLE=1`` forces
    the baseline copy, where the same operations are libm calls. Both must agree bit for bit."""
    runs = {}
    for name, portable in [("dispatched", False), ("portable", True)]:
        env = {k: v for k, v in os.environ.items() if k != "MORPHENV_PORTABLE"}
        if portable:
            env["MORPHENV_PORTABLE"] = "1"
        out = tmp_path / f"{name}.npz"
        subprocess.run([sys.executable, "-c", PAPER_RUNS_AS_ONE_ARRAY, str(out)], env=env, check=True)
        runs[name] = dict(np.load(out))
    assert runs["dispatched"]["paper"].shape == runs["portable"]["paper"].shape == (len(RUNS), len(morphenv.COLUMNS), 3600)
    for part in ("paper", "slower"):
        assert np.array_equal(runs["dispatched"][part].view(np.uint64), runs["portable"][part].view(np.uint64)), part


if __name__ == "__main__":
    write_golden()
    print(f"wrote {GOLDEN}")
