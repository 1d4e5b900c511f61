"""The study's warm-up helper (cosim.warmup): the GUID check beside preload, the background
pre-build into the object cache, the early figures, and no process left behind."""

import os
import time
from pathlib import Path

import numpy as np
import pytest

from cosim import study as study_mod, warmup
from cosim.caseplant import build_case_fmu, case_plant
from cosim.errors import CosimError


def _gone(pid):
    """Whether no process of the group ``pid`` (the helper and what it started) is left."""
    try:
        os.killpg(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _objects(cache):
    return sorted(p.name for p in Path(cache).glob("*.o"))


@pytest.mark.cbuild
def test_the_prebuild_fills_a_fresh_cache_with_every_object_the_case_builds(tmp_path, monkeypatch):
    from cosim.fly_study import current_fmu

    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    study = tmp_path / "study"
    options = study_mod.StudyOptions()
    helper = warmup.prebuild([(study, options, [("side-step", 1)])], [[("side-step", 1)]], options)
    try:
        assert warmup.checked_fmu(helper) == current_fmu()  # the same answer as the check here
        deadline = time.monotonic() + 5
        while os.getpriority(os.PRIO_PROCESS, helper.pid) != 19 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert os.getpriority(os.PRIO_PROCESS, helper.pid) == 19  # the builds take only idle CPU
        deadline = time.monotonic() + 120
        while len(_objects(cache)) < 3 and time.monotonic() < deadline:  # wrapper, model_ode, model_data
            time.sleep(0.05)
        assert len(_objects(cache)) == 3
    finally:
        helper.close()
    assert _gone(helper.pid) and not Path(helper.scratch).exists()
    assert not study.exists()  # it built in its scratch folder, not in the study's
    before = _objects(cache)
    made = case_plant("side-step", 1, "roll", "mean")
    fmu = build_case_fmu(made.plant, "roll", tmp_path / "case")
    assert fmu.is_file()
    assert _objects(cache) == before  # the case compiled nothing: every object was there


class _Recorded(warmup.Helper):  # every helper a study starts
    made = []

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.made.append(self)


@pytest.mark.slow
@pytest.mark.cbuild
def test_a_one_case_study_prebuilds_its_objects_and_leaves_no_process(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(cache))
    monkeypatch.setattr(warmup, "Helper", _Recorded)
    _Recorded.made.clear()
    table = study_mod.run_study(tmp_path / "s", mtes=("hover-turn",), levels=(1,), workers=2)
    assert set(table.status) <= {"ok", "infeasible"}
    assert len(_Recorded.made) == 2  # the pre-build and the drawer
    for helper in _Recorded.made:
        assert _gone(helper.pid) and not (helper.scratch and Path(helper.scratch).exists())
    # the pre-build and the case compiled the same three objects: none twice, none other
    assert len(_objects(cache)) == 3
    assert (tmp_path / "s" / "fly_hover-turn.png").stat().st_size > 5000  # drawn by the helper


@pytest.mark.parametrize("error", [KeyboardInterrupt, CosimError])
def test_an_interrupt_or_an_error_in_the_study_kills_the_helper(tmp_path, monkeypatch, error):
    monkeypatch.setenv("COSIM_OBJECT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(warmup, "Helper", _Recorded)
    _Recorded.made.clear()

    def stop(engine):
        raise error("stopped")

    monkeypatch.setattr(study_mod, "preload", stop)
    with pytest.raises(error):
        study_mod.run_study(tmp_path / "s", mtes=("quick-hop",), levels=(1, 2), workers=2)
    (helper,) = _Recorded.made  # the pre-build (the drawer starts after preload)
    assert _gone(helper.pid) and not Path(helper.scratch).exists()


def test_no_helper_without_a_case_to_run_and_a_nonlinear_fmu_to_check(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    options = study_mod.StudyOptions(nonlinear_fmu="given.fmu")
    runs = [(tmp_path, options, [("quick-hop", 1)])]
    assert warmup.prebuild(runs, [[]], options) is None


def test_a_flight_flown_ahead_is_the_flight_the_case_flies_to_the_bit(tmp_path, monkeypatch):
    """Without an object cache the helper still flies the first cases' inverse simulations; a
    case takes that flight (cosim.preflight) and gets what its own inverse.fly would give."""
    from cosim import inverse, preflight

    monkeypatch.setenv("COSIM_OBJECT_CACHE", "off")
    options = study_mod.StudyOptions(nonlinear_fmu="given.fmu")
    case = ("hover-turn", 1)
    helper = warmup.prebuild([(tmp_path, options, [case])], [[case]], options, ahead=1)
    try:
        deadline = time.monotonic() + 60
        while not list(Path(helper.scratch).glob("inverse-*.pkl")) and time.monotonic() < deadline:
            time.sleep(0.05)
        preflight.use(helper.scratch)
        inverse.clear_cache()
        flying = []
        monkeypatch.setattr(inverse, "solve", lambda *a, **k: flying.append(a) or pytest.fail("flew it again"))
        assert preflight.take(*case)
        taken = inverse.fly(*case)
        assert not flying
        assert not preflight.take("hover-turn", 2)  # not flown ahead: the case flies it (and says so)
        assert list(Path(helper.scratch).glob("inverse-hover-turn-L2-*.taken"))
    finally:
        preflight.use(None)
        helper.close()
        monkeypatch.undo()
        inverse.clear_cache()
    own = inverse.fly(*case)
    assert taken is not own and taken.path.name == own.path.name and taken.trim.x.tolist() == own.trim.x.tolist()
    for name in ("time_s", "controls_rad", "states", "position_m", "iterations", "residual"):
        assert np.array_equal(getattr(taken, name), getattr(own, name)) and not getattr(taken, name).flags.writeable
    assert np.array_equal(taken.reference().angle_rad, own.reference().angle_rad)


def test_an_mte_figure_is_asked_for_once_its_last_case_is_done(tmp_path):
    asked = []

    class Fake:
        def ask(self, request):
            asked.append(request[2:])

        def answer(self, request, timeout_s=None):
            return [f"fly_{request[2]}.png"]

    cases = [("quick-hop", 1), ("quick-hop", 2), ("slalom", 1), ("slalom", 2)]
    todo = [("quick-hop", 2), ("slalom", 1), ("slalom", 2)]  # quick-hop L1 finished in an earlier run
    drawn, finished = warmup.early_figures(Fake(), tmp_path, cases, todo)
    finished(("slalom", 2))
    assert asked == []
    finished(("quick-hop", 2))
    assert asked == [("quick-hop", (1, 2))]  # every level of the MTE, the one resumed too
    finished(("slalom", 1))
    assert asked == [("quick-hop", (1, 2)), ("slalom", (1, 2))]
    assert {m: f() for m, f in drawn.items()} == {"quick-hop": ["fly_quick-hop.png"], "slalom": ["fly_slalom.png"]}


def _silent(conn, seconds):
    time.sleep(seconds)


def test_a_helper_that_does_not_answer_in_time_is_stopped():
    with warmup.Helper(_silent, 30) as helper:  # never answers
        helper.ask(("fly", "x", "slalom", (1,)))
        t0 = time.monotonic()
        assert helper.answer(("fly", "x", "slalom", (1,)), timeout_s=0.2) is None
        assert time.monotonic() - t0 < 5 and _gone(helper.pid)
