"""The command line answers --help without loading the library (design section 7).

What is asserted is which modules a fresh interpreter has loaded, not how long it took: the
timings are bench/run.py's.
"""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

import cosim.cli
from cosim.cli import COMMANDS, main, static_constant

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "pandas", "matplotlib", "scipy", "numba", "fmpy", "dask")

# runs in a fresh interpreter: invoke the CLI in-process with the given arguments, then print
# its exit status and which heavy top-level packages are in sys.modules
_PROBE = """
import contextlib, io, json, sys
from cosim.cli import main
names = main.list_commands(None)
args = json.loads(sys.argv[1])
code = None
if args is not None:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main(args, prog_name="cosim")
        except SystemExit as exc:
            code = exc.code
heavy = sorted({m.split(".")[0] for m in sys.modules} & set(json.loads(sys.argv[2])))
print(json.dumps({"commands": names, "heavy": heavy, "exit": code}))
"""


def _loaded(args):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(args), json.dumps(HEAVY)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def _help_paths():
    paths = [[]]
    for name in COMMANDS:
        paths.append([name])
        cmd = cosim.cli.load_command(name)
        if isinstance(cmd, click.Group):
            paths.extend([name, sub] for sub in cmd.commands)
    return paths


def test_import_and_listing_load_nothing_heavy():
    got = _loaded(None)
    assert got["commands"] == sorted(COMMANDS)
    assert got["heavy"] == []


@pytest.mark.parametrize("path", _help_paths(), ids=lambda p: " ".join(p) or "cosim")
def test_help_loads_nothing_heavy(path):
    got = _loaded([*path, "--help"])
    assert got["exit"] == 0
    assert got["heavy"] == []


@pytest.mark.slow  # a command-line process that loads the library, 2 s
def test_running_a_command_loads_the_library(tmp_path):
    # the probe sees the library when a command runs: `cosim mte` computes with numpy and
    # plots with matplotlib inside its body
    got = _loaded(["mte", "quick-hop", "--level", "2", "--out", str(tmp_path)])
    assert got["exit"] in (0, None)
    assert {"numpy", "matplotlib"} <= set(got["heavy"])
    assert (tmp_path / "path.csv").exists()


def _eager_group():
    """Every command that the cosim/cli modules register, loaded the old way."""

    @click.group()
    @click.version_option(package_name="cosim")
    def eager():
        """Estimate pilot model parameters by flying simulated helicopter manoeuvres."""

    owner = {}
    for info in pkgutil.iter_modules(cosim.cli.__path__):
        if info.name.startswith("_"):  # __main__ runs the command line
            continue
        module = importlib.import_module(f"cosim.cli.{info.name}")
        if hasattr(module, "register"):
            before = set(eager.commands)
            module.register(eager)
            owner.update({name: module.__name__ for name in set(eager.commands) - before})
    return eager, owner


def test_table_lists_every_registered_command_with_its_help():
    eager, owner = _eager_group()
    assert sorted(eager.commands) == sorted(COMMANDS)
    for name, (module_name, short) in COMMANDS.items():
        assert owner[name] == module_name, name
        cmd = eager.commands[name]
        for limit in (30, 45, 60, 200):
            listed = click.Command(name, help=short).get_short_help_str(limit)
            assert listed == cmd.get_short_help_str(limit), (name, limit)


def test_lazy_help_equals_the_eager_help():
    eager, _ = _eager_group()
    runner = CliRunner()
    lazy_out = runner.invoke(main, ["--help"], prog_name="cosim").output
    eager_out = runner.invoke(eager, ["--help"], prog_name="cosim").output
    assert lazy_out == eager_out
    assert "fit " in lazy_out and "heli " in lazy_out


def test_unknown_command_and_library_error():
    runner = CliRunner()
    r = runner.invoke(main, ["no-such-command"])
    assert r.exit_code == 2 and "No such command" in r.output
    r = runner.invoke(main, ["mte", "no-such-mte", "--out", "unused"])
    assert r.exit_code == 2
    assert r.output.startswith("error: ") and "Traceback" not in r.output


def test_static_constant_reads_literals_and_falls_back_to_import():
    from cosim import crosscheck, inverse, settings

    assert static_constant("cosim.crosscheck", "MASTERS") == crosscheck.MASTERS
    assert static_constant("cosim.crosscheck", "DEFAULT_PILOT") == crosscheck.DEFAULT_PILOT
    assert static_constant("cosim.inverse", "DEFAULT_STEP_S") == inverse.DEFAULT_STEP_S
    # not a literal (json.loads of a file): read by importing the module
    assert static_constant("cosim.settings", "LIMITS") == settings.LIMITS
    with pytest.raises(AttributeError):
        static_constant("cosim.settings", "NO_SUCH_NAME")
