"""The inverse simulation's files: ``inverse.csv``, ``inverse.png`` and ``inverse.json`` of an
:class:`cosim.inverse.InverseResult` (see :func:`write`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.axes import CONTROLS, STATES
from cosim.inverse import InverseResult

__all__ = ["plot", "write"]


def plot(res: InverseResult, file) -> None:
    """PNG of attitudes (deg) and controls (deg) against time."""
    from cosim.figlayout import layout
    from cosim.figures import figure, release, save_png

    fig, axes = figure("inverse")
    for c in ("phi", "theta", "psi"):
        axes[0].plot(res.time_s, np.degrees(getattr(res, c)), label=c)
    axes[0].set_ylabel("attitude (deg)")
    for i, c in enumerate(CONTROLS):
        axes[1].step(res.time_s, np.degrees(res.controls_rad[:, i]), where="pre", label=c)
    axes[1].set_ylabel("control (deg)")
    axes[1].set_xlabel("time (s)")
    title = res.name + (f" level {res.level}" if res.level is not None else "")
    axes[0].set_title(f"{title}: inverse simulation, step {res.step_s:.3g} s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    layout(fig)  # tight_layout's margins, from text metrics (cosim.figlayout)
    save_png(fig, file)
    release(fig)  # for the next figure of its kind in this process


def write(res: InverseResult, out_dir) -> list:
    """Write ``inverse.csv`` (see :meth:`InverseResult.frame`), ``inverse.png`` and
    ``inverse.json`` (summary: step, convergence, trim, errors) into ``out_dir``."""
    import json

    from cosim.csvfile import write_frame
    from cosim.ripple import ripple_measures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "inverse.csv", out / "inverse.png", out / "inverse.json"]
    write_frame(res.frame(), files[0], "%.9g")  # pandas' bytes, without its per-value formatting
    plot(res, files[1])
    meta = {
        "mte": res.name, "level": res.level, "axis": res.axis, "step_s": res.step_s,
        "duration_s": res.duration_s, "params": res.path.params,
        "steps": int(res.time_s.size - 1), "max_iterations": int(res.iterations.max()),
        "max_residual": float(res.residual[1:].max()) if res.time_s.size > 1 else 0.0,
        "jacobians": res.jacobians,
        "max_path_error_m": float(res.path_error_m.max()),
        "max_heading_error_deg": float(np.degrees(np.abs(res.heading_error_rad).max())),
        "peak_attitude_change_deg": float(np.degrees(np.abs(res.attitude_change()).max())),
        "path_smoothing_s": float(res.path.params.get("smoothing_s", 0.0)),
        "ripple": ripple_measures(res),
        "trim": {"controls_deg": dict(zip(CONTROLS, np.degrees(res.controls_rad[0]).tolist())),
                 "state": dict(zip(STATES, res.states[0].tolist()))},
        "units": {"time": "s", "controls, phi, theta, psi": "deg", "p, q, r": "deg/s",
                  "u, v, w": "m/s", "x, y, z": "m (earth axes, z down)",
                  "residual": "m/s or rad/s"},
    }
    files[2].write_text(json.dumps(meta, indent=2) + "\n")
    return files
