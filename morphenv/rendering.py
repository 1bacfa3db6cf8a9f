"""``render_mode="rgb_array"`` frames: attitude, reference and deflection histories of the episode."""

from __future__ import annotations

from typing import Any

import numpy as np

_CHANNELS = (("roll", 0, 0), ("yaw", 1, 1), ("pitch", 2, 2))  # name, index in (gamma, psi, phi), body axis


def render_history(history: list[dict[str, Any]], title: str = "morphenv", size: tuple[int, int] = (640, 480)) -> np.ndarray:
    """An ``(H, W, 3)`` uint8 frame of the episode so far (matplotlib's Agg canvas, no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 80
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    t = np.array([h["t"] for h in history])
    attitude = np.degrees(np.array([h["attitude"] for h in history])).reshape(len(history), 3)
    reference = np.degrees(np.array([h["reference"] for h in history])).reshape(len(history), 3)
    deflection = np.degrees(np.array([h["deflection"] for h in history])).reshape(len(history), 3)
    for ax, (name, k, _) in zip(axes[:3], _CHANNELS):
        ax.plot(t, reference[:, k], "k--", lw=1, label="reference")
        ax.plot(t, attitude[:, k], lw=1.5, label=name)
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(alpha=0.3)
    for name, _, axis in _CHANNELS:
        axes[3].plot(t, deflection[:, axis], lw=1, label=f"delta {name}")
    axes[3].set_ylabel("rudder (deg)")
    axes[3].set_xlabel("time (s)")
    axes[3].legend(loc="upper right", fontsize=7, ncol=3)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    canvas.draw()
    frame = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    return frame
