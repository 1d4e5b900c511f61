"""The fit's fast paths equal the reference routes bit for bit: the engine decided once
(master.Flight), the compiled cost (TrackingCost), the pilot's coefficients, SLSQP's forward
differences (cosim.fit.fdiff) and the margins' unwrap and crossings."""

import math
import sys
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.optimize._numdiff import approx_derivative

from cosim import master, watchdog
from cosim.compiled_cost import pairwise_sum
from cosim.errors import CosimError
from cosim.protocol import FMUError
from cosim.fit.fdiff import ForwardDifferences
from cosim.margins import PlantResponse, pilot_margins, unwrap_phase
from cosim.pilot import loop_coefficients, zoh_delay_coefficients
from cosim.reference import builtin
from cosim.units import DEG_PER_RAD


# -- a fit's run in one compiled call (cosim.compiled_run, cosim.compiled_pilot) --------------

def _random_pilots(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        TI = 10 ** rng.uniform(-2, 0.5)
        yield (10 ** rng.uniform(-2, 1), 10 ** rng.uniform(-2, 0.5), TI, float(rng.choice([0.15, 0.155, 0.0, 0.1, rng.uniform(0, 0.3)])),
               float(rng.choice([0.1, 0.0, TI, rng.uniform(0.01, 0.3)])), float(rng.choice([0.01, 0.005, 0.02])))


def test_compiled_coefficients_are_loop_coefficients_to_the_bit():
    from cosim.compiled_pilot import COEFFICIENTS, agrees, coefficients, numpy_gemv, ranges

    gemv = numpy_gemv()
    assert gemv and agrees(gemv)  # numpy's own dgemv found (else the fit keeps the Python route)
    lows, exclusive, highs = ranges()
    out = np.zeros(COEFFICIENTS)
    refused = 0
    pilots = list(_random_pilots(3000, 3)) + [(-0.1, 0.3, 0.5, 0.15, 0.1, 0.01), (0.2, 0.3, 0.0, 0.15, 0.1, 0.01),
                                              (0.2, math.nan, 0.5, 0.15, 0.1, 0.01), (0.2, 0.3, 0.5, -0.01, 0.1, 0.01)]
    for p in pilots:
        m = coefficients(*p, lows, exclusive, highs, gemv, out)
        try:
            a, b_old, b_new, m_ref = loop_coefficients(*p[:3], tau_s=p[3], TN_s=p[4], step_s=p[5])
        except CosimError:
            assert m == -1, p
            refused += 1
            continue
        assert m == m_ref, p
        assert np.array_equal(out[:4], a) and np.array_equal(out[4:6], b_old) and np.array_equal(out[6:8], b_new), p
    assert refused >= 4


def _flight(plant, target=None):
    course = master.Course.of(builtin(), 0.01)
    tracking = master.TrackingCost(master.cost_weights(course.time_s), course.reference_rad if target is None
                                   else target)
    return master.Flight(plant, course, "compiled"), course, tracking


PILOTS = [(0.2, 0.35, 0.5, 0.15, 0.1), (0.5, 0.1, 1.0, 0.15, 0.0), (0.05, 1.2, 0.3, 0.18, 0.12)]


@pytest.mark.cbuild
def test_loop_cost_is_the_flights_cost_to_the_bit(pitch_fmu, fault_fmu):
    from cosim.compiled_run import LoopCost
    from cosim.plant import Plant

    # the pitch plant writes nothing; the fault FMU, unarmed, writes two Real parameters
    for plant in (Plant(pitch_fmu), Plant(fault_fmu, params={"fault": 0.0, "u_limit": 10.0})):
        with plant:
            flight, course, tracking = _flight(plant)
            assert LoopCost.usable(plant, course, tracking) and plant.start_steps() == "initialise"
            fused = LoopCost(plant, course, tracking)
            for p in PILOTS * 2:  # the first run initialises, the others reset; fly() in between
                assert fused(*p, 0.01) == tracking(flight.fly(*p, 0.01).response_rad), p
                assert flight.cost(tracking, *p, 0.01) == tracking(flight.fly(*p, 0.01).response_rad), p
            assert plant.start_steps() == "reset"


@pytest.mark.cbuild
@pytest.mark.parametrize("name", ["discard", "error", "fatal", "nan", "runaway"])
def test_loop_cost_meets_a_fault_as_the_flight_does(fault_fmu, name):
    from cosim.compiled_run import LoopCost
    from cosim.plant import Plant

    code = {"discard": 1, "error": 2, "fatal": 3, "nan": 4, "runaway": 6}[name]
    messages = []
    for fused in (False, True):
        with Plant(fault_fmu, params={"fault": float(code), "fault_step": 50.0}) as plant:
            flight, course, tracking = _flight(plant)
            run = LoopCost(plant, course, tracking) if fused else (lambda *p: tracking(flight.fly(*p).response_rad))
            for _ in range(2):  # the next run after the fault starts afresh and meets it again
                with pytest.raises(FMUError) as exc:
                    run(*PILOTS[0], 0.01)
                messages.append(str(exc.value))
            assert watchdog.board_view()[watchdog.STARTED] == 0.0
    assert messages[:2] == messages[2:] and "\n" not in messages[0]


class _Refusing:
    """A LoopCost whose FMI function ``name`` answers ``status`` (a ctypes callback in its place)."""

    def __new__(cls, plant, course, tracking, name, status):
        import ctypes

        from cosim.compiled_run import CALLS, LoopCost

        class Refusing(LoopCost):
            def _functions(self):
                calls = super()._functions().copy()
                calls[CALLS.index(name)] = ctypes.cast(self.refuse, ctypes.c_void_p).value
                return calls

        fused = Refusing(plant, course, tracking)
        n_args = {"fmi2Reset": 1, "fmi2SetupExperiment": 6, "fmi2SetReal": 4}[name]
        proto = ctypes.CFUNCTYPE(ctypes.c_int, *[ctypes.c_size_t] * n_args) if name != "fmi2SetupExperiment" else \
            ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_size_t, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                             ctypes.c_int, ctypes.c_double)
        fused.refuse = proto(lambda *args: status)
        return fused


