"""Single-input single-output attitude transfer functions from (A, B).

H(s) = c (sI - A)^-1 b for the three axes of design section 1: pitch theta/theta_1s, roll
phi/theta_1c, yaw psi/theta_0tr (rad/rad). The full-order form is the modal (partial
fraction) sum H(s) = sum_k r_k / (s - lambda_k), r_k = (c v_k)(w_k b), with v_k, w_k the right
and left eigenvectors; it is turned into num/den polynomials in descending powers of s.

Reduced order: modal truncation. Modes (conjugate pairs together) are dropped one at a time,
smallest in-band contribution ``max_w |r_k / (j w - lambda_k)|`` first, for as long as the
reduced frequency response stays within ``tol_db`` (1 dB) in magnitude and ``tol_deg`` (5 deg)
in phase of the full one over ``band`` (0.1-20 rad/s); a mode whose removal breaks the
tolerance is kept. The result is strictly proper.
"""

from dataclasses import dataclass

import numpy as np

from cosim.errors import CosimError
from cosim.axes import AXES, CONTROLS, STATES



@dataclass
class AxisTF:
    """An axis transfer function (rad/rad): num, den in descending powers of s."""

    axis: str
    output: str
    input: str
    num: list
    den: list
    poles: list
    residues: list
    max_error_db: float = 0.0
    max_error_deg: float = 0.0

    @property
    def order(self):
        return len(self.den) - 1

    def freqresp(self, w_rad_s):
        return np.polyval(self.num, 1j * np.asarray(w_rad_s)) / np.polyval(self.den, 1j * np.asarray(w_rad_s))

    def step(self, t_s):
        """Unit step response at times t_s from the partial fractions (exact)."""
        t = np.atleast_1d(np.asarray(t_s, float))
        y = np.zeros_like(t, dtype=complex)
        for r, p in zip(self.residues, self.poles):
            y += r * t if abs(p) < 1e-12 else r / p * (np.exp(p * t) - 1.0)
        return y.real

    def as_dict(self):
        return {"num": [float(v) for v in self.num], "den": [float(v) for v in self.den],
                "order": self.order, "poles": [[float(p.real), float(p.imag)] for p in self.poles],
                "max_error_db": self.max_error_db, "max_error_deg": self.max_error_deg}


def _modal(A, B, out, inp):
    lam, V = np.linalg.eig(A)
    # the heading mode is an exact integrator; round-off would leave it at +-1e-15
    lam = np.where(np.abs(lam) < 1e-9, 0.0, lam)
    W = np.linalg.inv(V)
    c = V[STATES.index(out), :]
    b = W @ B[:, CONTROLS.index(inp)]
    return lam, c * b


def _poly(res, poles):
    if len(poles) == 0:
        return [0.0], [1.0]
    from cosim.scipysignal import signal

    num, den = signal().invres(res, poles, [], tol=1e-12, rtype="avg")
    num = np.real_if_close(num, tol=1e6).real
    den = np.real_if_close(den, tol=1e6).real
    num = np.trim_zeros(num, "f") if np.any(num != 0) else np.array([0.0])
    # den is monic from invres; drop negligible leading numerator terms
    scale = max(abs(num).max(), 1e-300)
    while len(num) > 1 and abs(num[0]) < 1e-12 * scale:
        num = num[1:]
    return list(num), list(den)


def _pairs(poles):
    """Index groups: a real pole alone, a complex pole with its conjugate."""
    groups, used = [], set()
    for i, p in enumerate(poles):
        if i in used:
            continue
        if abs(p.imag) > 1e-9:
            j = min((k for k in range(len(poles)) if k != i and k not in used),
                    key=lambda k: abs(poles[k] - np.conj(p)))
            groups.append((i, j))
            used.update((i, j))
        else:
            groups.append((i,))
            used.add(i)
    return groups


def _eval(res, poles, s):
    return sum(r / (s - p) for r, p in zip(res, poles)) if len(poles) else np.zeros_like(s)


def axis_tf(A, B, axis, reduce=False, band=(0.1, 20.0), tol_db=1.0, tol_deg=5.0, n_freq=300):
    """Transfer function of one axis (``'pitch'``, ``'roll'``, ``'yaw'``) as an :class:`AxisTF`."""
    if axis not in AXES:
        raise CosimError(f"unknown axis {axis}; choose one of {', '.join(AXES)}")
    out, inp = AXES[axis].state, AXES[axis].control
    poles, res = _modal(np.asarray(A, float), np.asarray(B, float), out, inp)
    keep = list(range(len(poles)))
    # modes the axis neither excites nor sees (e.g. heading in pitch) contribute nothing
    s = 1j * np.logspace(np.log10(band[0]), np.log10(band[1]), n_freq)
    full = _eval(res, poles, s)
    if np.any(np.abs(full) == 0):
        raise CosimError(f"{axis} axis has no response to {inp}")
    err_db = err_deg = 0.0
    if reduce:
        size = {g: max(np.abs(_eval(res[list(g)], poles[list(g)], s))) for g in _pairs(poles)}
        for g in sorted(size, key=size.get):
            trial = [k for k in keep if k not in g]
            if not trial:
                continue
            ratio = _eval(res[trial], poles[trial], s) / full
            edb = float(np.max(np.abs(20 * np.log10(np.abs(ratio)))))
            edeg = float(np.max(np.abs(np.degrees(np.angle(ratio)))))
            if edb <= tol_db and edeg <= tol_deg:
                keep, err_db, err_deg = trial, edb, edeg
    num, den = _poly(res[keep], poles[keep])
    return AxisTF(axis=axis, output=out, input=inp, num=num, den=den, poles=list(poles[keep]),
                  residues=list(res[keep]), max_error_db=err_db, max_error_deg=err_deg)


def transfer_functions(A, B, reduce=False, **kw):
    """All three axes: dict axis -> AxisTF."""
    return {ax: axis_tf(A, B, ax, reduce=reduce, **kw) for ax in AXES}
