"""Reliability, second round (issue 16): output folders, aircraft data, option guards, one run
per folder, signals, and the per-simulation watchdog against a hanging FMU.

The fault FMU's hang mode and the watchdog have their own file (tests/test_watchdog.py); the
soak test is tests/test_soak.py.
"""

import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import pytest
from click.testing import CliRunner

from cosim.cli import main
from cosim.errors import CosimError
from tests.conftest import ROOT
from tests.faults import finished_case

DEMO = str(ROOT / "cosim" / "data" / "demo_reference.csv")
LYNX = ROOT / "cosim" / "data" / "lynx.json"


def run(*args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = CliRunner().invoke(main, [str(a) for a in args])
    result.warnings = [str(w.message) for w in caught]
    return result


def assert_one_line(result, *fragments, code=2):
    assert result.exit_code == code, result.output
    assert isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output and not result.warnings, (result.output, result.warnings)
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.output
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


# -- 1. output paths, checked before any work, in every command ---------------------------------

def bad_outs(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return {"/proc/x": "refuses new files", f"{a_file}/sub": "is a file, not a folder",
            str(tmp_path / ("n" * 300)): "bytes long", str(a_file): "is a file"}


COMMANDS = {
    "fit": ["fit", "--fmu", "F", "--reference", DEMO],
    "simulate": ["simulate", "--fmu", "F", "--reference", DEMO, "--kp", 0.2, "--tl", 0.3, "--ti", 0.5],
    "study": ["study"],
    "mte": ["mte", "quick-hop"],
    "inverse": ["inverse", "quick-hop"],
    "heli trim": ["heli", "trim", "--speed", 0],
    "heli linearise": ["heli", "linearise", "--speed", 0],
    "heli plants": ["heli", "plants"],
    "crosscheck": ["crosscheck", "F", "--reference", DEMO],
    "build-fmus": ["build-fmus"],
}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_an_output_path_that_cannot_be_written_is_one_line_before_any_work(tmp_path, pitch_fmu, name):
    before = sorted(p.name for p in tmp_path.iterdir())
    for out, fragment in bad_outs(tmp_path).items():
        if name == "fit" and out.endswith("a_file"):
            fragment = "is a file, not a folder"
        args = [str(pitch_fmu) if a == "F" else a for a in COMMANDS[name]]
        t0 = time.perf_counter()
        line = assert_one_line(run(*args, "--out", out), fragment)
        assert "--out" in line
        assert time.perf_counter() - t0 < 5, f"{name} worked before checking --out"
    # nothing made: no probe file, no folder
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(before) | {"a_file"})


def test_build_fmu_checks_its_output_file(tmp_path):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    assert_one_line(run("build-fmu", ROOT / "models" / "modelica" / "none.mo", "--out", f"{a_file}/x.fmu"),
                    "is a file, not a folder")
    assert_one_line(run("build-fmu", "x.mo", "--out", tmp_path), "is a folder, not a file")


def test_no_space_for_the_probe_write_is_one_line(tmp_path, monkeypatch):
    from cosim import outdir

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(outdir.os, "write", full)
    with pytest.raises(CosimError, match="No space left on device"):
        outdir.check_writable(tmp_path / "out")
    assert list(tmp_path.iterdir()) == []  # the probe is removed


@pytest.mark.slow
def test_a_late_write_failure_keeps_the_result_and_says_where(tmp_path, pitch_fmu, monkeypatch):
    import cosim.results

    real = cosim.results.write_fit
    out = tmp_path / "out"

    def disk_full(result, where, *args, **kwargs):
        if os.path.abspath(where) == str(out):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(result, where, *args, **kwargs)

    monkeypatch.setattr(cosim.results, "write_fit", disk_full)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    r = run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1, "--out", out)
    line = assert_one_line(r, "No space left on device", "the result is kept in")
    kept = line.rsplit(" ", 1)[1]
    assert json.loads((kept and open(os.path.join(kept, "fit.json")).read()))["cost"] > 0
    assert "cost J" in r.output  # the numbers were shown before the write failed