def test_loop_cost_after_a_refused_reset_starts_a_fresh_instance(pitch_fmu):
    from cosim.plant import Plant

    with Plant(pitch_fmu) as plant:
        flight, course, tracking = _flight(plant)
        want = tracking(flight.fly(*PILOTS[0], 0.01).response_rad)
        fused = _Refusing(plant, course, tracking, "fmi2Reset", 3)
        assert plant.start_steps() == "reset"
        assert fused(*PILOTS[0], 0.01) == want  # plant.reset(refused=True): a new instance, initialised
        assert plant.start_steps() == "reset"


@pytest.mark.parametrize("name, status", [("fmi2SetupExperiment", 3), ("fmi2SetupExperiment", 2),
                                          ("fmi2SetReal", 4)])
def test_a_failed_compiled_start_is_fmpys_one_line_error(pitch_fmu, name, status):
    from cosim.plant import Plant

    with Plant(pitch_fmu) as plant:
        flight, course, tracking = _flight(plant)
        fused = _Refusing(plant, course, tracking, name, status)
        with pytest.raises(FMUError) as exc:
            fused(*PILOTS[0], 0.01)
        label = {2: "discard", 3: "error", 4: "fatal"}[status]
        assert str(exc.value) == (f"{pitch_fmu}: initialisation failed: {name} failed with status {status} "
                                  f"({label}).")
        # marked as fmpy's path marks it: after Error a new instance, after Fatal a reload
        assert plant.start_steps() == ("" if status >= 3 else "initialise")
        assert flight.cost(tracking, *PILOTS[0], 0.01) == tracking(flight.fly(*PILOTS[0], 0.01).response_rad)


def test_loop_cost_keeps_the_watchdog_board(pitch_fmu):
    from cosim.compiled_run import LoopCost
    from cosim.plant import Plant

    with Plant(pitch_fmu) as plant:
        flight, course, tracking = _flight(plant)
        board = watchdog.board_view()
        board[:] = -1.0
        LoopCost(plant, course, tracking)(*PILOTS[0], 0.01)
        n = course.time_s.size
        assert board[watchdog.STARTED] == 0.0 and board[watchdog.STEP] == n - 1
        assert board[watchdog.T_S] == course.time_s[n - 2]


