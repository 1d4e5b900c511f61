"""Fixed-iteration forms of the flight model's iterative solves, for tracing (``ops.traced``).

A CasADi expression graph cannot loop until convergence, so each solve of cosim/heli/rotor.py
has here the same iteration, run a fixed number of times and frozen (every later iterate
masked by ``ops.where``) from the iteration at which the numeric loop returns or breaks: the
traced root is then the numeric one wherever the numeric loop stops within the fixed count.
The counts below are chosen so (tests/test_nonlinear_fmu.py holds the traced flight model
equal to the numeric one over the flight envelope, the tail rotor's vortex-ring region
included).
"""

from cosim.heli.ops import ops

#: Iterations of the fixed solves: each freezes once the numeric loop would
#: have returned, so these are upper bounds on the numeric loops' counts over the envelope
#: (tests/test_nonlinear_fmu.py holds the traced roots equal to the numeric ones).
TRACED_GLAUERT_ITER = 60
# the numeric inflow Newton takes at most 7 steps over the 1000 envelope samples of the test
TRACED_NEWTON_ITER = 25
TRACED_BRACKET_ITER = 2
TRACED_ILLINOIS_ITER = 15




#: Newton iterations traced inline; the rest in chunks skipped once done (``ops.unless``).
NEWTON_INLINE = 7
NEWTON_CHUNK = 6


def _newton_iter(nu, last, done, step, consts):
    st = step(*consts, nu)
    nu = ops.where(done, lambda: nu, lambda: nu - st)
    last = ops.where(done, lambda: last, lambda: st)
    done = ops.logical_or(done, ops.fabs(st) < 1e-15)
    return nu, last, done


