"""The elementwise and scalar work of :meth:`cosim.heli.rotor.MainRotor.loads` (numeric form)
compiled, the same numbers as the numpy and Python expressions it replaces, to the bit.

``MainRotor.loads`` evaluates some 40 numpy expressions on rows of 24 quadrature points (8
azimuths times 3 radial Gauss points) between its BLAS calls (the projections, the flapping's
3x3 solve, the azimuth and span sums); each cost a numpy call's overhead for a few dozen
flops. :func:`flap_rows` forms what the harmonic balance needs, :func:`balance` its matrix and
right-hand sides, :func:`load_rows` the integrands of the in-plane forces and torque, and
:func:`glauert_root` is the Newton loop on Glauert's inflow (a Python loop of some 40 steps a
call before). Each does the same IEEE operations on the same operands in the same order as
the expressions it replaces (written beside the lines), so the results are those doubles,
signs of zero included: numba compiles without fast-math, so it neither reassociates nor
contracts a product and a sum into a fused multiply-add (tests/test_heli_fastpath.py holds
each kernel to its numpy or Python form bit for bit). Every dot product stays numpy's
(``ndarray.dot``, OpenBLAS, whose kernels sum in an order of their own) and the solve
``np.linalg.solve``: only elementwise operations are here.

The row kernels work in place on one float64 array ``buf`` of shape (``ROWS``, n) that the
rotor owns (a numba call's cost grows with each array it is given): the rows below, the
constants written once by :func:`constant_rows`. The signatures are explicit, so that the
kernels are compiled (or read from numba's cache) on import, before a study's cases fork.
"""

import math

import numba

__all__ = ["ROWS", "constant_rows", "flap_rows", "load_rows", "balance", "glauert_root", "glauert_nu",
           "UTW", "UT2T", "UTP", "UT", "UTRC", "W", "UPQ", "THETA", "EX", "EY", "DR"]

# rows written by flap_rows: uT W (3 rows), uT^2 theta, uT upq, uT, uT rc (the 7 rows the
# projections read, in the order of the numpy form's Q), W (3 rows), upq, theta
UTW, UT2T, UTP, UT, UTRC, W, UPQ, THETA = 0, 3, 4, 5, 6, 7, 10, 11
# rows written by load_rows: the integrands of C_X, C_Y and C_Q
EX, EY, DR = 12, 13, 14
# constants: the quadrature points' cos psi, cos^2, sin cos, sin psi, -sin psi, rbar sin,
# rbar cos, rbar and the built-in twist at rbar
_C, _CC, _SC, _S, _NS, _RS, _RC, _R, _TR = range(15, 24)
ROWS = 24


def constant_rows(buf, s, c, r, tr):
    """Write the constant rows of ``buf`` from the quadrature points' sin psi ``s``, cos psi
    ``c``, rbar ``r`` and twist ``tr`` (rad) (the rotor's own products: c c, s c, r s, r c)."""
    for row, v in ((_C, c), (_CC, c * c), (_SC, s * c), (_S, s), (_NS, -s), (_RS, r * s), (_RC, r * c),
                   (_R, r), (_TR, tr)):
        buf[row] = v


@numba.njit("void(float64[:, ::1], float64, float64, float64, float64, float64, float64)", cache=True, nogil=True)
def flap_rows(buf, mu, pbar, qbar, th0, th1s, th1c):
    """The harmonic balance's rows for advance ratio ``mu``, rates ``pbar``, ``qbar`` (on
    Omega) and pitch ``th0``, ``th1s``, ``th1c`` (rad) (see the module docstring for the rows)."""
    for j in range(buf.shape[1]):
        c, s, rs, rc = buf[_C, j], buf[_S, j], buf[_RS, j], buf[_RC, j]
        uT = s * mu + buf[_R, j]                          # mu s + r
        w0 = c * mu                                       # mu c
        w1 = buf[_CC, j] * mu + -rs                       # mu cc - rs
        w2 = buf[_SC, j] * mu + rc                        # mu sc + rc
        upq = -(rs * pbar + rc * qbar)                    # -(pbar rs + qbar rc)
        theta = buf[_TR, j] + th0 + c * th1c + s * th1s   # tr + th0 + th1c c + th1s s
        buf[UTW, j] = w0 * uT
        buf[UTW + 1, j] = w1 * uT
        buf[UTW + 2, j] = w2 * uT
        buf[UT2T, j] = uT * uT * theta
        buf[UTP, j] = upq * uT
        buf[UT, j] = uT
        buf[UTRC, j] = rc * uT
        buf[W, j] = w0
        buf[W + 1, j] = w1
        buf[W + 2, j] = w2
        buf[UPQ, j] = upq
        buf[THETA, j] = theta