def test_a_late_write_failure_of_simulate_keeps_the_simulation_and_says_where(tmp_path, pitch_fmu, monkeypatch):
    import cosim.results

    real = cosim.results.write_history
    out = tmp_path / "out"

    def disk_full(hist, path, *args, **kwargs):
        if os.path.dirname(os.path.abspath(path)) == str(out):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(hist, path, *args, **kwargs)

    monkeypatch.setattr(cosim.results, "write_history", disk_full)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    r = run("simulate", "--fmu", pitch_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.3, "--ti", 0.5, "--out", out)
    line = assert_one_line(r, f"cannot write {out / 'history.csv'} (No space left on device)", "the result is kept in")
    kept = line.rsplit(" ", 1)[1]
    assert os.path.dirname(kept) == str(tmp_path) and os.path.basename(kept).startswith("cosim-rescued-simulate-")
    rows = open(os.path.join(kept, "history.csv")).read().splitlines()
    assert len(rows) > 100 and os.path.isfile(os.path.join(kept, "comparison.png"))
    assert "cost J" in r.output  # the cost was shown before the write failed
    assert not (out / "history.csv").exists()


# -- 2. aircraft data against its schema -----------------------------------------------------------

def lynx():
    return json.loads(LYNX.read_text())


def trim_with(tmp_path, data=None, raw=None):
    path = tmp_path / "ac.json"
    if raw is not None:
        path.write_bytes(raw)
    else:
        path.write_text(json.dumps(data))
    return run("heli", "trim", "--speed", 0, "--aircraft", path)


@pytest.mark.parametrize("change, fragment", [
    (("mass", "mass_kg", "heavy"), "mass.mass_kg: 'heavy' is not a number (kg)"),
    (("main_rotor", "radius_m", 0), "main_rotor.radius_m = 0 m is out of range"),
    (("mass", "mass_kg", -4313.7), "mass.mass_kg = -4313.7 kg is out of range"),
    (("main_rotor", "blades", 4.5), "main_rotor.blades: 4.5 is not a whole number"),
    (("fuselage", "alpha_deg", [0, 1]), "fuselage.cd_alpha: 17 values for the 2 of fuselage.alpha_deg"),
])
def test_a_bad_aircraft_entry_is_one_line_without_a_warning(tmp_path, change, fragment):
    data = lynx()
    section, key, value = change
    data[section][key]["value"] = value
    r = trim_with(tmp_path, data)
    assert r.exit_code == 2 and "Traceback" not in r.output and not r.warnings, (r.output, r.warnings)
    assert fragment in r.output and "no trim" not in r.output


def test_a_binary_aircraft_file_is_one_line(tmp_path):
    assert_one_line(trim_with(tmp_path, raw=bytes(range(256)) * 8), "is not a UTF-8 text file")


def test_every_problem_at_once_in_at_most_ten_lines(tmp_path):
    data = lynx()
    for section in ("mass", "main_rotor", "engine"):
        for entry in data[section].values():
            entry["value"] = -1e9
    data["constants"]["g_m_s2"]["unit"] = "ft/s^2"
    r = trim_with(tmp_path, data)
    assert r.exit_code == 2 and not r.warnings
    lines = r.output.strip().splitlines()
    assert lines[0].startswith("error: aircraft data") and "problems" in lines[0]
    assert len(lines) == 10 and lines[-1].strip().startswith("... and")
    n = int(lines[0].split(": ")[2].split()[0])
    assert n >= 20  # every entry of three sections and the unit, counted
    assert "mass.mass_kg = -1e+09 kg is out of range" in r.output


def test_the_packaged_data_and_a_unit_that_matches_pass():
    from cosim.heli.schema import problems

    data = lynx()
    assert problems(data) == []
    data["mass"]["mass_kg"]["unit"] = "kg"
    assert problems(data) == []
    data["mass"]["mass_kgg"] = {"value": 1.0, "source": "P4A"}  # a typo is not a new entry
    assert problems(data) == ["mass.mass_kgg: not a known entry (see aircraft.schema.json)"]


# -- 3. every option guarded -------------------------------------------------------------------------

def test_splits_workers_and_scheduler_are_refused_in_one_line_at_once(pitch_fmu, tmp_path):
    base = ["fit", "--fmu", pitch_fmu, "--reference", DEMO]
    t0 = time.perf_counter()
    assert_one_line(run(*base, "--splits", 1000), "1000000000 boxes are too many (at most 4096)")
    assert_one_line(run(*base, "--splits", "Kp=100,TL=100"), "40000 boxes are too many")
    assert_one_line(run(*base, "--splits", "Kp=2,Kp=3"), "splits for Kp are given twice")
    assert_one_line(run(*base, "--splits", 0), "splits")
    assert_one_line(run(*base, "--workers", 0), "--workers must be a whole number >= 1, got 0")
    assert_one_line(run("study", "--workers", 0, "--out", tmp_path / "s"), "--workers must be")
    assert_one_line(run("study", "--splits", 99, "--out", tmp_path / "s"), "--splits 99")
    for address in ("not a url", "tcp://", "http://127.0.0.1:8786", "tcp://127.0.0.1:99999"):
        assert_one_line(run(*base, "--scheduler", address), "is not a scheduler address")
    assert_one_line(run(*base, "--timeout", -1), "--timeout must be a positive number")
    assert_one_line(run(*base, "--timeout", "nan"), "--timeout must be a positive number")
    assert_one_line(run(*base, "--sim-timeout", 0), "--sim-timeout must be a positive number")
    assert time.perf_counter() - t0 < 10