def newton_fixed(step, nu, consts=()):
    """``nu -= step(*consts, nu)`` TRACED_NEWTON_ITER times, frozen after the first step below
    1e-15 (the Newton loop of ``cosim.heli.rotor._newton_inflow``); returns (nu, last step)."""
    def chunk(*args):
        state, cs = args[:3], args[3:]
        for _ in range(NEWTON_CHUNK):
            state = _newton_iter(*state, step, cs)
        return state

    state = (nu, 1.0, 0)
    for _ in range(NEWTON_INLINE):
        state = _newton_iter(*state, step, consts)
    for _ in range((TRACED_NEWTON_ITER - NEWTON_INLINE) // NEWTON_CHUNK):
        state = ops.unless("newton_chunk", state[2], chunk, state, consts)
    return state[0], state[1]


#: Glauert iterations traced inline; the rest run in chunks skipped once the solve is done
#: (``ops.unless``): Newton converges in a few, and the generated C then skips the rest.
GLAUERT_INLINE = 6
GLAUERT_CHUNK = 6


def _glauert_step(g, lo, hi, done, X, M):
    """One iteration of :func:`glauert_fixed`: ``(g, lo, hi, done)``."""
    w = ops.where
    d = g - X
    q = d * d + M * M
    f = g * g * q - 1.0
    at_root = f == 0.0
    hi_n = w(f > 0.0, lambda: g, lambda: hi)
    lo_n = w(f > 0.0, lambda: lo, lambda: g)
    df = 2.0 * g * (q + g * d)
    gn = w(df > 0.0, lambda: g - f / df, lambda: lo_n - 1.0)
    inside = ops.logical_and(lo_n < gn, gn < hi_n)
    gn = w(inside, lambda: gn, lambda: 0.5 * (lo_n + hi_n))
    close = ops.fabs(gn - g) <= 1e-15 * g
    g_n = w(at_root, lambda: g, lambda: gn)
    g = w(done, lambda: g, lambda: g_n)
    lo = w(ops.logical_or(done, at_root), lambda: lo, lambda: lo_n)
    hi = w(ops.logical_or(done, at_root), lambda: hi, lambda: hi_n)
    done = ops.logical_or(done, ops.logical_or(at_root, close))
    return g, lo, hi, done


def _glauert_chunk(g, lo, hi, done, X, M):
    state = (g, lo, hi, done)
    for _ in range(GLAUERT_CHUNK):
        state = _glauert_step(*state, X, M)
    return state


def glauert_fixed(X, M):
    """``cosim.heli.vrs.glauert`` (the root of g^2 ((g - X)^2 + M^2) = 1 by Newton kept in
    its bracket) in TRACED_GLAUERT_ITER iterations, frozen where the loop returns."""
    hi = ops.max2(X, 0.0) + 1.0
    state = (hi, 0.0, hi, 0)
    for _ in range(GLAUERT_INLINE):
        state = _glauert_step(*state, X, M)
    for _ in range((TRACED_GLAUERT_ITER - GLAUERT_INLINE) // GLAUERT_CHUNK):
        state = ops.unless("glauert_chunk", state[3], _glauert_chunk, state, (X, M))
    return state[0]


#: Illinois iterations traced inline; the rest in chunks skipped once done (``ops.unless``).
ILLINOIS_INLINE = 3
ILLINOIS_CHUNK = 3


def _illinois_step(a, ha, b, hb, done, result, h, consts):
    """One Illinois step of :func:`illinois_fixed`: ``(a, ha, b, hb, done, result)``."""
    w = ops.where
    c = (a * hb - b * ha) / (hb - ha)
    hc = h(c, *consts)
    hit = hc == 0.0
    flip = hc * hb < 0.0
    a_n = w(flip, lambda: b, lambda: a)
    ha_n = w(flip, lambda: hb, lambda: ha * 0.5)
    b_n, hb_n = c, hc
    conv = ops.fabs(b_n - a_n) <= 1e-14 * ops.max2(1.0, ops.fabs(b_n))
    result = w(done, lambda: result, lambda: c)
    a, ha = w(done, lambda: a, lambda: a_n), w(done, lambda: ha, lambda: ha_n)
    b, hb = w(done, lambda: b, lambda: b_n), w(done, lambda: hb, lambda: hb_n)
    done = ops.logical_or(done, ops.logical_or(hit, conv))
    return a, ha, b, hb, done, result


def illinois_fixed(h, nu, consts=()):
    """The bracketed root of the increasing ``h(v, *consts)`` near ``nu``
    (``cosim.heli.vrs.vrs_inflow``: a step -h(nu), doubled TRACED_BRACKET_ITER times at most,
    then TRACED_ILLINOIS_ITER Illinois steps), frozen where the loop returns."""
    w = ops.where
    a, ha = nu, h(nu, *consts)
    exact = ha == 0.0
    d = -ha * (1.0 + 1e-9) - ops.copysign(1e-15, ha)
    b = a + d
    hb = h(b, *consts)
    for _ in range(TRACED_BRACKET_ITER):
        more = ha * hb > 0.0
        a_n, ha_n, d_n = b, hb, d * 2.0
        b_n = a_n + d_n
        hb_n = h(b_n, *consts)
        a, ha, d = w(more, lambda: a_n, lambda: a), w(more, lambda: ha_n, lambda: ha), w(more, lambda: d_n, lambda: d)
        b, hb = w(more, lambda: b_n, lambda: b), w(more, lambda: hb_n, lambda: hb)

    def chunk(*args):
        state, cs = args[:6], args[6:]
        for _ in range(ILLINOIS_CHUNK):
            state = _illinois_step(*state, h, cs)
        return state

    state = (a, ha, b, hb, exact, b)
    for _ in range(ILLINOIS_INLINE):
        state = _illinois_step(*state, h, consts)
    for _ in range((TRACED_ILLINOIS_ITER - ILLINOIS_INLINE) // ILLINOIS_CHUNK):
        state = ops.unless("illinois_chunk", state[4], chunk, state, consts)
    return w(exact, lambda: nu, lambda: state[5])
