"""The engine's error of a run that could not be integrated: a module of its own, below
every module that raises it (the backends, the step bookkeeping, the pneumatic brake), so
that none of them imports another for it; the public name is `engine.SimulationError`."""

from __future__ import annotations


class SimulationError(RuntimeError):
    """The solver could not integrate the consist; the message says why."""