def test_loop_cost_refuses_a_pilot_out_of_range_in_loop_coefficients_words(pitch_fmu):
    from cosim.compiled_run import LoopCost
    from cosim.plant import Plant

    with Plant(pitch_fmu) as plant:
        flight, course, tracking = _flight(plant)
        with pytest.raises(CosimError) as want:
            flight.fly(0.2, 0.35, -0.5, 0.15, 0.1, 0.01)
        with pytest.raises(CosimError) as got:
            LoopCost(plant, course, tracking)(0.2, 0.35, -0.5, 0.15, 0.1, 0.01)
        assert str(got.value) == str(want.value)


def test_pairwise_sum_is_numpys_sum():
    rng = np.random.default_rng(0)
    for n in list(range(0, 600)) + [1023, 1024, 1025, 4097, 8193, 30001]:
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 6, n)
        assert pairwise_sum(a) == np.sum(a), n


def test_tracking_cost_is_cost_on_to_the_bit():
    rng = np.random.default_rng(1)
    for n in list(range(2, 400)) + list(range(400, 4200, 97)):
        t = np.sort(rng.uniform(0.0, 30.0, n))
        w = master.cost_weights(t)
        r = np.sin(t * rng.uniform(0.1, 3.0)) * rng.uniform(0.01, 1.0)
        y = r + rng.standard_normal(n) * 10.0 ** rng.uniform(-8, 0)
        assert master.TrackingCost(w, r)(y) == master.cost_on(w, r, y), n
    # other types take cost_on itself
    w, r = master.cost_weights(np.arange(5.0)), np.arange(5.0) * 0.1
    y32 = (r * 0.5).astype(np.float32)
    assert master.TrackingCost(w, r)(y32) == master.cost_on(w, r, y32)


def test_flight_flies_what_simulate_flies(pitch_plant):
    ref = builtin()
    course = master.Course.of(ref, 0.01)
    flight = master.Flight(pitch_plant, course)
    for pilot in ((0.2, 0.35, 0.5), (0.3, 0.1, 1.0)):
        a = master.simulate(pitch_plant, ref, *pilot)
        b = flight.fly(*pilot, 0.15, 0.1, 0.01)
        assert np.array_equal(a.response_rad, b.response_rad) and np.array_equal(a.pilot_output_rad,
                                                                                 b.pilot_output_rad)
        assert b.time_s is course.time_s and b.output_unit == a.output_unit
    with pytest.raises(CosimError, match="engine must be"):
        master.Flight(pitch_plant, course, "turbo").fly(0.2, 0.35, 0.5, 0.15, 0.1, 0.01)


def test_simulation_board_is_marked_and_cleared_on_error():
    board = watchdog.board_view()
    with pytest.raises(RuntimeError):
        with watchdog.simulation() as b:
            assert b is board and b[watchdog.STARTED] > 0 and b[watchdog.STEP] == 0.0
            raise RuntimeError("the loop failed")
    assert board[watchdog.STARTED] == 0.0


def test_loop_coefficients_are_the_exact_discretisation_to_the_bit():
    rng = np.random.default_rng(3)
    for _ in range(3000):
        p = (rng.uniform(0.01, 2.0), rng.uniform(0.0, 2.0), rng.uniform(0.05, 3.0),
             rng.choice([0.15, 0.155, rng.uniform(0.0, 0.5)]), rng.choice([0.1, 0.0, rng.uniform(0.0, 0.5)]),
             rng.choice([0.01, 0.005, 0.02]))
        a, bo, bn, m = loop_coefficients(*p)
        Ad, B_old, B_new, _, m2, _ = zoh_delay_coefficients(*(float(v) for v in p))
        assert m == m2
        for got, want in ((a, Ad), (bo, B_old), (bn, B_new)):
            assert got.tobytes() == want.ravel().tobytes()
    with pytest.raises(CosimError, match=r"pilot parameter TI_s = -1 s is outside"):
        loop_coefficients(0.2, 0.3, -1.0)
    with pytest.raises(CosimError, match="pilot parameter Kp must be a finite number"):
        loop_coefficients(math.nan, 0.3, 0.5)


