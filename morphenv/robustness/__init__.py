"""Monte Carlo dispersion analysis (``morphenv robustness``): dispersion specs and their
sampling (:mod:`~morphenv.robustness.dispersions`), the study and its results file
(:mod:`~morphenv.robustness.study`), its statistics (:mod:`~morphenv.robustness.report`) and
figures (:mod:`~morphenv.robustness.figures`). See docs/robustness.md."""

from morphenv.robustness.dispersions import DEFAULT, Dispersions, Requirement, load, parse, sample
from morphenv.robustness.study import parse_grid, resolve_policy, robustness

__all__ = ["DEFAULT", "Dispersions", "Requirement", "load", "parse", "parse_grid", "resolve_policy", "robustness", "sample"]
