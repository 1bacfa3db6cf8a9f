"""The figures of ``morphenv eval --plot`` (morphenv.plots) and the explanation in docs/figures.md."""

import math
import re
import struct
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.text import Text

import morphenv
from morphenv import control, plots
from morphenv.cli import main
from morphenv.errors import ParameterError
from morphenv.paper import PHASES, evaluate_paper
from morphenv.trajectory import Trajectory

CHANNEL_NAMES = ["roll", "yaw", "pitch"]
CHANNEL_FIGURES = ("attitude", "error", "torque", "rudder")
FIGURE_NAMES = [f"case1_{k}" for k in CHANNEL_FIGURES] + [f"case2_{k}" for k in CHANNEL_FIGURES] + ["case2_disturbance", "phases"]


@pytest.fixture(scope="module")
def trajectories():
    return evaluate_paper().trajectories


@pytest.fixture(scope="module")
def case1(trajectories):
    return {key: tr for key, tr in trajectories.items() if key[0] == 1}


@pytest.fixture(scope="module")
def figures(trajectories):
    figs = plots.paper_figures(trajectories)
    for fig in figs.values():
        fig.canvas.draw()  # lays the figure out, as saving does
    return figs


def panels(fig):
    """The data axes, top to bottom (the phase letters' secondary axes are their children)."""
    return sorted(fig.axes, key=lambda ax: -ax.get_position().y0)


def right_title(ax):
    """The Text of the panel's right-hand title (the off-scale note)."""
    note = ax.get_title(loc="right")
    return next(c for c in ax.get_children() if isinstance(c, Text) and c.get_text() == note and note)


