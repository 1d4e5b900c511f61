"""Result files of the flight model: trim.json, linear.json and Bode plots per axis."""

import json
from pathlib import Path

import numpy as np

from cosim.heli.linear import modes
from cosim.axes import AXES, CONTROLS, STATES
from cosim.heli.transfer import axis_tf


def write_trim(trim_result, out_dir):
    """Write ``out_dir``/trim.json; returns its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p = out / "trim.json"
    p.write_text(json.dumps(trim_result.as_dict(), indent=2) + "\n")
    return p


def linear_record(heli, trim_result, reduce=True):
    """The linear.json record: A, B (SI, rad), eigenvalues with mode names, transfer functions."""
    A, B = heli.linearise(trim_result)
    ev = modes(A)
    tfs = {}
    for axis in AXES:
        full = axis_tf(A, B, axis)
        rec = full.as_dict()
        rec["output"], rec["input"] = full.output, full.input
        if reduce:
            rec["reduced"] = axis_tf(A, B, axis, reduce=True).as_dict()
        tfs[axis] = rec
    return {
        "states": list(STATES), "inputs": list(CONTROLS),
        "A": A.tolist(), "B": B.tolist(),
        "trim": trim_result.as_dict(),
        "eigenvalues": [[l.real, l.imag] for l, _ in ev],
        "modes": [n for _, n in ev],
        "transfer_functions": tfs,
    }, A, B


def bode_plot(A, B, axis, path, band=(0.1, 20.0)):
    """Magnitude and phase of the full and reduced transfer functions of one axis."""
    from cosim.figures import log_axes, save_png, subplots

    w = np.logspace(-2, 2, 400)
    full = axis_tf(A, B, axis)
    red = axis_tf(A, B, axis, reduce=True)
    fig, (ax1, ax2) = subplots(2, 1, sharex=True, figsize=(7, 6))
    for tf, style, label in ((full, "-", f"full (order {full.order})"),
                             (red, "--", f"reduced (order {red.order})")):
        H = tf.freqresp(w)
        ax1.semilogx(w, 20 * np.log10(np.abs(H)), style, label=label)
        ax2.semilogx(w, np.degrees(np.unwrap(np.angle(H))), style)
    for a in (ax1, ax2):
        a.axvspan(*band, color="0.93", zorder=0)
        a.grid(True, which="both", alpha=0.3)
    ax1.set_ylabel("magnitude (dB, rad/rad)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (rad/s)")
    ax1.set_title(f"{full.output}/{full.input}")
    ax1.legend()
    log_axes(ax1, ax2)
    fig.tight_layout()
    save_png(fig, path)
    return path


def write_linear(heli, trim_result, out_dir):
    """Write linear.json and bode_pitch.png, bode_roll.png, bode_yaw.png; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec, A, B = linear_record(heli, trim_result)
    p = out / "linear.json"
    p.write_text(json.dumps(rec, indent=2) + "\n")
    paths = [p]
    for axis in AXES:
        paths.append(bode_plot(A, B, axis, out / f"bode_{axis}.png"))
    return paths
