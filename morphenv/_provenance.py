"""What a result file records about how it was made: the package versions and the checkout's
commit (tuning runs, robustness studies)."""

from __future__ import annotations

import platform
import subprocess
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from morphenv import _core


def versions(extra: Sequence[str] = ("cmaes", "optuna")) -> dict[str, str]:
    """morphenv's, Python's, NumPy's and each of ``extra``'s version ("not installed" if absent)."""
    out = {"morphenv": _core.__version__, "python": platform.python_version(), "numpy": np.__version__}
    for name in extra:
        try:
            out[name] = __import__(name).__version__
        except ImportError:
            out[name] = "not installed"
    return out


def git_commit() -> str | None:
    """The checkout's commit, with ``+dirty`` when tracked files differ from it (None outside git)."""
    here = str(Path(__file__).parent)
    try:
        head = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False)
        status = subprocess.run(["git", "-C", here, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    if head.returncode != 0 or not head.stdout.strip():
        return None
    return head.stdout.strip() + ("+dirty" if status.returncode == 0 and status.stdout.strip() else "")