def data_lines(ax):
    """The plotted curves: lines with more than two points (limits and phase marks have two)."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 2]


def horizontal_lines(ax):
    """The y of each horizontal line that spans the axes (``axhline``)."""
    out = []
    for line in ax.get_lines():
        x, y = line.get_xdata(), line.get_ydata()
        if len(y) == 2 and y[0] == y[1] and list(x) == [0, 1]:
            out.append(float(y[0]))
    return out


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


# --------------------------------------------------------------------------------------------
# files, formats, dpi


@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG\r\n\x1a\n"), ("pdf", b"%PDF-"), ("svg", b"<svg")])
def test_each_format_writes_every_figure(trajectories, case1, tmp_path, fmt, magic):
    # every figure once, in PNG; the other formats with Case 1's half, to keep the test short
    runs = trajectories if fmt == "png" else case1
    written = plots.plot_paper(runs, tmp_path / "out", fmt=fmt)
    names = FIGURE_NAMES if fmt == "png" else [n for n in FIGURE_NAMES if not n.startswith("case2")]
    assert [p.name for p in written] == [f"{name}.{fmt}" for name in names]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(p.name for p in written)
    for path in written:
        head = path.read_bytes()[:1000]
        assert magic in head and path.stat().st_size > 10_000


@pytest.mark.parametrize("dpi", [72, 200])
def test_png_has_the_requested_dpi(case1, tmp_path, dpi):
    for path in plots.plot_paper({(1, "mmfac"): case1[(1, "mmfac")]}, tmp_path, dpi=dpi):
        width, _ = png_size(path)
        assert width == round(8.5 * dpi), path.name  # every figure is 8.5 in wide


def test_cli_format_and_dpi(tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["eval", "--case", "1", "--controller", "mmfac", "--plot", str(out), "--format", "svg", "--dpi", "90"]) == 0
    assert sorted(p.suffix for p in out.iterdir()) == [".svg"] * 5
    assert f"wrote 5 figures to {out}/" in capsys.readouterr().out
    png = tmp_path / "png"
    assert main(["eval", "--case", "1", "--controller", "mmfac", "--plot", str(png), "--dpi", "60"]) == 0
    assert png_size(png / "case1_attitude.png")[0] == round(8.5 * 60)


@pytest.mark.parametrize(
    "args, flag",
    [(["--format", "jpg"], "--format"), (["--dpi", "0"], "--dpi"), (["--dpi", "5000"], "--dpi"), (["--dpi", "1.5"], "--dpi")],
)
def test_cli_refuses_bad_format_or_dpi_naming_the_flag(tmp_path, capsys, args, flag):
    assert main(["eval", "--plot", str(tmp_path / "never"), *args]) == 2
    err = capsys.readouterr().err
    assert f"argument {flag}:" in err
    if flag == "--dpi":
        assert "[20, 1200]" in err
    else:
        assert "png" in err and "pdf" in err and "svg" in err
    assert not (tmp_path / "never").exists()


def test_cli_format_and_dpi_need_plot(capsys):
    assert main(["eval", "--format", "pdf", "--dpi", "300"]) == 2
    assert "--format, --dpi apply only with --plot" in capsys.readouterr().err


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fmt": "jpg"}, r"unknown format 'jpg': valid formats are png, pdf, svg"),
        ({"fmt": "PNG"}, r"unknown format 'PNG'"),
        ({"dpi": 19}, r"dpi = 19 is out of range: valid range is an integer in \[20, 1200\]"),
        ({"dpi": 1201}, r"dpi = 1201 is out of range"),
        ({"dpi": 150.0}, r"dpi: expected an integer, got float 150.0"),
        ({"dpi": True}, r"dpi: expected an integer, got bool"),
    ],
)
def test_plot_paper_refuses_bad_format_or_dpi_before_writing(case1, tmp_path, kwargs, match):
    with pytest.raises(ParameterError, match=match):
        plots.plot_paper(case1, tmp_path / "never", **kwargs)
    assert not (tmp_path / "never").exists()


def test_cli_options_come_from_plots_and_do_not_import_matplotlib():
    code = "import sys, morphenv.cli; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


# --------------------------------------------------------------------------------------------
# what the figures show


def test_channel_panels_are_roll_yaw_pitch_with_units(figures):
    for name, fig in figures.items():
        if name == "phases":
            continue
        axes = panels(fig)
        assert [ax.get_ylabel().split()[0] for ax in axes] == CHANNEL_NAMES, name
        unit = "(N m)" if name.endswith(("torque", "disturbance")) else "(deg)"
        assert all(ax.get_ylabel().endswith(unit) for ax in axes), name
        assert axes[-1].get_xlabel() == "time $t$ (s)"


def test_phase_letters_along_the_top(figures):
    for name, fig in figures.items():
        top = panels(fig)[0]
        secondary = top.child_axes
        assert len(secondary) == 1, name
        labels = [t.get_text() for t in secondary[0].get_xticklabels()]
        assert labels == [p.name for p in PHASES], name


def test_columns_are_read_by_name(case1):
    (key, tr), *_ = [(k, v) for k, v in case1.items() if k[1] == "mmfac"]
    shuffled = Trajectory(dict(reversed(list(tr.columns.items()))), tr.indices, tr.termination, tr.meta)
    fig = plots.paper_figures({key: shuffled})["case1_attitude"]
    for ax, column in zip(panels(fig), ("gamma", "psi", "phi"), strict=True):
        np.testing.assert_array_equal(data_lines(ax)[0].get_ydata(), np.degrees(tr[column]))


def test_error_figure_is_log_scale_and_resolves_1e_3_deg(figures, trajectories):
    for case in (1, 2):
        for ax, column in zip(panels(figures[f"case{case}_error"]), ("gamma", "psi", "phi"), strict=True):
            assert ax.get_yscale() == "log"
            lo, hi = ax.get_ylim()
            assert lo <= 1e-4 and hi >= 1.0
            for line, controller in zip(data_lines(ax), ("pd-mfac", "mmfac"), strict=True):
                tr = trajectories[(case, controller)]
                np.testing.assert_allclose(line.get_ydata(), np.abs(np.degrees(tr[f"{column}_ref"] - tr[column])))


def test_start_transient_does_not_set_the_scale(figures):
    """Each linear panel holds every point from START_TRANSIENT on; the 5 deg start of roll and
    yaw (references 0-2 deg) stays off the axes and the panel says so."""
    for name, fig in figures.items():
        if name == "phases" or name.endswith("error"):
            continue
        for ax in panels(fig):
            lo, hi = ax.get_ylim()
            for line in data_lines(ax):
                t, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
                late = y[t >= plots.START_TRANSIENT]
                assert lo <= late.min() and late.max() <= hi, (name, ax.get_ylabel())
    for case in (1, 2):
        roll, yaw, _ = panels(figures[f"case{case}_attitude"])
        for ax in (roll, yaw):
            assert ax.get_ylim()[1] < 3.0  # the references reach 2 deg, the start is 5 deg
            assert re.search(r"t < 1 s up to 5\b", ax.get_title(loc="right"))


def test_limits_are_drawn_as_lines_or_named(figures):
    for case in (1, 2):
        for kind, limit in (("torque", 200.0), ("rudder", math.degrees(0.52))):
            for ax in panels(figures[f"case{case}_{kind}"]):
                lo, hi = ax.get_ylim()
                drawn = horizontal_lines(ax)
                note = ax.get_title(loc="right").replace("\u2212", "-")
                shown = [y for y in (limit, -limit) if lo <= y <= hi]
                for y in shown:
                    assert any(math.isclose(d, y) for d in drawn), (case, kind, ax.get_ylabel(), y)
                if not shown:
                    assert f"limit \u00b1{limit:.3g}" in note
                elif len(shown) == 1:
                    assert f"limit {-shown[0]:+.3g}" in note
                else:
                    assert "limit" not in note
            labels = [t.get_text() for t in figures[f"case{case}_{kind}"].legends[0].get_texts()]
            assert labels[-1] == ("torque limit \u00b1200 N m" if kind == "torque" else "deflection limit \u00b129.8\u00b0")
        # the commands saturate in pitch and yaw: both torque limits are in view there
        for ax in panels(figures[f"case{case}_torque"])[1:]:
            assert sorted(horizontal_lines(ax)) == [-200.0, 200.0]


def test_limits_follow_the_run_overrides():
    # The torque limit is the controller config's, not a gain: u_max is no gain override.
    with pytest.raises(morphenv.ParameterError, match="u_max"):
        morphenv.simulate(case=1, seed=0, gains={"mmfac": {"yaw": {"u_max": 150.0}}})
    tr = morphenv.simulate(case=1, seed=0, rudder_limit=0.4)
    assert plots.rudder_limit(tr, "yaw") == 0.4
    assert plots.torque_limit(tr, "pitch") == control.Mmfac.paper("pitch").params["u_max"]
    figs = plots.paper_figures({(1, "mmfac"): tr})
    _, yaw, _ = panels(figs["case1_torque"])
    assert sorted(horizontal_lines(yaw)) == [-200.0, 200.0]
    _, yaw, _ = panels(figs["case1_rudder"])
    assert any(math.isclose(y, math.degrees(0.4)) for y in horizontal_lines(yaw))


def test_legends_are_outside_the_data(figures):
    for name, fig in figures.items():
        renderer = fig.canvas.get_renderer()
        assert all(ax.get_legend() is None for ax in fig.axes), name
        for legend in fig.legends:
            box = legend.get_window_extent(renderer)
            for ax in panels(fig):  # the panel with its tick labels and axis labels
                assert not box.overlaps(ax.get_tightbbox(renderer)), name


def test_notes_do_not_cover_data(figures):
    """The off-scale notes and equations are titles: above the axes, clear of the phase letters."""
    for name, fig in figures.items():
        renderer = fig.canvas.get_renderer()
        for ax in panels(fig):
            if not ax.get_title(loc="right"):
                continue
            box = right_title(ax).get_window_extent(renderer)
            assert box.y0 >= ax.get_window_extent(renderer).y1 - 1, name
            for child in ax.child_axes:
                assert not box.overlaps(child.get_tightbbox(renderer)), name


def test_phases_figure_draws_equal_references_once(figures, trajectories):
    _, attitude = panels(figures["phases"])
    lines = data_lines(attitude)
    ydata = [np.asarray(line.get_ydata()) for line in lines]
    for i in range(len(ydata)):
        for j in range(i):
            assert not np.array_equal(ydata[i], ydata[j])
    labels = " ".join(line.get_label() for line in lines)
    assert all(name in labels for name in CHANNEL_NAMES)
    tr = trajectories[(1, "mmfac")]
    assert np.array_equal(tr["gamma_ref"], tr["psi_ref"])  # why roll and yaw share a line today
    texts = [t.get_text() for t in attitude.texts]
    assert texts == ["(0, 0, 10)", "(0, 0, 10)", "(2, 2, 15)", "(0, 0, 10)", "(0, 0, 10)"]  # roll, yaw, pitch


# --------------------------------------------------------------------------------------------
# docs/figures.md: MMFAC's yaw torque jump in Case 2


def replay_mmfac_yaw(tr):
    """MMFAC's yaw loop replayed from a run's recorded attitude: its torques and estimates."""
    gamma, omega_y, omega_z = tr["gamma"], tr["omega_y"], tr["omega_z"]
    psi_dot = omega_y * np.cos(gamma) - omega_z * np.sin(gamma)  # the yaw Euler rate MMFAC is fed
    ref = np.append(tr["psi_ref"], tr["psi_ref"][-1])
    loop = control.Mmfac.paper("yaw")
    torque, estimate = np.empty(len(tr)), np.empty(len(tr))
    for k in range(len(tr)):
        torque[k] = loop.step(tr["psi"][k], psi_dot[k], ref[k + 1], 0.0)
        estimate[k] = loop.phi_hat
    return torque, estimate, loop.params


def test_yaw_torque_jump_is_the_estimate_reset():
    """The numbers docs/figures.md quotes: at t = 33.95 s in Case 2 MMFAC's yaw estimate falls to
    eps and is reset to phi_init, the only reset after the start in either case (the two that
    fired inside the reference-step transients with Table 3's old yaw lam = 1.2e-10 are gone);
    nothing like it happens in phase E of Case 1."""
    case2 = morphenv.simulate(case=2, controller="mmfac", seed=0)
    torque, estimate, params = replay_mmfac_yaw(case2)
    np.testing.assert_allclose(torque, case2["M_cmd_y"], rtol=0, atol=1e-10)  # the replay is the run
    assert params["lam"] == 2e-11 and params["eps"] == 1e-10
    t = case2["t"]
    k = int(np.flatnonzero(np.isclose(t, 33.95))[0])
    assert case2["M_cmd_y"][k - 1] == pytest.approx(0.000500, abs=5e-7)
    assert case2["M_cmd_y"][k] == pytest.approx(3.787, abs=5e-4)
    assert 1.0e-10 < estimate[k - 1] < 1.6e-10 and estimate[k] == params["phi_init"] == 2e-5
    np.testing.assert_array_equal(np.flatnonzero(estimate == params["phi_init"]), [0, k])
    rate = case2["omega_y"] * np.cos(case2["gamma"]) - case2["omega_z"] * np.sin(case2["gamma"])
    dx2 = np.diff(rate, prepend=np.nan)
    u_prev = case2["M_cmd_y"][k - 1]
    eta, mu, lam = params["eta"], params["mu"], params["lam"]
    update = estimate[k - 1] + eta * u_prev * (dx2[k] - estimate[k - 1] * u_prev) / (mu + u_prev**2)
    assert 1.6e-11 < update < 1.8e-11 and update <= params["eps"]  # eq. 22, then eq. 23 resets
    gain = estimate / (lam + estimate**2)
    assert gain[k - 1] == pytest.approx(6.71, abs=5e-3) and gain[k] == pytest.approx(4.76e4, rel=1e-3)
    # the ratchet over phase E's half-periods of the disturbance, then the collapse
    for when, value in [(26.0, 8.18e-6), (29.0, 4.49e-6), (31.0, 1.76e-6), (33.0, 6.59e-7)]:
        assert estimate[np.isclose(t, when)][0] == pytest.approx(value, rel=5e-3)
    ratio = estimate[1:] / estimate[:-1]
    assert np.all(ratio[(t[1:] >= 27.0) & (t[1:] < 33.05)] > 0.987)  # at most 1.3 % a step
    last = [estimate[j] / estimate[j - 1] for j in range(k - 5, k)]  # 46, 54, 62, 71, 79 % off
    np.testing.assert_allclose(last, [0.537, 0.459, 0.377, 0.293, 0.209], rtol=0, atol=5e-3)
    assert all(a > b for a, b in zip(last, last[1:], strict=False))
    # each update takes off eta (e / lam) |dx2|, with e = u (lam + phi_hat^2) / phi_hat
    taken = [1 - estimate[j] / estimate[j - 1] for j in range(k - 8, k)] + [1 - update / estimate[k - 1]]
    e = [case2["M_cmd_y"][j - 1] * (lam + estimate[j - 1] ** 2) / estimate[j - 1] for j in range(k - 8, k + 1)]
    predicted = [eta * e_j / lam * abs(dx2[j]) for e_j, j in zip(e, range(k - 8, k + 1), strict=True)]
    np.testing.assert_allclose(taken, predicted, rtol=0.025)
    # u(k-1) > 0 while the yaw rate falls, on each of the last 91 updates (from 33.05 s), not before
    assert all(case2["M_cmd_y"][j - 1] > 0 > dx2[j] for j in range(k - 90, k + 1))
    assert not case2["M_cmd_y"][k - 92] > 0 > dx2[k - 91]
    # the rudder loop lags the falling disturbance: the moment left over pushes the yaw rate down
    assert case2["M_y"][k - 1] - case2["M_cmd_y"][k - 1] < -0.4 and 10.9 < case2["d_y"][k - 1] < case2["d_y"][k - 2]
    # the transients' closest call: 61 % off in one step at 13.29 s, not a reset
    before_e = (t[1:] > 0.0) & (t[1:] < 26.0)
    assert ratio[before_e].min() == pytest.approx(0.388, abs=5e-3)
    assert t[1:][before_e][np.argmin(ratio[before_e])] == pytest.approx(13.29)
    assert estimate[t < 26.0].min() > 1.3e-6
    case1 = morphenv.simulate(case=1, controller="mmfac", seed=0)
    torque1, estimate1, _ = replay_mmfac_yaw(case1)
    np.testing.assert_allclose(torque1, case1["M_cmd_y"], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(np.flatnonzero(estimate1 == params["phi_init"]), [0])
    assert estimate1[1:].min() > 4.3e-6  # at 23.32 s; with lam = 1.2e-10 it was reset at 23.22 s
    phase_e = case1["t"] >= 26.0
    assert estimate1[phase_e].min() > 9.6e-6 and np.all(estimate1[phase_e] != params["phi_init"])
    assert np.max(np.abs(case1["M_y"][phase_e] - case1["M_cmd_y"][phase_e])) <= 0.056
    assert np.max(np.abs(np.diff(case1["M_cmd_y"][phase_e]))) < 0.1