def test_workers_above_the_cores_are_clamped_with_a_notice():
    from cosim.cli.options import WORKERS

    cores = len(os.sched_getaffinity(0))
    runner = CliRunner()
    import click

    @click.command()
    @click.option("--workers", type=WORKERS)
    def show(workers):
        click.echo(f"workers={workers}")

    r = runner.invoke(show, ["--workers", "1000"])
    assert f"workers={cores}" in r.output
    assert f"notice: --workers 1000 is more than the {cores} cores here; using {cores}" in r.output


@pytest.mark.slow  # waits out the 5 s connect limit
def test_an_unreachable_scheduler_is_one_line_within_seconds(pitch_fmu):
    t0 = time.perf_counter()
    assert_one_line(run("fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1,
                        "--scheduler", "tcp://127.0.0.1:1"), "cannot use the dask scheduler at tcp://127.0.0.1:1")
    assert time.perf_counter() - t0 < 25  # the connect limit is 5 s, not dask's 30 s


def test_a_repeated_bound_hold_or_parameter_is_refused(pitch_fmu):
    base = ["fit", "--fmu", pitch_fmu, "--reference", DEMO]
    assert_one_line(run(*base, "--bounds", "Kp=0.1:0.2,Kp=0.1:0.3"), "bounds for Kp are given twice")
    simulate = ["simulate", "--fmu", pitch_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.3, "--ti", 0.5]
    for command in (base, simulate):
        for flag in ("--param", "--hold"):
            t0 = time.perf_counter()
            assert_one_line(run(*command, flag, "a=1", flag, " a=2"), f"{flag} a is given twice; give it once")
            assert time.perf_counter() - t0 < 5  # before the FMU is opened


def test_a_non_finite_parameter_is_refused_before_the_run(pitch_fmu):
    from cosim.plant import Plant

    name = next(v.name for v in Plant(pitch_fmu).model_description.modelVariables if v.causality == "parameter")
    for value in ("nan", "inf"):
        assert_one_line(run("simulate", "--fmu", pitch_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.3,
                            "--ti", 0.5, "--param", f"{name}={value}"), f"{value} is not a finite number")


def test_the_box_count_and_the_memory_are_checked_before_starting(monkeypatch):
    import cosim.fit as fitpkg

    with pytest.raises(CosimError, match="boxes are too many"):
        fitpkg.check_resources(fitpkg.MAX_BOXES + 1, 1)
    fitpkg.check_resources(64, 2)
    monkeypatch.setattr(fitpkg, "WORKER_BYTES", 1e15)
    with pytest.raises(CosimError, match=r"need about .* GB of memory; .* GB are available"):
        fitpkg.check_resources(64, 2)


def test_the_fit_time_limit_counts_the_preparation_too(pitch_fmu):
    # the command's inverse simulation alone takes longer than this limit (flown anew: an
    # earlier test in this process may have flown it already)
    from cosim import inverse

    inverse.clear_cache()
    line = assert_one_line(run("fit", "--fmu", pitch_fmu, "--mte", "quick-hop", "--level", 1, "--timeout", 0.05),
                           "the time limit of 0.05 s passed before any box finished")
    assert "prepared" in line


# -- 6. one run per folder -----------------------------------------------------------------------------

def test_an_earlier_result_is_refused_unless_resume_or_overwrite(tmp_path):
    from cosim.outdir import claim

    out = tmp_path / "o"
    with claim(out, earlier=("fit.json",)):
        (out / "fit.json").write_text("{}")
    with pytest.raises(CosimError, match=r"holds an earlier run \(fit.json\); give --resume .* or --overwrite"):
        claim(out, earlier=("fit.json",))
    for flags in ({"resume": True}, {"overwrite": True}):
        claim(out, earlier=("fit.json",), **flags).release()
    with pytest.raises(CosimError, match="not both"):
        claim(out, resume=True, overwrite=True)


