"""The fitted pilot flown on the nonlinear helicopter FMU through the manoeuvre (``cosim fly``).

The fit identifies the pilot on one axis' linear transfer function at one trim point. Here
the same pilot closes its axis on the nonlinear, coupled aircraft (``fmus/heli_nonlinear.fmu``,
:mod:`cosim.fmubuild.nonlinear`) while the other three controls follow the inverse
simulation's controls of the MTE (held over each inverse step, as the inverse simulation
held them): the pilot's error is the reference attitude change r(t) of the fit minus the
aircraft's attitude change from its trim, and its output, times the axis' sign convention
(the plant files' ``sign``, design section 1), is added to the axis' trim control.

The FMU is opened with fmpy and stepped by one of two engines giving the same flight: a
compiled loop calling its C functions (:mod:`cosim.fly_loop`, the default) or plain fmpy
calls. At each communication point t_k the loop reads the attitudes and position, steps the
pilot on e_k, sets the four controls and calls doStep(t_k, h). (``cosim fit --increments``
with ``--drive`` flies the same loop on the attitude alone, :mod:`cosim.operating`.)

Results: the attitude cost J and VAF (as for the fit, :func:`cosim.master.cost`,
:func:`cosim.master.vaf`), the largest distance from the desired path (m), and whether the
aircraft stayed within the flight envelope (:data:`ENVELOPE`). A flight that leaves the
envelope or whose FMU fails stops there; that is a result (``completed`` false), not an error.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.axes import AXES, CONTROLS
from cosim.csvfile import write_frame
from cosim.errors import CosimError
from cosim.settings import PilotSettings
from cosim.units import DEG_PER_RAD, KT_TO_M_S

_PILOT = PilotSettings()
DEFAULT_FMU = Path(__file__).resolve().parents[1] / "fmus" / "heli_nonlinear.fmu"
#: Flight envelope of the flight model: bank and pitch attitude (deg), airspeed (kt), rotor
#: speed (fraction of nominal) and the distance from the desired path (m) past which the
#: manoeuvre is lost.
ENVELOPE = {"phi_deg": 60.0, "theta_deg": 45.0, "speed_kt": 150.0, "omega_fraction": (0.9, 1.1),
            "path_deviation_m": 200.0}
OUTPUTS = ("u", "v", "w", "phi", "theta", "psi", "Omega", "x_e", "y_e", "z_e")


@dataclass
class FlyResult:
    """One flight: time histories (n,) and the summary of :meth:`summary`."""

    name: str
    level: int
    axis: str
    parameters: dict
    time_s: np.ndarray
    reference_rad: np.ndarray
    response_rad: np.ndarray
    controls_rad: np.ndarray  # (n, 4)
    position_m: np.ndarray  # (n, 3) earth axes
    desired_m: np.ndarray  # (n, 3)
    completed: bool
    envelope_exits: list = field(default_factory=list)
    stop_reason: str = ""
    manoeuvre_s: float = float("nan")

    @property
    def path_deviation_m(self):
        return np.linalg.norm(self.position_m - self.desired_m, axis=1)

    def summary(self):
        """The fly.json record."""
        from cosim.master import cost, vaf

        n = len(self.time_s)
        return {
            "mte": self.name, "level": self.level, "axis": self.axis, "parameters": self.parameters,
            "cost": cost(self.time_s, self.reference_rad, self.response_rad) if n > 1 else float("nan"),
            "vaf": vaf(self.reference_rad, self.response_rad),
            "max_path_deviation_m": float(np.max(self.path_deviation_m)),
            "final_path_deviation_m": float(self.path_deviation_m[-1]),
            "completed": self.completed, "stayed_in_envelope": self.completed and not self.envelope_exits,
            "envelope": ENVELOPE, "envelope_exits": self.envelope_exits, "stop_reason": self.stop_reason,
            # J and VAF cover the part flown: the whole manoeuvre when completed
            "flown_s": float(self.time_s[-1] - self.time_s[0]), "manoeuvre_s": self.manoeuvre_s,
        }

    def frame(self):
        """history.csv: time, reference and response attitude change (deg), the four controls
        (deg), earth position and desired position (m), path deviation (m)."""
        import pandas as pd

        cols = {"time": self.time_s, "reference": self.reference_rad * DEG_PER_RAD,
                "response": self.response_rad * DEG_PER_RAD}
        for i, c in enumerate(CONTROLS):
            cols[c] = self.controls_rad[:, i] * DEG_PER_RAD
        for i, c in enumerate("xyz"):
            cols[c] = self.position_m[:, i]
        for i, c in enumerate("xyz"):
            cols[f"{c}_desired"] = self.desired_m[:, i]
        cols["path_deviation"] = self.path_deviation_m
        return pd.DataFrame(cols)


def axis_sign(axis):
    """The sign convention of the axis (``sign`` of models/plants/<axis>.json)."""
    from cosim.fmubuild.build import DEFAULT_PLANTS
    from cosim.fmubuild.plantdata import load_plant

    return load_plant(DEFAULT_PLANTS / f"{axis}.json").sign


class _Fmu:
    """The nonlinear FMU opened with fmpy: set/get by name, FMI 2.0 or 3.0."""

    def __init__(self, path):
        import fmpy
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        path = Path(path)
        if not path.is_file():
            raise CosimError(f"FMU {path} does not exist (make fmus builds fmus/heli_nonlinear.fmu)")
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        missing = [n for n in CONTROLS + OUTPUTS + ("speed_kt", "track_deg") if n not in self.vr]
        if missing:
            raise CosimError(f"{path} is not a nonlinear helicopter FMU: no {', '.join(missing)}")
        self.tmp = tempfile.mkdtemp(prefix="cosim_fly_")
        with zipfile.ZipFile(path) as zf:
            zf.extractall(self.tmp)
        self.v3 = self.md.fmiVersion.startswith("3")
        cls = FMU3Slave if self.v3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.tmp,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="fly")
        self.fmu.instantiate()
        self.set = self.fmu.setFloat64 if self.v3 else self.fmu.setReal
        self.get = self.fmu.getFloat64 if self.v3 else self.fmu.getReal

    def initialise(self, params):
        vrs, vals = [self.vr[k] for k in params], list(params.values())
        if self.v3:
            self.fmu.enterInitializationMode(startTime=0.0)
            self.set(vrs, vals)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.set(vrs, vals)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:  # an FMU in its error state refuses terminate; freeing is what matters
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.tmp, ignore_errors=True)


def fly(name, level, Kp, TL_s, TI_s, tau_s=_PILOT.tau_s, TN_s=_PILOT.TN_s, step_s=_PILOT.step_s,
        fmu_path=None, sign=None, inverse_step_s=None, engine="auto", flown=None) -> FlyResult:
    """Fly MTE ``name`` at ``level`` on the nonlinear FMU with the pilot closing the MTE's axis.

    Parameters
    ----------
    Kp, TL_s, TI_s, tau_s, TN_s : float
        The pilot (cosim.pilot.PrecisionPilot; s).
    step_s : float
        Communication step (s).
    fmu_path : path or None
        The nonlinear FMU (default fmus/heli_nonlinear.fmu).
    sign : float or None
        The axis' sign convention; None reads it from the axis' plant file.
    inverse_step_s : float or None
        Step of the inverse simulation that gives the reference and the other controls.
    engine : {"auto", "compiled", "fmpy"}
        The loop: compiled (:mod:`cosim.fly_loop`; "auto") or plain fmpy calls; the same flight.
    flown : cosim.inverse.InverseResult or None
        The MTE's inverse simulation when the caller has it (the study); else it is flown here.
    """
    from cosim import inverse
    from cosim.pilot import PrecisionPilot

    if engine not in ("auto", "compiled", "fmpy"):
        raise CosimError(f"engine must be auto, compiled or fmpy, got {engine!r}")
    inv = flown if flown is not None else inverse.fly(name, level, inverse_step_s)
    axis = AXES[inv.axis]
    sign = axis_sign(inv.axis) if sign is None else float(sign)
    pilot = PrecisionPilot(Kp, TL_s, TI_s, tau_s=tau_s, TN_s=TN_s, step_s=step_s)
    ref = inv.reference()
    n = int(round(inv.duration_s / step_s))
    t = inv.time_s[0] + step_s * np.arange(n + 1)
    r = np.interp(t, ref.time_s, ref.angle_rad)
    # inverse control row k is held over (t_{k-1}, t_k]: the row of the first inverse time >= t
    rows = np.minimum(np.searchsorted(inv.time_s, t + 1e-9 * step_s, side="right"), len(inv.time_s) - 1)
    u_inv = inv.controls_rad[rows]
    u_trim = inv.controls_rad[0]
    fp = inv.path
    desired = fp.at(t).pos
    params = {"speed_kt": fp.initial_speed_m_s / KT_TO_M_S, "track_deg": math.degrees(fp.initial_track_rad)}
    fmu = _Fmu(fmu_path or DEFAULT_FMU)
    out_vr = [fmu.vr[k] for k in OUTPUTS]
    in_vr = [fmu.vr[c] for c in CONTROLS]
    ia, ic = OUTPUTS.index(axis.state), axis.control_index
    try:
        fmu.initialise(params)
        if engine == "fmpy":
            y, controls, n_done, reason = _fmpy_loop(fmu, in_vr, out_vr, t, r, pilot, u_inv, u_trim[ic], ic, ia,
                                                     sign, step_s)
        else:
            from cosim.fly_loop import DONE, FlyLoop

            code, k, status, y, controls = FlyLoop(fmu.fmu, fmu.v3, in_vr, out_vr).run(
                t, r, pilot, u_inv, u_trim[ic], ic, ia, sign, step_s)
            n_done, reason = (n + 1, "") if code == DONE else (k + 1, f"FMU stopped at {t[k]:.2f} s: " + (
                f"an FMU call returned status {status}" if status else "an output is not finite"))
    finally:
        fmu.close()
    exits, stop = _envelope_scan(y[:n_done], desired[:n_done], t)
    if stop is not None:
        n_done, reason = stop
    s = slice(0, n_done)
    y0 = y[0, ia]
    return FlyResult(name=inv.name, level=int(level), axis=inv.axis,
                     parameters={"Kp": Kp, "TL": TL_s, "TI": TI_s, "tau": tau_s, "TN": TN_s, "sign": sign},
                     time_s=t[s], reference_rad=r[s], response_rad=y[s, ia] - y0, controls_rad=controls[s],
                     position_m=y[s, 7:10], desired_m=desired[s], completed=not reason, envelope_exits=exits,
                     stop_reason=reason, manoeuvre_s=float(inv.duration_s))


def _fmpy_loop(fmu, in_vr, out_vr, t, r, pilot, u_inv, trim_u, ic, ia, sign, step_s):
    """The loop in plain fmpy calls: ``(outputs, controls, steps done, stop reason)``."""
    n = len(t)
    y = np.empty((n, len(out_vr)))
    controls = np.empty((n, 4))
    pilot.reset()
    for k in range(n):
        y[k] = fmu.get(out_vr)
        eta = pilot.step(r[k] - (y[k, ia] - y[0, ia]))
        u = u_inv[k].copy()
        u[ic] = trim_u + sign * eta
        controls[k] = u
        if k == n - 1:
            break
        fmu.set(in_vr, list(u))
        try:
            fmu.fmu.doStep(currentCommunicationPoint=t[k], communicationStepSize=step_s)
        except Exception as exc:  # the FMU's error state (state not finite, rotor stopped)
            return y, controls, k + 1, f"FMU stopped at {t[k]:.2f} s: {str(exc).splitlines()[0]}"
    return y, controls, n, ""


def _envelope_scan(y, desired, t):
    """The envelope limits the outputs ``y`` (n, :data:`OUTPUTS`) break, in the order first met,
    up to the first attitude or path exit, and ``(steps kept, reason)`` for that exit (or None)."""
    exits = []
    omega_nominal = y[0, OUTPUTS.index("Omega")]
    deviation = np.linalg.norm(y[:, 7:10] - desired, axis=1)
    for k in range(len(y)):
        exit_ = _envelope_exit(y[k], omega_nominal, deviation[k])
        if exit_ and exit_ not in exits:
            exits.append(exit_)
            if "path" in exit_ or "attitude" in exit_:
                return exits, (k + 1, f"left the envelope at {t[k]:.2f} s: {exit_}")
    return exits, None


def _envelope_exit(y, omega_nominal, deviation_m):
    """The first envelope limit that the outputs ``y`` (:data:`OUTPUTS`) break, or ''."""
    e = ENVELOPE
    phi, theta = abs(y[3]) * DEG_PER_RAD, abs(y[4]) * DEG_PER_RAD
    if phi > e["phi_deg"] or theta > e["theta_deg"]:
        return f"attitude beyond {e['phi_deg']:g} deg bank or {e['theta_deg']:g} deg pitch"
    if deviation_m > e["path_deviation_m"]:
        return f"more than {e['path_deviation_m']:g} m from the desired path"
    if math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) / KT_TO_M_S > e["speed_kt"]:
        return f"airspeed beyond {e['speed_kt']:g} kt"
    lo, hi = e["omega_fraction"]
    if not lo * omega_nominal <= y[6] <= hi * omega_nominal:
        return f"rotor speed outside {lo:g}-{hi:g} of its trim"
    return ""


def pilot_from_fit(path):
    """(Kp, TL_s, TI_s, tau_s, TN_s) from a fit.json."""
    try:
        p = json.loads(Path(path).read_text())["parameters"]
        return tuple(float(p[k]) for k in ("Kp", "TL", "TI", "tau", "TN"))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CosimError(f"cannot read the pilot from {path}: {exc}") from None


def plot(res: FlyResult, file):
    """fly.png: reference and response attitude, and the flown against the desired path."""
    from cosim.figures import save_png, subplots, thin

    fig, (a1, a2) = subplots(2, 1, figsize=(8, 7))
    a1.plot(*thin(res.time_s, res.reference_rad * DEG_PER_RAD), label="reference (inverse simulation)")
    a1.plot(*thin(res.time_s, res.response_rad * DEG_PER_RAD), label="nonlinear aircraft, fitted pilot")
    a1.set_xlabel("time (s)")
    a1.set_ylabel(f"{AXES[res.axis].state} change (deg)")
    a1.set_title(f"{res.name} level {res.level}: {res.axis} pilot on the nonlinear FMU")
    a1.legend(loc="best")
    for i, (name, style) in enumerate((("north", "C0"), ("east", "C1"), ("down", "C2"))):
        a2.plot(*thin(res.time_s, res.desired_m[:, i]), "--", color=style, label=f"{name}, desired")
        a2.plot(*thin(res.time_s, res.position_m[:, i]), color=style, label=f"{name}, flown")
    a2.set_xlabel("time (s)")
    a2.set_ylabel("earth position (m)")
    a2.set_title(f"largest path deviation {np.max(res.path_deviation_m):.1f} m")
    a2.legend(loc="best", ncol=3, fontsize="small")
    fig.tight_layout()
    save_png(fig, file)


def write(res: FlyResult, out_dir):
    """history.csv, fly.json and fly.png into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_frame(res.frame(), out / "history.csv")
    (out / "fly.json").write_text(json.dumps(res.summary(), indent=2) + "\n")
    plot(res, out / "fly.png")
    return [out / "history.csv", out / "fly.json", out / "fly.png"]


__all__ = ["fly", "FlyResult", "write", "plot", "pilot_from_fit", "ENVELOPE"]
