"""The plant side of the loop: one FMI 2.0 or 3.0 co-simulation FMU, opened through fmpy.

The FMI lifecycle, spelled out once:

1. check the archive (an FMU is an untrusted zip with native code; :mod:`cosim.fmufile`)
   and extract it into a private temporary folder, removed on :meth:`Plant.close`;
2. read the model description (:func:`cosim.fmufile.read_description`), find the input and
   output variables by name (or the only input/output by causality) and the unit of each;
3. instantiate once; per run: set parameters and held inputs, set up the experiment, enter
   and exit initialisation; then ``set input -> doStep -> get output`` every step;
4. between runs :meth:`Plant.reset` uses ``fmiXReset``, and re-instantiates where the FMU
   does not support it.

Angles cross this module in radians; a variable declared in degrees is converted. The sign
factor orients the plant so that a positive pilot output gives a positive attitude response
(design section 1); it multiplies the input.

:class:`Plant` is a :class:`cosim.protocol.NativePlant`: the master steps it, and its
:meth:`Plant.compiled_loop` runs the whole loop in compiled code.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field

import fmpy
from fmpy.fmi1 import FMICallException

from cosim.binding import Binding
from cosim.errors import CosimError
from cosim.fmufile import check_archive, inspect, read_description
from cosim.fmuinstance import instantiate
from cosim.fmulog import FMULog
from cosim.operating import OperatingPoint
from cosim.protocol import FMUError
from cosim.validation import check as validate
from cosim.variables import accessor

# FMUError, check_archive and inspect are also offered here; their homes are cosim.protocol
# and cosim.fmufile (so are the archive limits, MAX_MEMBER_BYTES and the like)
__all__ = ["Plant", "PlantSpec", "inspect", "check_archive", "FMUError"]


@dataclass(frozen=True)
class PlantSpec:
    """Everything needed to open a plant again, e.g. in a worker process (picklable, hashable).

    ``holds`` and ``params`` are sorted ``(name, value)`` pairs, a value a number or a tuple
    (an array); ``drives`` are ``(name, times, values)`` with tuples of floats (s, FMU units);
    ``log_file`` collects the FMU's messages (``fmu.log``).
    """

    path: str
    input: str | None = None
    output: str | None = None
    sign: float = 1.0
    holds: tuple = ()
    params: tuple = ()
    scratch_dir: str | None = field(default=None, compare=False)
    drives: tuple = ()
    lenient: bool = False
    output_unit_ok: bool = False
    log_file: str | None = field(default=None, compare=False)
    increments: str | None = None

    def open(self):
        return Plant(self.path, self.input, self.output, sign=self.sign, holds=dict(self.holds),
                     params=dict(self.params), scratch_dir=self.scratch_dir, drives=self.drives,
                     lenient=self.lenient, output_unit_ok=self.output_unit_ok, log_file=self.log_file,
                     increments=self.increments)


class Plant:
    """An opened plant FMU: reset, set input, step, read output (angles in rad).

    Parameters
    ----------
    path : str or Path
        The .fmu file.
    input, output : str, optional
        Variable names, array elements as ``u[2]`` (1-based); when omitted, the FMU's only
        Float input / output.
    sign : float
        +1 or -1, multiplies the input (orientation of a vendor FMU).
    holds : dict, optional
        Other inputs held at given values (FMU units; a tuple for a whole array).
    params : dict, optional
        Parameters set before initialisation (FMU units); structural parameters (FMI 3) are
        set in configuration mode.
    scratch_dir : str, optional
        Where to extract the FMU (a private folder is made inside it); the system's
        temporary folder by default.
    drives : sequence of (name, times, values), optional
        Inputs that follow a time history (s, FMU units), linearly interpolated.
    lenient : bool
        Run an FMU whose model description fails validation (with a warning in
        :attr:`warnings`) instead of refusing it.
    output_unit_ok : bool
        Accept an output that is not an angle (the loop then runs in the FMU's unit).
    log_file : str, optional
        Append the FMU's log messages here.
    increments : str, optional
        ``"start"`` or a variable: the loop runs about the FMU's trim (:mod:`cosim.operating`).

    Example
    -------
    >>> with Plant("fmus/heli_pitch.fmu") as plant:   # doctest: +SKIP
    ...     plant.reset(); plant.set_input(0.01); plant.do_step(0.0, 0.01); y = plant.get_output()
    """

    def __init__(self, path, input=None, output=None, sign=1.0, holds=None, params=None, scratch_dir=None,
                 drives=(), lenient=False, output_unit_ok=False, log_file=None, increments=None):
        self.path = str(path)
        self.increments = None if increments is None else str(increments)
        self.sign = float(sign)
        if self.sign not in (1.0, -1.0):
            raise CosimError(f"sign must be 1 or -1, got {sign!r}")
        self._tmp = None
        self._fmu = None
        self._loop = None
        self._initialised = self._broken = self._fatal = False
        self.scratch_dir = scratch_dir
        self._log = FMULog(log_file)
        check_archive(path)
        md = read_description(path)
        self.model_description = md
        if md.fmiVersion is None or md.fmiVersion.split(".")[0] not in ("2", "3"):
            raise FMUError(f"{path}: FMI version {md.fmiVersion} is not supported (FMI 2.0 or 3.0 needed)")
        self.fmi_major = int(md.fmiVersion.split(".")[0])
        if md.coSimulation is None:
            offered = [k for k, x in (("model exchange", md.modelExchange),
                                      ("scheduled execution", getattr(md, "scheduledExecution", None))) if x]
            what = f"offers {' and '.join(offered)} only" if offered else "offers no FMI interface"
            raise FMUError(f"{path}: the FMU {what}; cosim needs a co-simulation FMU")
        warning = validate(self.path, lenient)
        self.warnings = [warning] if warning else []
        platforms = fmpy.supported_platforms(self.path)
        here = fmpy.platform if self.fmi_major == 2 else fmpy.platform_tuple
        if here not in platforms and fmpy.platform not in platforms:
            raise FMUError(f"{path}: no binary for this platform ({here}); it has: {', '.join(platforms) or 'none'}")
        b = self.binding = Binding(md, self.path, input, output, holds, params, drives, output_unit_ok)
        self.input_name, self.output_name = b.input.name, b.output.name
        self.input_factor, self.output_factor = b.input_factor, b.output_factor  # FMU unit -> rad
        self.output_unit = b.output_unit  # "" for an angle; else the FMU's unit, used as is
        self.holds, self.params = b.holds, b.params
        self.drives = tuple((d.name, tuple(d.time_s), tuple(d.values)) for d in b.drives)
        self.lenient, self.output_unit_ok, self.log_file = bool(lenient), bool(output_unit_ok), log_file
        self.generation_tool = md.generationTool or ""
        self._vr_in = b.input.vr
        self._vr_out = b.output.vr
        self._point = OperatingPoint(b, self.increments)  # zeros unless ``increments``
        self._in_base = self._out_base = 0.0
        self._open()

    @property
    def spec(self):
        """A picklable description from which a worker can open the same plant."""
        return PlantSpec(self.path, self.input_name, self.output_name, self.sign,
                         tuple(sorted(self.holds.items())), tuple(sorted(self.params.items())),
                         drives=self.drives, lenient=self.lenient, output_unit_ok=self.output_unit_ok,
                         log_file=self.log_file, increments=self.increments)

    @property
    def log(self):
        """The FMU's last log messages (``[status] message``)."""
        return self._log.lines

    # -- lifecycle --------------------------------------------------------------------------
    def _open(self):
        md = self.model_description
        self._tmp = tempfile.mkdtemp(prefix="cosim-fmu-", dir=self.scratch_dir)
        self._loop = None  # a compiled loop is bound to the library as loaded, not to the file
        cwd = os.getcwd()
        try:
            with zipfile.ZipFile(self.path) as zf:
                zf.extractall(self._tmp)
            cls = fmpy.fmi2.FMU2Slave if self.fmi_major == 2 else fmpy.fmi3.FMU3Slave
            self._fmu = cls(
                guid=md.guid,
                unzipDirectory=self._tmp,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="cosim_plant",
            )
            self._instantiate()
        except FMUError:
            self.close()
            raise
        except Exception as exc:
            # fmpy changes into the binary's folder to load it and does not change back when
            # loading fails; that folder is about to be removed
            os.chdir(cwd)
            said = self.fmu_said()
            self.close()
            raise FMUError(f"{self.path}: cannot load or instantiate: {str(exc).splitlines()[0]}{said}") from None
        b = self.binding
        self._set, self._get = accessor(self._fmu, self.fmi_major, b.input.type)[0], \
            accessor(self._fmu, self.fmi_major, b.output.type)[1]
        self._in_buf = list(b.input_buffer)
        self._in_off = b.input.offset or 0
        self._in_array = b.input.size > 1 or b.input.offset is not None
        self._out_n = b.output.size if self.fmi_major == 3 else None
        self._out_off = b.output.offset or 0
        self._writers = {w.type: accessor(self._fmu, self.fmi_major, w.type)[0] for w in b.writes}
        self._drive_set = [(accessor(self._fmu, self.fmi_major, d.type)[0], d) for d in b.drives]
        self._initialised = self._broken = self._fatal = False
        self._simple_start = (self.fmi_major == 2 and not self._drive_set and self.increments is None
                              and all(w.type == "Real" and w.phase != "structural" and len(w.values) == 1
                                      for w in b.writes))

    def _instantiate(self):
        """Instantiate with a logger that keeps the FMU's messages (the last few, for error
        messages) instead of printing them on stdout (:func:`cosim.fmuinstance.instantiate`)."""
        self._callbacks = instantiate(self._fmu, self.fmi_major, self._log)  # alive as long as the instance

    def last_message(self):
        """The FMU's last log message that is not 'ok', or an empty string."""
        log = getattr(self, "_log", None)
        return log.last_problem() if log is not None else ""

    def fmu_said(self):
        """``" (the FMU said: MESSAGE)"`` quoting :meth:`last_message`, or ``""``: the tail of a
        run-time error message."""
        msg = self.last_message()
        return f" (the FMU said: {msg})" if msg else ""

    def _free_instance(self):
        # the raw FMI call: fmpy's freeInstance() also unloads the library, and a following
        # instantiate() would call into unmapped code
        fmu = self._fmu
        if self.fmi_major == 2:
            fmu.fmi2FreeInstance(fmu.component)
        else:
            fmu.fmi3FreeInstance(fmu.component)
        fmu.component = None

    def _write(self, phase):
        for w in self.binding.writes:
            if w.phase == phase:
                self._writers[w.type]([w.vr], list(w.values))

    def _initialise(self, start_time):
        fmu = self._fmu
        if any(w.phase == "structural" for w in self.binding.writes):
            # FMI 3.0 sec. 3.2.1: structural parameters change only in configuration mode
            fmu.fmi3EnterConfigurationMode(fmu.component)
            self._write("structural")
            fmu.fmi3ExitConfigurationMode(fmu.component)
        self._write("parameter")
        if self.fmi_major == 2:
            fmu.setupExperiment(startTime=start_time)
            fmu.enterInitializationMode()
        else:
            fmu.enterInitializationMode(startTime=start_time)
        self._write("hold")
        self._set_drives(start_time)
        self._in_buf[self._in_off] = self._point.start
        self._set([self._vr_in], list(self._in_buf))
        fmu.exitInitializationMode()
        self._initialised = True
        if self.increments is not None:
            self._in_base, self._out_base = self._point.input_trim(fmu, self.fmi_major, self.path), self._get_raw_output()

    @property
    def operating_point(self):
        """``(input trim, output at the trim)`` (FMU units): zeros unless ``increments``."""
        return self._in_base, self._out_base

    def _get_raw_output(self):
        if self._out_n is not None and self._out_n > 1:
            return self._get([self._vr_out], self._out_n)[self._out_off]
        return self._get([self._vr_out])[0]

    def _set_drives(self, t_s):
        for setter, d in self._drive_set:
            setter([d.vr], [float(d.at(t_s))])

    def check_drives(self, t_first, t_last):
        """:class:`FMUError` unless every driven input covers ``[t_first, t_last]`` (s)."""
        self.binding.check_drives(t_first, t_last)

    def drive_table(self, time_s):
        """``(vr, type, values)`` per driven input: its values at the points ``time_s`` (FMU
        units; what :meth:`do_step` sets before each step), for the compiled loop."""
        self.check_drives(time_s[0], time_s[-1])
        return [(d.vr, d.type, d.at(time_s)) for _, d in self._drive_set]

    def reset(self, start_time=0.0, refused=False):
        """Bring the FMU back to its initial state, ready for a run from ``start_time`` (s).

        After an Error the instance is freed and a new one made; after a Fatal (when FMI allows
        no further call at all) the FMU is extracted and loaded afresh, so that a run never
        depends on what an earlier run met. ``refused``: fmi2Reset failed in a compiled start
        (:meth:`start_steps`): a fresh instance, as after a failed reset here."""
        try:
            if self._fatal:
                self.close()
                self._open()
            elif self._broken:
                self._free_instance()
                self._instantiate()
                self._broken = False
            elif self._initialised and (refused or not self._fmu_reset()):
                # some FMUs do not support reset: start a fresh instance instead
                self._free_instance()
                self._instantiate()
            self._initialise(start_time)
        except FMICallException as exc:
            raise self.start_failed(exc) from None
        except FMUError:
            raise
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions (e.g. instantiate -> NULL)
            self._broken = True
            raise FMUError(f"{self.path}: cannot start a new run: {str(exc).splitlines()[0]}") from None

    def _fmu_reset(self):
        try:
            self._fmu.reset()
            return True
        except FMICallException:
            return False

    def start_steps(self):
        """What a compiled loop may do of :meth:`reset` itself, the same calls: ``"reset"``
        (fmi2Reset, then the initialisation), ``"initialise"`` (a fresh instance), or ``""``:
        :meth:`reset` must (FMI 3, writes but Real parameters and holds, drives, an operating
        point, a reload or a new instance after a failure)."""
        if not self._simple_start or self._broken or self._fatal:
            return ""
        return "reset" if self._initialised else "initialise"

    def started(self):
        """Record a compiled start (:meth:`start_steps`) that went through."""
        self._initialised = True

    def start_failed(self, exc):
        """The FMUError of a failed initialisation call (fmpy's FMICallException), the plant marked."""
        self.mark_failed(exc.status)
        return FMUError(f"{self.path}: initialisation failed: {exc}{self.fmu_said()}")

    def set_input(self, value_rad):
        """Set the plant input (rad; sign and unit applied)."""
        value = self.sign * value_rad / self.input_factor
        if self.increments is not None:
            value += self._in_base
        if self._in_array:
            self._in_buf[self._in_off] = value
            self._set([self._vr_in], self._in_buf)
        else:
            self._set([self._vr_in], [value])

    def do_step(self, t_s, h_s):
        """Advance the FMU from ``t_s`` by ``h_s`` (s); FMUError if the FMU fails."""
        try:
            if self._drive_set:
                self._set_drives(t_s)
            if self.fmi_major == 2:
                self._fmu.doStep(currentCommunicationPoint=t_s, communicationStepSize=h_s)
            else:
                terminated = self._fmu.doStep(t_s, h_s)[1]
                if terminated:
                    raise FMUError(f"{self.path}: the FMU asked to terminate at t = {t_s:g} s")
        except FMICallException as exc:
            self._broken = exc.status >= 3  # after Error or Fatal the instance may only be freed, or not at all
            self._fatal = exc.status >= 4
            raise FMUError(f"{self.path}: doStep at t = {t_s:g} s failed: {exc}{self.fmu_said()}") from None

    def get_output(self):
        """The plant output (rad; its change from the trim with ``increments``)."""
        y = self._get_raw_output()
        return (y - self._out_base) * self.output_factor if self.increments is not None else y * self.output_factor

    def mark_failed(self, status):
        """Record that an FMU call returned ``status`` (2 discard, 3 error, 4 fatal) outside this class."""
        self._broken = self._broken or status >= 3
        self._fatal = self._fatal or status >= 4

    @property
    def fmu(self):
        """The fmpy slave object (for engines that call the FMU directly)."""
        return self._fmu

    @property
    def value_references(self):
        """``(input, output)`` value references."""
        return self._vr_in, self._vr_out

    @property
    def input_element(self):
        """The pilot's input as :class:`cosim.variables.Element` (type, array size, offset),
        and its array's values (the held elements included) as :attr:`input_values`."""
        return self.binding.input

    @property
    def input_values(self):
        """The input variable's values written each step (FMU units; the pilot's element 0)."""
        buf = list(self.binding.input_buffer)
        buf[self.binding.input.offset or 0] = self._point.start
        return buf

    @property
    def output_element(self):
        """The attitude output as :class:`cosim.variables.Element`."""
        return self.binding.output

    def compiled_loop(self):
        """The :class:`cosim.compiled.CompiledLoop` of this plant, made once per load of the FMU
        (its function pointers belong to the library as loaded; a reload after Fatal makes a
        new one)."""
        if self._loop is None:
            from cosim.compiled import CompiledLoop  # numba loads on first use only

            self._loop = CompiledLoop(self)
        return self._loop

    def close(self):
        """Free the instance, unload the library and remove the extracted files."""
        if self._fmu is not None:
            # FMI: after Fatal no call is allowed at all (the library stays loaded), after Error
            # only freeInstance
            if not self._fatal:
                try:
                    if self._initialised and not self._broken:
                        self._fmu.terminate()
                except Exception:  # noqa: BLE001 - closing must not raise on a broken FMU
                    pass
                try:
                    if self._fmu.component is not None:
                        self._free_instance()
                    self._fmu.freeLibrary()
                except Exception:  # noqa: BLE001
                    pass
            self._fmu = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        if getattr(self, "_tmp", None) is not None or getattr(self, "_fmu", None) is not None:
            self.close()