@numba.njit("void(float64[:, ::1], float64[::1], float64, float64, float64, float64, float64, float64)",
            cache=True, nogil=True)
def load_rows(buf, bW, lam, lam1c, b0, b1c, b1s, dl):
    """The in-plane force and torque integrands for the flapping ``b0``, ``b1c``, ``b1s``
    (rad), its product with W ``bW`` (numpy's, a BLAS call), the inflow ``lam`` and its
    gradient ``lam1c``, and ``dl`` = delta / a (rows written after :func:`flap_rows`)."""
    for j in range(buf.shape[1]):
        c, s, uT, theta = buf[_C, j], buf[_S, j], buf[UT, j], buf[THETA, j]
        uP = buf[_RC, j] * lam1c + lam + buf[UPQ, j] + bW[j]   # rc lam1c + lam + upq + beta W
        uPuT = uP * uT
        ell = buf[UT2T, j] - uPuT
        d = uPuT * theta - uP * uP + uT * dl * uT
        bl = (c * b1c + b0 + s * b1s) * ell
        buf[EX, j] = bl * c - d * s                            # bl c - d s
        buf[EY, j] = bl * buf[_NS, j] - d * c                  # bl (-s) - d c
        buf[DR, j] = d * buf[_R, j]                            # d r


@numba.njit("UniTuple(float64, 2)(float64, float64, float64, float64, float64, float64)", cache=True, nogil=True)
def glauert_root(ct_a, ct_l, mu, mu_z, kappa, nu):
    """``(nu, step)``: the Newton iteration of :func:`cosim.heli.rotor._newton_inflow` on
    Glauert's form nu = C_T / (2 sqrt(mu^2 + (nu - mu_z)^2)), C_T = ct_a + ct_l (kappa nu - mu_z),
    from ``nu``, with its last step: the same float operations in the same order as that
    Python loop (numba's float arithmetic and sqrt are IEEE's, as Python's are; a zero
    divisor raises ZeroDivisionError in both)."""
    mu2, k_ctl, unit = mu * mu, kappa * ct_l, kappa == 1.0
    step = 0.0
    for _ in range(50):
        dm = nu - mu_z
        ct = ct_a + ct_l * (dm if unit else kappa * nu - mu_z)
        s2 = mu2 + dm * dm
        if s2 > 1e-12:
            s_2 = 2.0 * math.sqrt(s2)
            step = (nu - ct / s_2) / (1.0 - k_ctl / s_2 + ct * dm / (s_2 * s2))
        else:
            s = 1e-6
            step = (nu - ct / (2.0 * s)) / (1.0 - k_ctl / (2.0 * s) + ct * dm / 2e-18)
        a = abs(step)
        if a > 0.05:
            step = math.copysign(0.05, step)
            nu -= step
        else:
            nu -= step
            if a < 1e-15:
                break
    return nu, step


@numba.njit("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[::1], float64, float64, float64, float64)",
            cache=True, nogil=True)
def balance(A, G, F, pv, half_gamma, lb2, pbar, qbar):
    """The harmonic balance's matrix and right-hand sides in ``A`` (6, 3): rows 0-2
    M = half_gamma G + diag(lb2, lb2 - 1, lb2 - 1), rows 3-5 the columns
    half_gamma (F0 - F1) + (0, 2 pbar, -2 qbar), -half_gamma F2, -half_gamma pv, from the
    projections ``G``, ``F`` and ``pv`` (numpy's), entry by entry as the numpy form had them."""
    lb1, nhg = lb2 - 1.0, -half_gamma
    for i in range(3):
        for j in range(3):
            A[i, j] = G[i, j] * half_gamma
    A[0, 0] = G[0, 0] * half_gamma + lb2
    A[1, 1] = G[1, 1] * half_gamma + lb1
    A[2, 2] = G[2, 2] * half_gamma + lb1
    for i in range(3):
        A[3 + i, 0] = (F[i, 0] - F[i, 1]) * half_gamma
        A[3 + i, 1] = F[i, 2] * nhg
        A[3 + i, 2] = pv[i] * nhg
    A[4, 0] = (F[1, 0] - F[1, 1]) * half_gamma + 2.0 * pbar
    A[5, 0] = (F[2, 0] - F[2, 1]) * half_gamma - 2.0 * qbar


@numba.njit("float64(float64, float64, float64, float64, float64, float64, boolean)", cache=True, nogil=True)
def glauert_nu(ct_a, ct_l, mu, mu_z, kappa, nu, vortex_ring):
    """:func:`glauert_root`'s root alone: ``cosim.heli.rotor._newton_inflow`` with
    ``vortex_ring=False`` (its flag is taken, and must be False, so that the two are called
    alike)."""
    return glauert_root(ct_a, ct_l, mu, mu_z, kappa, nu)[0]
