"""The paper's Tables 3-5 as the core returns them (``GainSet.paper()``, which every default and
``control.*.paper`` read), cell by cell against the values written out here.

Each row is the paper's, in its column order (pitch, yaw, roll), with the table and the row's
symbol as printed. Table 3's lambda row reads ``8 × 10−112 × 10−111 × 10−8`` in the extracted
text: with pitch 8e-11 it splits as yaw 2e-11 and roll 1e-8 (docs/model.md section 14).
"""

import pytest

from morphenv import control
from morphenv.gains import GainSet

# (table, row as printed, loop, gain, (pitch, yaw, roll))
ROWS = [
    ("Table 3 (MMFAC)", "η", "mmfac", "eta", (0.01, 0.05, 0.05)),
    ("Table 3 (MMFAC)", "μ", "mmfac", "mu", (1.0, 1.0, 1.0)),
    ("Table 3 (MMFAC)", "ρ1", "mmfac", "rho1", (0.01, 0.01, 0.008)),
    ("Table 3 (MMFAC)", "ρ2", "mmfac", "rho2", (0.8, 0.9, 0.9)),
    ("Table 3 (MMFAC)", "λ", "mmfac", "lam", (8e-11, 2e-11, 1e-8)),
    ("Table 3 (MMFAC)", "ϕ̂(1)", "mmfac", "phi_init", (1e-5, 2e-5, 2e-4)),
    ("Table 4 (rudder actuator, CFDL-MFAC)", "η2", "rudder", "eta", (0.5, 0.5, 0.5)),
    ("Table 4 (rudder actuator, CFDL-MFAC)", "μ2", "rudder", "mu", (1.0, 1.0, 1.0)),
    ("Table 4 (rudder actuator, CFDL-MFAC)", "ρ3", "rudder", "rho", (0.75, 0.5, 0.5)),
    ("Table 4 (rudder actuator, CFDL-MFAC)", "λ2", "rudder", "lam", (1.0, 1.0, 1.0)),
    ("Table 4 (rudder actuator, CFDL-MFAC)", "ϕ̂c(1)", "rudder", "phi_init", (3.1e3, 9.5e2, 8e2)),
    ("Table 5 (PD-MFAC)", "η1", "pd-mfac", "eta", (0.5, 0.1, 0.1)),
    ("Table 5 (PD-MFAC)", "μ1", "pd-mfac", "mu", (1.0, 1.0, 1.0)),
    ("Table 5 (PD-MFAC)", "ρ", "pd-mfac", "rho", (0.4, 0.9, 0.9)),
    ("Table 5 (PD-MFAC)", "λ1", "pd-mfac", "lam", (2e-7, 5e-7, 1e-5)),
    ("Table 5 (PD-MFAC)", "Ky", "pd-mfac", "k_y", (5e4, 6.5e4, 9e3)),
    ("Table 5 (PD-MFAC)", "Kdy", "pd-mfac", "k_dy", (6.5e3, 8e3, 8e2)),
    ("Table 5 (PD-MFAC)", "ξ̂(1)", "pd-mfac", "xi_init", (3.5e-4, 1.8e-3, 1.7e-2)),
]
PAPER_COLUMNS = ("pitch", "yaw", "roll")
CLASSES = {"mmfac": control.Mmfac, "pd-mfac": control.PdMfac, "rudder": control.RudderMfac}


@pytest.mark.parametrize(("table", "row", "loop", "gain", "values"), ROWS, ids=[f"{r[0].split()[1]}-{r[3]}" for r in ROWS])
def test_paper_gains_are_the_tables_cell_by_cell(table, row, loop, gain, values):
    paper = GainSet.paper()
    for channel, expected in zip(PAPER_COLUMNS, values, strict=True):
        assert paper[loop][channel][gain] == expected, f"{table}, row {row}, {channel}"
        assert CLASSES[loop].paper(channel).params[gain] == expected, f"{table}, row {row}, {channel} (control.{CLASSES[loop].__name__})"


def test_every_paper_gain_is_pinned():
    pinned = {(loop, gain) for _, _, loop, gain, _ in ROWS}
    paper = GainSet.paper()
    assert pinned == {(loop, gain) for loop in paper for gain in paper[loop]["roll"]}
