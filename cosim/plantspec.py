"""What it takes to open a plant FMU again, e.g. in a worker process (:class:`PlantSpec`)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["PlantSpec"]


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
        """The :class:`cosim.plant.Plant` this describes, opened."""
        from cosim.plant import Plant  # the plant imports fmpy; a spec travels without it

        return Plant(self.path, self.input, self.output, sign=self.sign, holds=dict(self.holds),
                     params=dict(self.params), scratch_dir=self.scratch_dir, drives=self.drives,
                     lenient=self.lenient, output_unit_ok=self.output_unit_ok, log_file=self.log_file,
                     increments=self.increments)