def _box_and_start(rng, n):
    lo = rng.uniform(0.05, 1.0, n)
    hi = lo + rng.uniform(0.01, 0.5, n)
    box = [(float(a), float(b)) for a, b in zip(lo, hi)]
    return box, np.array([0.5 * (a + b) for a, b in box])


def test_forward_differences_are_scipys():
    rng = np.random.default_rng(4)
    for _ in range(300):
        n = int(rng.integers(1, 4))
        box, x = _box_and_start(rng, n)
        # points on, near and inside the bounds: the steps turn back or shrink there
        x = np.array([rng.choice([lo, hi, hi - 3e-8, lo + 1e-8, v]) for (lo, hi), v in zip(box, x)])
        fd = ForwardDifferences(box, 1e-7)
        lb, ub = np.array([b[0] for b in box]), np.array([b[1] for b in box])

        def f(z):
            return float(np.sum(np.sin(3 * z) * np.arange(1, n + 1)) + np.prod(z))

        def g(z):
            return np.array([z[0] - z[-1], np.cos(z).sum()]) / 10.0

        want = approx_derivative(f, x, method="2-point", abs_step=1e-7, f0=f(x), bounds=(lb, ub))
        assert fd.gradient(f, x).tobytes() == np.ascontiguousarray(want).tobytes()
        want = approx_derivative(g, x, method="2-point", abs_step=1e-7, bounds=(lb, ub))
        assert np.array_equal(fd.jacobian(g, x), want) and fd.jacobian(g, x).shape == want.shape


def test_slsqp_takes_the_same_path_with_the_forward_differences():
    rng = np.random.default_rng(5)
    warnings.simplefilter("ignore")
    for _ in range(60):
        n = int(rng.integers(1, 4))
        box, start = _box_and_start(rng, n)
        c0 = rng.uniform(-0.5, 2.0, n)
        runs = []
        for ours in (False, True):
            seen = []

            def f(z):
                seen.append(z.tobytes())
                return float(np.sum((z - c0) ** 2 * np.arange(1, n + 1)) + 0.1 * np.sin(7 * z[0]))

            def con(z):
                return np.array([z[0] - 0.5 * z[-1] - 0.01, 1.0 - 3 * z[0] * z[-1]]) / 10.0

            fd = ForwardDifferences(box, 1e-7)
            cons = {"type": "ineq", "fun": con}
            extra = {}
            if ours:
                cons["jac"] = lambda z: fd.jacobian(con, z)
                extra["jac"] = lambda z: fd.gradient(f, z)
            res = minimize(f, start.copy(), method="SLSQP", bounds=box, constraints=[cons],
                           options={"ftol": 1e-10, "maxiter": 100, "eps": 1e-7}, **extra)
            runs.append((res.x.tobytes(), res.message, sorted(set(seen))))
        assert runs[0] == runs[1]


