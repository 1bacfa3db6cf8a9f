"""morphenv: attitude control of large-scale morphing unmanned vehicles.

A Rust core integrates the 6-DOF dynamics of the paper's morphing vehicle (Che et al., Drones
2023, 7(8), 495) and runs its controllers (MMFAC, PD-MFAC, CFDL-MFAC, the rudder MFAC loop).

>>> import morphenv
>>> traj = morphenv.simulate(scenario="paper", case=1, controller="mmfac")
>>> traj.indices            # {"ase": ..., "atae": ..., "tec": ...}

Importing the package registers the Gymnasium ids ``morphenv/Torque-v2``,
``morphenv/GainTuning-v2`` and ``morphenv/Residual-v2``, and their ``-v3`` versions (the
adaptive observation and frame history; see :mod:`morphenv.envs`).
"""

from morphenv import control, envs, errors, suites
from morphenv._core import COLUMNS, DEFAULT_SUBSTEPS, STATE_NAMES
from morphenv._core import __version__ as __version__
from morphenv.errors import InternalError, MorphenvError, ParameterError
from morphenv.evaluation import evaluate_gains
from morphenv.simulation import simulate
from morphenv.trajectory import Trajectory

envs.register_envs()

__all__ = [
    "COLUMNS",
    "DEFAULT_SUBSTEPS",
    "STATE_NAMES",
    "InternalError",
    "MorphenvError",
    "ParameterError",
    "Trajectory",
    "control",
    "envs",
    "errors",
    "evaluate_gains",
    "simulate",
    "suites",
]