@pytest.mark.slow
def test_fit_twice_into_one_folder(tmp_path, pitch_fmu):
    out = tmp_path / "o"
    base = ["fit", "--fmu", pitch_fmu, "--reference", DEMO, "--splits", 1, "--workers", 1, "--out", out]
    assert run(*base).exit_code == 0
    first = (out / "fit.json").read_text()
    assert_one_line(run(*base), "holds an earlier run", "--resume", "--overwrite")
    assert (out / "fit.json").read_text() == first  # not touched
    assert run(*base, "--overwrite").exit_code == 0
    assert run(*base, "--resume").exit_code == 0
    assert not (out / ".cosim.lock").exists()


def test_a_live_runs_lock_refuses_a_second_run_and_a_stale_one_is_taken_over(tmp_path):
    from cosim.outdir import LOCK_NAME, claim

    out = tmp_path / "o"
    holder = subprocess.Popen([sys.executable, "-c", textwrap_lock(out)], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert holder.stdout.readline().strip() == "locked"
    try:
        with pytest.raises(CosimError, match=rf"is being written by another cosim run \(process {holder.pid}"):
            claim(out)
        r = run("study", "--out", out, "--mte", "hover-turn", "--levels", "1")
        assert_one_line(r, "is being written by another cosim run")
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    assert (out / LOCK_NAME).exists()  # SIGKILL: the lock stays behind
    notices = []
    with claim(out, notify=notices.append):
        assert json.loads((out / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert notices == [f"taking over the lock of process {holder.pid} in {out} (that process is no longer running)"]
    assert not (out / LOCK_NAME).exists()


def textwrap_lock(out):
    return (f"from cosim.outdir import claim\nimport time\nlock = claim({str(out)!r})\nprint('locked', flush=True)\n"
            "time.sleep(60)\n")


# -- 5. clean-up on every way out ---------------------------------------------------------------------

def _as_at_a_terminal():
    # A command started from a shell's background job (`cmd &` without job control: a CI
    # script, a loop that loads the machine) inherits SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler. A Ctrl-C comes to a foreground command: start it like one.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _fit_process(tmp, out, extra=(), fmu=None, reference=DEMO, splits=6):
    env = {**os.environ, "TMPDIR": str(tmp), "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "cosim", "fit", "--fmu", str(fmu or ROOT / "fmus" / "heli_pitch.fmu"),
           "--reference", reference, "--splits", splits, "--workers", 2, "--out", str(out), *extra]
    return subprocess.Popen([str(c) for c in cmd], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_as_at_a_terminal)


def _lines(path):
    try:
        return path.read_text().splitlines()
    except FileNotFoundError:
        return []


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")])
def test_a_signal_mid_fit_leaves_no_temporary_folder_and_says_how_to_resume(tmp_path, pitch_fmu, sig, code, word):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    proc = _fit_process(tmp, out)  # 216 boxes: 10-60 s of work, more on a loaded machine
    boxes = out / "boxes.jsonl"
    # the signal goes when two boxes are in the checkpoint (its first line is the fingerprint):
    # the workers run and the temporary folder is there, however long the start took
    deadline = time.monotonic() + 300
    while proc.poll() is None and len(_lines(boxes)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the fit ended before the signal: " + proc.communicate()[1]
    assert len(_lines(boxes)) >= 3, "no two boxes finished within 300 s"
    assert any(tmp.iterdir()), "the fit's temporary folder should exist while it runs"
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)  # Ctrl-C reaches the whole process group
    else:
        proc.send_signal(sig)  # a SIGTERM to the command alone (as `kill PID` sends it)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "Aborted!" not in err, err
    assert err.strip().splitlines()[-1] == (f"{word}: the finished boxes are kept in {boxes}; "
                                           "run the same command with --resume to go on")
    assert list(tmp.iterdir()) == []
    assert not (out / ".cosim.lock").exists()
    done = len(_lines(boxes)) - 1
    assert 2 <= done < 216
    resumed = _fit_process(tmp, out, ["--resume"])
    _, err = resumed.communicate(timeout=900)
    assert resumed.returncode == 0, err
    assert json.loads((out / "fit.json").read_text())["complete"] is True
    assert list(tmp.iterdir()) == []


@pytest.mark.slow
@pytest.mark.cbuild
def test_a_fit_time_limit_leaves_no_temporary_folder(tmp_path, fault_fmu):
    # The fault FMU hangs in doStep (fault 9) in the aggressive boxes (|u| > u_limit), and the
    # watchdog waits far longer than the limit: those boxes never finish, so the limit lands
    # mid-run, with workers stuck in the FMU (killed: they cannot clean up after themselves).
    # The gentle boxes finish only after the start (imports, the FMU's probe), whose length
    # depends on the machine's load: the limit is doubled until it falls after one of them.
    from tests.faults import U_LIMIT_RAD, command

    c = command()
    ref = tmp_path / "ref.csv"
    ref.write_text("time,angle\n" + "".join(f"{t},{math.degrees(a)}\n" for t, a in zip(c.time_s, c.angle_rad)))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    hang = ["--param", "fault=9", "--param", f"u_limit={U_LIMIT_RAD}", "--sim-timeout", 3600]
    for limit_s in (8, 16, 32, 64, 128):
        out = tmp_path / f"out{limit_s}"
        proc = _fit_process(tmp, out, [*hang, "--timeout", limit_s], fmu=fault_fmu, reference=ref, splits=2)
        _, err = proc.communicate(timeout=limit_s + 300)
        last = err.strip().splitlines()[-1]
        assert "Traceback" not in err, err
        assert list(tmp.iterdir()) == [], err  # however far it got
        assert not (out / ".cosim.lock").exists()
        if proc.returncode == 3:
            break
        # too soon for any box here: said so (in the preparation or among the boxes)
        assert proc.returncode == 2, err
        assert last.startswith(f"error: the time limit of {limit_s} s passed before any box finished"), err
    else:
        pytest.fail(f"no box finished within {limit_s} s")
    finished = int(last.split()[1])
    assert last == f"incomplete: {finished} of 8 boxes finished before the time limit" and 1 <= finished < 8, err
    assert json.loads((out / "fit.json").read_text())["complete"] is False


@pytest.mark.slow
def test_study_timeout_exits_3_and_gives_every_unfinished_case_its_reason(sandbox, monkeypatch):
    import multiprocessing

    from cosim import executor, study as study_mod

    def case(mte_name, level, case_dir, options=None):
        import tempfile

        tempfile.mkdtemp(prefix="cosim-fmu-")  # as a case's FMU extraction: left to the study to remove
        if mte_name == "quick-hop":
            time.sleep(60)
        return finished_case(mte_name, level, case_dir)

    monkeypatch.setattr(study_mod, "run_case", case)
    monkeypatch.setattr(executor, "mp_context", lambda: multiprocessing.get_context("fork"))
    out = sandbox / "s"
    # cases start longest first: slalom (28 s manoeuvre) finishes, quick-hop (17 s) hangs and is
    # stopped, hover-turn (7 s) never starts
    r = run("study", "--mte", "hover-turn", "--mte", "slalom", "--mte", "quick-hop", "--levels", "1",
            "--workers", 1, "--timeout", 4, "--out", out)
    assert r.exit_code == 3, r.output
    assert "incomplete: the time limit of 4 s passed; run the same command with --resume" in r.output
    errors = {row["mte"]: row["error"] for row in (json.loads((out / f"{m}_L1" / "case.json").read_text())
                                                   for m in ("hover-turn", "slalom", "quick-hop"))}
    assert errors == {"slalom": "", "quick-hop": "stopped by the study's --timeout while it ran",
                      "hover-turn": "not started: the study's --timeout passed first"}
    assert list((sandbox / "tmp").iterdir()) == []  # no cosim-fmu-* or cosim-* left
    assert not (out / ".cosim.lock").exists()


@pytest.mark.cbuild
def test_a_parameter_outside_its_declared_range_is_refused_before_the_run(fault_fmu):
    # the fault FMU declares T in [1e-6, 1e6] s and fault in [0, 9]
    base = ["simulate", "--fmu", fault_fmu, "--reference", DEMO, "--kp", 0.2, "--tl", 0.3, "--ti", 0.5]
    assert_one_line(run(*base, "--param", "T=-1"), "parameter T = -1 is below its minimum 1e-06")
    assert_one_line(run(*base, "--param", "fault=10"), "parameter fault = 10 is above its maximum 9")


def test_a_late_write_failure_of_any_command_is_one_line(tmp_path, monkeypatch):
    import cosim.mte

    def gone(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "o" / "path.csv"))

    monkeypatch.setattr(cosim.mte, "write", gone)
    assert_one_line(run("mte", "quick-hop", "--out", tmp_path / "o"),
                    f"cannot write or read {tmp_path / 'o' / 'path.csv'}: No space left on device")