def _reference_margins(lw, L):
    """The margins as they were computed before the fast path: numpy.unwrap and the crossings
    in numpy scalars."""
    lm = np.log(np.abs(L))
    phase = np.unwrap(np.arctan2(L.imag, L.real))
    out = {"phase_margin_deg": math.nan, "crossover_rad_s": math.nan, "gain_margin_dB": math.nan,
           "phase_crossover_rad_s": math.nan}
    best = math.inf
    for i in np.flatnonzero((lm[:-1] >= 0.0) & (lm[1:] < 0.0)):
        f = lm[i] / (lm[i] - lm[i + 1])
        pm = ((phase[i] + f * (phase[i + 1] - phase[i])) * DEG_PER_RAD + 180.0 + 180.0) % 360.0 - 180.0
        pm = 180.0 if pm == -180.0 else pm
        if pm < best:
            best = pm
            out["phase_margin_deg"] = float(pm)
            out["crossover_rad_s"] = float(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    k = np.floor((phase + math.pi) / (2.0 * math.pi))
    gm_best = math.inf
    for i in np.flatnonzero(k[:-1] != k[1:]):
        f = ((max(k[i], k[i + 1])) * 2.0 * math.pi - math.pi - phase[i]) / (phase[i + 1] - phase[i])
        mag = lm[i] + f * (lm[i + 1] - lm[i])
        if mag < 0.0 and -20.0 * mag / math.log(10.0) < gm_best:
            gm_best = -20.0 * mag / math.log(10.0)
            out["gain_margin_dB"] = float(gm_best)
            out["phase_crossover_rad_s"] = float(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    return out


@pytest.mark.parametrize("route", ["compiled scan", "numpy"])
def test_pilot_margins_are_the_reference_margins_to_the_bit(route, monkeypatch):
    if route == "numpy":  # the route of a process without numba
        monkeypatch.delitem(sys.modules, "numba")
    rng = np.random.default_rng(6)
    records = [{"num": [0.0, 26.0, 10.0], "den": [1.0, 2.5, 1.2, -0.05], "actuator_tau_s": 0.05, "sign": 1.0},
               {"num": [12.0, 1.0], "den": [1.0, 0.8, -0.1, 0.02, 0.001], "actuator_tau_s": 0.05, "sign": -1.0}]
    for record in records:
        P = PlantResponse.from_record(record)
        for _ in range(300):
            kp, tl, ti = rng.uniform(0.05, 2.0), rng.uniform(0.05, 0.8), rng.uniform(0.05, 1.5)
            L = kp * (1 + tl * P.s) / (1 + ti * P.s) * np.exp(-0.15 * P.s) / (1 + 0.1 * P.s) * P.response
            want = _reference_margins(P.log_omega, L)
            got = pilot_margins(P, kp, tl, ti, 0.15, 0.1)
            assert np.array(list(got.values())).tobytes() == np.array([want[k] for k in got]).tobytes()


def test_unwrap_phase_is_numpys_unwrap():
    rng = np.random.default_rng(7)
    values = [-np.pi, np.pi, 0.0, -0.0, 3.0, -3.0, np.nan, 1e-300, -7.5, 12.0, np.nextafter(np.pi, 0)]
    for i in range(2000):
        n = int(rng.integers(2, 40))
        p = rng.choice(values, n) if i % 2 else np.angle(np.exp(1j * np.cumsum(rng.normal(0, 1.5, n))))
        assert unwrap_phase(p).tobytes() == np.unwrap(p).tobytes()


def test_forward_differences_refuse_a_point_outside_the_box_in_scipys_words():
    fd = ForwardDifferences([(0.1, 0.3)], 1e-7)
    with pytest.raises(ValueError, match="violates bound constraints"):
        fd.gradient(lambda z: float(z[0]), np.array([0.5]))
    with pytest.raises(ValueError, match="violates bound constraints"):
        approx_derivative(lambda z: float(z[0]), np.array([0.5]), method="2-point", abs_step=1e-7,
                          bounds=([0.1], [0.3]))


def test_margin_scan_is_numpys_unwrap_and_crossings():
    from cosim.compiled_margins import margin_scan

    rng = np.random.default_rng(8)
    values = [-np.pi, np.pi, 0.0, -0.0, 3.0, -3.0, np.nan, 1e-300, -7.5, 12.0, np.nextafter(np.pi, 0), 1e6]
    for i in range(3000):
        n = int(rng.integers(2, 60))
        raw = rng.choice(values, n) if i % 3 == 0 else np.angle(np.exp(1j * np.cumsum(rng.normal(0, 2.0, n))))
        lm = rng.choice([-1.0, 0.0, -0.0, 1.0, np.nan, 2.5], n) if i % 2 else rng.normal(0, 1, n)
        phase, k, falls, crossings = margin_scan(raw, lm)
        want = np.unwrap(raw)
        want_k = np.floor((want + math.pi) / (2.0 * math.pi))
        assert phase.tobytes() == want.tobytes() and k.tobytes() == want_k.tobytes()
        assert falls == np.flatnonzero((lm[:-1] >= 0.0) & (lm[1:] < 0.0)).tolist()
        assert crossings == np.flatnonzero(want_k[:-1] != want_k[1:]).tolist()


def _without_numba(tmp_path, code, **arrays):
    """Run ``code`` in a fresh interpreter that has not imported numba (the numpy routes of
    cosim.margins), the arrays saved for it as ``data``; returns what it saved as ``out``."""
    import subprocess

    from tests.conftest import ROOT

    np.savez(tmp_path / "in.npz", **arrays)
    script = ("import sys, numpy as np\nimport cosim.margins, cosim.margins_screen\ndata = np.load(sys.argv[1])\n"
              + code + "\nassert 'numba' not in sys.modules\nnp.savez(sys.argv[2], **out)\n")
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    subprocess.run([sys.executable, "-c", script, str(tmp_path / "in.npz"), str(tmp_path / "out.npz")],
                   check=True, env=env, cwd=ROOT)
    return np.load(tmp_path / "out.npz")


def test_compiled_loop_margins_are_the_numpy_routes(tmp_path):
    import numba  # noqa: F401 - cosim.margins takes the compiled route only where numba is loaded

    from cosim.margins import loop_margins

    rng = np.random.default_rng(11)
    w = np.logspace(-1.3, 1.8, 300)
    loops = []
    for i in range(400):
        # log magnitude and phase as random walks through 0 and through odd multiples of pi
        lm = np.cumsum(rng.normal(0, 0.3, w.size)) + rng.uniform(-2, 2)
        ph = np.cumsum(rng.normal(-0.05, 0.4, w.size))
        if i % 4 == 0:
            lm[rng.integers(0, w.size, 5)] = 0.0
        loops.append(np.exp(lm + 1j * ph))
    pr = PlantResponse.from_record({"num": [4.0], "den": [1.0, 0.5, -0.2], "actuator_tau_s": 0.05, "sign": -1})
    for kp, tl, ti in rng.uniform([0.02, 0.05, 0.05], [2.0, 1.5, 1.5], (200, 3)):
        delay, lag = pr.pilot_fixed_factors(0.15, 0.1)
        loops.append(kp * (1 + tl * pr.s) / (1 + ti * pr.s) * delay / lag * pr.response)
    grids = [w] * 400 + [pr.omega_rad_s] * 200
    got = np.array([[loop_margins(g, L)[k] for k in ("phase_margin_deg", "crossover_rad_s", "gain_margin_dB",
                                                      "phase_crossover_rad_s")] for g, L in zip(grids, loops)])
    assert np.isfinite(got[:, 0]).sum() > 300 and np.isfinite(got[:, 2]).sum() > 300
    want = _without_numba(tmp_path, "keys = ('phase_margin_deg', 'crossover_rad_s', 'gain_margin_dB', "
                          "'phase_crossover_rad_s')\nout = {'m': np.array([[cosim.margins.loop_margins(w, L)[k] for k "
                          "in keys] for w, L in zip(data['w'][:400], data['a'])] + [[cosim.margins.loop_margins(data['wp'], L)[k] "
                          "for k in keys] for L in data['b']])}", w=np.array([w] * 400), a=np.array(loops[:400]),
                          wp=pr.omega_rad_s, b=np.array(loops[400:]))["m"]
    assert got.tobytes() == want.tobytes()


def test_screen_margins_compiled_are_the_numpy_route(tmp_path):
    import numba  # noqa: F401

    from cosim.margins_screen import pilot_margins_batch

    rec = {"num": [4.0], "den": [1.0, 0.5, -0.2], "actuator_tau_s": 0.05, "sign": -1}
    X = np.random.default_rng(12).uniform([0.02, 0.05, 0.05], [2.0, 1.5, 1.5], (500, 3))
    got = np.array([pilot_margins_batch(PlantResponse.from_record(rec), X, 0.15, 0.1, stride=st) for st in (1, 4)])
    assert np.isfinite(got[:, 0]).sum() > 600 and np.isfinite(got[:, 1]).sum() > 600
    want = _without_numba(tmp_path, f"rec = {rec!r}\nout = {{'m': np.array([cosim.margins_screen.pilot_margins_batch("
                          "cosim.margins.PlantResponse.from_record(rec), data['x'], 0.15, 0.1, stride=st) "
                          "for st in (1, 4)])}", x=X)["m"]
    assert got.tobytes() == want.tobytes()
