"""The child side of the process pool: one long-lived process computing one run at a time.

Messages on the pipe (parent -> worker): ``(run_id, consist)`` or ``None`` (stop).
Worker -> parent: ``("ready", pid)`` once warmed up, then per run ``("started", run_id)``,
``("progress", run_id, fraction)``..., and ``("done", run_id, payload)`` or
``("error", run_id, kind, message)``. Only ``engine`` is needed here, never the app's
database or web stack.
"""

from __future__ import annotations

import importlib
import os
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

# Progress is sent at most this often, so a fast run does not flood the pipe.
_PROGRESS_EVERY_S = 0.2


def load_task(spec: str) -> Callable[..., Any]:
    """``"engine:simulate"`` -> the function ``engine.simulate``."""
    module_name, _, function_name = spec.partition(":")
    return getattr(importlib.import_module(module_name), function_name or "simulate")


def _payload(output: Any) -> Any:
    """What goes back over the pipe: the result JSON with its series as numpy arrays.

    Same shape as ``Result.to_dict(series=True)`` (app.storage.split_output reads it), but
    the arrays are pickled as binary instead of being turned into lists of floats.
    """
    if hasattr(output, "to_dict") and hasattr(output, "series"):
        return {**output.to_dict(series=False), "series": dict(output.series)}
    return output


def worker_main(conn: Connection, task_spec: str) -> None:
    """Entry point of a worker process (multiprocessing ``spawn``)."""
    import engine

    parent_pid = os.getppid()
    task = load_task(task_spec)
    # Compile / load the numba kernel once per process, not once per request.
    engine.warm_up()
    conn.send(("ready", os.getpid()))

    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return  # the service is gone
        if job is None:
            return
        run_id, consist = job
        conn.send(("started", run_id))
        last_sent = 0.0

        def progress(fraction: float, run_id: str = run_id) -> None:
            nonlocal last_sent
            if os.getppid() != parent_pid:
                os._exit(1)  # the service was killed: do not compute for nobody
            now = time.monotonic()
            if now - last_sent >= _PROGRESS_EVERY_S:
                last_sent = now
                conn.send(("progress", run_id, float(fraction)))

        try:
            output = task(consist, progress=progress)
            message: tuple[Any, ...] = ("done", run_id, _payload(output))
        except engine.ConsistError as exc:
            message = ("error", run_id, "invalid", str(exc))
        except engine.SimulationError as exc:
            message = ("error", run_id, "solver", f"simulation failed: {exc}")
        except Exception as exc:  # noqa: BLE001 - reported as the run's error text
            detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            message = ("error", run_id, "internal", f"internal error in the worker: {detail}")
        try:
            conn.send(message)
        except (BrokenPipeError, OSError):
            return
