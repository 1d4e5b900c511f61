"""House rules that the code itself can be held to: no module reaches into another's private names.

A name that starts with one underscore is private to the module (or class) that defines it.
The scan reads every module under cosim/ with :mod:`ast` and reports

- an attribute ``x._name`` read or written on anything but ``self`` or ``cls``;
- ``getattr``/``setattr``/``hasattr``/``delattr`` of a ``"_name"`` on anything but ``self``
  or ``cls`` (the same reach, spelled as a string);
- an import of a ``_name`` (``from cosim.pilot import _phi``), or from or of a private module
  (``from libcosimpy._internal import ...``).

A third-party library that offers something only under an underscore is wrapped in one
place, marked on that line with ``# house: allow KEY``, and KEY is listed in :data:`ALLOWED`
with the reason.
"""

import ast

import pytest

from tests.conftest import ROOT

PACKAGE = ROOT / "cosim"

#: KEY of a ``# house: allow KEY`` mark -> why the private use cannot be avoided.
ALLOWED = {
    "os-exit": "os._exit is the standard library's documented way to end a process without the interpreter's "
               "teardown (a forked child that must not run its parent's clean-up; cosim.cli.session's fast exit)",
    "libcosimpy-last-error": "libcosimpy 0.0.6 gives libcosim's last error message only through "
                             "libcosimpy._internal.get_last_error_message (cosim/libcosim.py, one place)",
    "libcosimpy-start-time": "libcosimpy 0.0.6's CosimExecution.from_step_size starts every execution at 0; "
                             "another start time needs libcosim's cosim_execution_create through "
                             "libcosimpy._internal and the class's own construction key (cosim/libcosim.py)",
    "matplotlib-glyphs": "matplotlib 3.11's Agg renderer draws text through FT2Font._layout, _set_transform and "
                         "_render_glyph after fontManager._find_fonts_by_props, with no public way to the glyphs: "
                         "cosim/textcache.py does what it does, keeping the results (one place)",
    "matplotlib-font-reopen": "a forked child must open matplotlib's fonts anew (an open font's file offset is "
                              "shared with the parent): only its private caches (_get_font, "
                              "MathTextParser._parse_cached) hold them (cosim/textcache.py)",
    "matplotlib-suptitle": "Figure has no public accessor of its suptitle's Text, which tight_layout measures "
                           "(cosim/figlayout.py)",
}

_REFLECTION = {"getattr", "setattr", "hasattr", "delattr"}


def _private(name):
    return name.startswith("_") and not name.startswith("__")


def _owner_is_self(node):
    return isinstance(node, ast.Name) and node.id in ("self", "cls")


def private_uses(source, filename="<source>"):
    """``[(line, what)]``: every use of a private name that belongs to someone else."""
    tree = ast.parse(source, filename)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) and not _owner_is_self(node.value):
            found.append((node.lineno, ast.unparse(node)))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _REFLECTION
              and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
              and isinstance(node.args[1].value, str) and _private(node.args[1].value)
              and not _owner_is_self(node.args[0])):
            found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if any(_private(part) for part in module.split(".")):
                found.append((node.lineno, f"from {module} import ..."))
            found += [(node.lineno, f"from {module} import {a.name}") for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, f"import {a.name}") for a in node.names
                      if any(_private(part) for part in a.name.split("."))]
    return found


def _allowed_key(line):
    mark = "# house: allow "
    return line.split(mark, 1)[1].split()[0] if mark in line else None


def _scan():
    offences, used = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        lines = text.splitlines()
        for lineno, what in private_uses(text, str(path)):
            key = _allowed_key(lines[lineno - 1])
            if key in ALLOWED:
                used.add(key)
            else:
                offences.append(f"{path.relative_to(ROOT)}:{lineno}: {what}")
    return offences, used


def test_no_module_uses_another_modules_private_names():
    offences, _ = _scan()
    assert not offences, "private names used across modules (add a public one instead):\n" + "\n".join(offences)


def test_every_allowance_is_still_needed():
    _, used = _scan()
    assert used == set(ALLOWED), f"allow-list entries no longer used: {sorted(set(ALLOWED) - used)}"


@pytest.mark.parametrize("source, what", [
    ("plant._compiled_loop = CompiledLoop(plant)", "plant._compiled_loop"),
    ("loop = getattr(plant, '_compiled_loop', None)", "getattr(plant, '_compiled_loop', None)"),
    ("msg = f'{plant._said()}'", "plant._said"),
    ("for p in pool._processes.values(): p.kill()", "pool._processes"),
    ("procs = list(getattr(pool, '_processes', {}).values())", "getattr(pool, '_processes', {})"),
    ("from cosim.pilot import _phi_gamma", "from cosim.pilot import _phi_gamma"),
    ("from libcosimpy._internal import get_last_error_message", "from libcosimpy._internal import ..."),
    ("import cosim._secret", "import cosim._secret"),
    ("self.plant._vr_in", "self.plant._vr_in"),
])
def test_the_scan_finds_each_kind_of_reach(source, what):
    assert [w for _, w in private_uses(source)] == [what]


def test_the_scan_leaves_own_and_dunder_names_alone():
    source = ("class A:\n"
              "    def f(self):\n"
              "        self._x = 1\n"
              "        getattr(self, '_tmp', None)\n"
              "        return cls._y, type(self).__name__, obj.__dict__, obj.public\n"
              "from __future__ import annotations\n")
    assert private_uses(source) == []
