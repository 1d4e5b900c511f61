"""The compiled lockstep loop (cosim.compiled) gives the fmpy loop's history (issue 6); the plant protocol."""

import numpy as np
import pytest

from cosim import master
from cosim.errors import CosimError
from cosim.plant import Plant
from cosim.reference import builtin


@pytest.mark.parametrize("params", [(0.2, 0.35, 0.5, 0.15), (0.3, 0.1, 1.2, 0.1234), (0.1, 0.6, 0.1, 0.0)])
def test_compiled_equals_fmpy(pitch_fmu, params):
    kp, tl, ti, tau = params
    ref = builtin()
    with Plant(pitch_fmu) as p:
        a = master.simulate(p, ref, kp, tl, ti, tau_s=tau, engine="fmpy")
        b = master.simulate(p, ref, kp, tl, ti, tau_s=tau, engine="compiled")
        c = master.simulate(p, ref, kp, tl, ti, tau_s=tau, engine="fmpy")
    assert np.max(np.abs(a.response_rad - b.response_rad)) <= 1e-12
    assert np.max(np.abs(a.pilot_output_rad - b.pilot_output_rad)) <= 1e-12
    assert np.array_equal(a.response_rad, c.response_rad)
    assert np.abs(a.response_rad).max() > 0.1


def test_auto_picks_compiled_for_native_and_fmpy_for_pythonfmu(pitch_fmu, pitch_ref_fmu):
    with Plant(pitch_fmu) as p:
        assert master.resolve_engine(p, "auto") == ("compiled", "")
    with Plant(pitch_ref_fmu) as p:
        engine, notice = master.resolve_engine(p, "auto")
        assert engine == "fmpy" and "Python" in notice and "\n" not in notice
        with pytest.raises(CosimError, match="compiled engine cannot run"):
            master.resolve_engine(p, "compiled")


def test_unknown_engine(pitch_fmu):
    with Plant(pitch_fmu) as p, pytest.raises(CosimError, match="engine must be"):
        master.resolve_engine(p, "turbo")


def test_native_and_reference_fmus_agree_in_closed_loop(pitch_fmu, pitch_ref_fmu):
    ref = builtin()
    with Plant(pitch_fmu) as p:
        a = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="compiled")
    with Plant(pitch_ref_fmu) as p:
        b = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="fmpy")
    assert np.max(np.abs(a.response_rad - b.response_rad)) < 1e-6


def test_compiled_equals_fmpy_on_fmi3(pitch_fmu, pitch_fmi3_fmu):
    ref = builtin()
    with Plant(pitch_fmi3_fmu) as p:
        assert p.fmi_major == 3
        a = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="fmpy")
        b = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="compiled")
    with Plant(pitch_fmu) as p:
        c = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="compiled")
    assert np.max(np.abs(a.response_rad - b.response_rad)) <= 1e-12
    assert np.array_equal(b.response_rad, c.response_rad)  # FMI 3 and FMI 2 builds of one model


@pytest.mark.libcosim
def test_plant_compiled_loop_and_libcosim_speak_the_plant_protocol(pitch_fmu):
    from cosim.compiled import CompiledLoop
    from cosim.libcosim import LibcosimSpec
    from cosim.plant import PlantSpec
    from cosim.protocol import NativePlant, SteppedPlant

    ref = builtin()
    with Plant(pitch_fmu) as p:
        loop = p.compiled_loop()
        assert isinstance(p, NativePlant) and isinstance(loop, SteppedPlant) and isinstance(loop, CompiledLoop)
        a = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="compiled")
        assert p.compiled_loop() is loop  # made once per load of the FMU
        # the loop steps through its plant when driven one step at a time
        b = master.simulate(loop, ref, 0.2, 0.35, 0.5, engine="fmpy")
        assert loop.spec == p.spec and loop.path == p.path
    assert np.max(np.abs(a.response_rad - b.response_rad)) <= 1e-12
    lc = LibcosimSpec(PlantSpec(str(pitch_fmu))).open()
    try:
        assert isinstance(lc, SteppedPlant) and not isinstance(lc, NativePlant)
        assert master.resolve_engine(lc, "auto")[0] == "fmpy"
        with pytest.raises(CosimError, match="compiled engine cannot run.*not stepped through fmpy"):
            master.resolve_engine(lc, "compiled")
    finally:
        lc.close()


def test_compiled_run_returns_a_loop_run(pitch_fmu):
    from cosim.protocol import LoopRun

    ref = builtin()
    t = master.grid(ref, 0.01)
    with Plant(pitch_fmu) as p:
        p.reset()
        run = p.compiled_loop().run(t, ref.sample(t), 0.2, 0.35, 0.5, 0.15, 0.1, 0.01)
        hist = master.simulate(p, ref, 0.2, 0.35, 0.5, engine="compiled")
    assert isinstance(run, LoopRun)
    assert np.array_equal(run.response_rad, hist.response_rad)
    assert np.array_equal(run.pilot_output_rad, hist.pilot_output_rad)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["pitch_fmu", "pitch_fmi3_fmu"])
def test_preload_readies_the_very_loop_a_plant_runs(which, request):
    """In a fresh process, ``preload(*loop_kind(plant))`` compiles (or loads) the loop, and a
    run of that plant then needs nothing new: the argument types preload uses are the ones a
    real run passes (else workers forked after the preload would still load the loop each)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from cosim import compiled, master\n"
        "from cosim.plant import Plant\n"
        "from cosim.reference import builtin\n"
        "with Plant(sys.argv[1]) as plant:\n"
        "    kind = compiled.loop_kind(plant)\n"
        "    assert not compiled.lockstep.signatures\n"
        "    compiled.preload(*kind)\n"
        "    ready = list(compiled.lockstep.signatures)\n"
        "    master.simulate(plant, builtin(), 0.2, 0.35, 0.5, engine='compiled')\n"
        "    if kind[0] == 2:  # and a fit's run (cosim.compiled_run.fly_cost)\n"
        "        from cosim import compiled_run\n"
        "        fused = list(compiled_run.fly_cost.signatures)\n"
        "        course = master.Course.of(builtin(), 0.01)\n"
        "        cost = master.TrackingCost(master.cost_weights(course.time_s), course.reference_rad)\n"
        "        master.Flight(plant, course, 'compiled').cost(cost, 0.2, 0.35, 0.5, 0.15, 0.1, 0.01)\n"
        "        assert len(fused) == 1 and list(compiled_run.fly_cost.signatures) == fused\n"
        "    print(kind[0], len(ready), ready == list(compiled.lockstep.signatures))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(request.getfixturevalue(which))], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # an FMI 2 plant's loop is also compiled into a fit's run (cosim.compiled_run.fly_cost) with
    # the FMU's functions as addresses: a second signature when that is compiled, none when loaded
    major, ready, same = proc.stdout.split()
    assert major == ("2" if which == "pitch_fmu" else "3") and same == "True"
    assert ready in (("1", "2") if which == "pitch_fmu" else ("1",))
