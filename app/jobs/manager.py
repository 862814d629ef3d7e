"""The run manager: hands stored runs to the executor and writes back what becomes of them.

Lives in the service process. It never computes anything itself; the executor's workers
do. Progress is written to the database (throttled), so every replica and every request
sees it; results go into the run's row (app.runs).

Replicas may share one database: each instance owns the runs it hands to its executor,
renews its lease every quarter of ``lease_timeout_s``, and at start-up and at every
heartbeat takes over the unfinished runs of instances that stopped or whose lease expired
(`runs.claim_unfinished`); at every heartbeat it also stops its runs that were cancelled
through another instance.

Runs reach the executor as validated ``engine.Consist`` objects: the route validates a
posted consist once; a stored one (re-queued after a restart, taken over from another
instance) is validated here, and one the engine no longer accepts fails its run.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
import uuid
from concurrent.futures import Future
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

import engine
from app import runs
from app.jobs.executor import (
    PRIORITY_QUEUED,
    PRIORITY_SYNC,
    Executor,
    RunCancelled,
    RunFailed,
)
from app.storage import split_output

log = logging.getLogger("ltdsim.runs")

# Progress writes per run: at most one per interval unless the fraction jumps this much.
_PROGRESS_WRITE_S = 0.5
_PROGRESS_WRITE_STEP = 0.05


def _no_progress(_fraction: float) -> None:
    """A synchronous run stores no progress: its caller waits for the answer."""


class RunManager:
    """Submits runs to ``executor`` and stores their outcome through ``sessions``."""

    def __init__(
        self,
        sessions: sessionmaker[Session],
        executor: Executor,
        *,
        instance_id: str = "local",
        lease_timeout_s: float = 60.0,
    ):
        self.sessions = sessions
        self.executor = executor
        self.instance_id = instance_id
        self.lease_timeout_s = lease_timeout_s
        self.token = uuid.uuid4().hex  # this process, should another use the same id
        self.stopping = False
        self._last_write: dict[str, tuple[float, float]] = {}
        self._active: set[str] = set()  # handed to the executor, not done yet
        self._lock = threading.Lock()
        self._stop_heartbeat = threading.Event()
        self._beat_lock = threading.Lock()  # one beat at a time; stop() waits for it
        self._heartbeat: threading.Thread | None = None

    def start(self) -> int:
        """Re-queue the runs this instance left unfinished before its restart, and those of
        instances gone silent; then heartbeat in the background. Returns how many."""
        self._renew()
        resumed = self._claim(own=True)
        if resumed:
            log.info("re-queued %d unfinished run(s) from before the restart", resumed)
        self._heartbeat = threading.Thread(
            target=self._heartbeat_loop, name="ltdsim-heartbeat", daemon=True
        )
        self._heartbeat.start()
        return resumed

    def _renew(self) -> str | None:
        """Renew this instance's lease; the token the row held before (runs.heartbeat)."""
        with self.sessions() as session:
            return runs.heartbeat(
                session,
                instance=self.instance_id,
                token=self.token,
                lease_timeout_s=self.lease_timeout_s,
            )

    def _claim(self, *, own: bool) -> int:
        with self.sessions() as session:
            pending = runs.claim_unfinished(session, instance=self.instance_id, own=own)
            stored = [(run.id, run.consist) for run in pending]
        submitted = 0
        for run_id, data in stored:
            consist = self._revalidate(run_id, data)
            if consist is None:
                continue
            try:
                self.submit(run_id, consist)
                submitted += 1
            except Exception:
                log.exception("could not hand run %s to the executor; released it", run_id)
                with self.sessions() as session:
                    runs.disown(session, run_id=run_id, instance=self.instance_id)
        return submitted

    def _revalidate(self, run_id: str, data: Any) -> engine.Consist | None:
        """The stored consist of a claimed run, validated; None, and the run failed, if
        this engine no longer accepts it (it was stored by an older one)."""
        try:
            return engine.parse_consist(data)
        except engine.ConsistError as exc:
            reason = f"the stored consist is not valid for this version of the engine: {exc}"
        except Exception as exc:  # noqa: BLE001 - a stored row no reader expected
            reason = f"the stored consist could not be read: {type(exc).__name__}: {exc}"
        with self.sessions() as session:
            runs.store_failure(session, run_id=run_id, reason=reason)
        log.warning("run %s failed: %s", run_id, reason)
        return None

    def _heartbeat_loop(self) -> None:
        while not self._stop_heartbeat.wait(self.lease_timeout_s / 4.0):
            with self._beat_lock:
                if self._stop_heartbeat.is_set():
                    return
                try:
                    self._beat()
                except Exception:
                    # the database is unreachable: health says so; try again at the next beat
                    log.exception("heartbeat of instance %s failed", self.instance_id)

    def _beat(self) -> None:
        """Renew the lease, stop runs cancelled through another instance, take over the
        runs of instances that stopped or fell silent."""
        with self._lock:
            active = list(self._active)
        found = self._renew()
        with self.sessions() as session:
            cancelled = runs.cancelled_among(session, run_ids=active)
        if found != self.token:
            log.error(
                "another process uses instance id %r (LTDSIM_INSTANCE_ID): give each instance "
                "sharing this database its own",
                self.instance_id,
            )
        for run_id in cancelled:
            self.executor.cancel(run_id)
        taken = self._claim(own=False)
        if taken:
            log.info("took over %d run(s) of a stopped or silent instance", taken)

    def submit(self, run_id: str, consist: engine.Consist) -> None:
        """Hand the stored run ``run_id`` of ``consist`` to the executor; its outcome is
        stored when it ends."""
        future = self.executor.submit(
            run_id,
            consist,
            lambda fraction: self._on_progress(run_id, fraction),
            priority=PRIORITY_QUEUED,
        )
        with self._lock:
            self._active.add(run_id)
        future.add_done_callback(lambda done: self._on_done(run_id, done))

    async def compute_now(self, consist: engine.Consist) -> Any:
        """The executor's output for ``consist``, computed ahead of queued runs and stored
        nowhere (POST /simulate). A caller that goes away (cancelled) frees the worker."""
        job_id = f"sync-{runs.new_run_id()}"
        future = self.executor.submit(job_id, consist, _no_progress, priority=PRIORITY_SYNC)
        try:
            return await asyncio.wrap_future(future)
        except asyncio.CancelledError:
            self.executor.cancel(job_id)
            raise

    def pool_info(self) -> dict[str, Any]:
        """The executor's description for GET /health."""
        return self.executor.info()

    def cancel(self, run_id: str) -> bool:
        """Mark a queued or running run cancelled and stop its computation; False if it
        was finished already."""
        with self.sessions() as session:
            stopped = runs.store_failure(
                session, run_id=run_id, reason="cancelled by request", status="cancelled"
            )
        self.executor.cancel(run_id)
        return stopped

    def stop(self) -> None:
        """Stop the executor; unfinished runs stay queued/running and resume at the next
        start, or at once on another instance sharing the database."""
        self.stopping = True
        self._stop_heartbeat.set()
        with self._beat_lock:
            pass  # a beat under way ends first, and none starts after it
        self.executor.shutdown()
        try:
            with self.sessions() as session:
                runs.release(session, instance=self.instance_id, token=self.token)
        except Exception:
            log.exception("could not release instance %s", self.instance_id)

    # -- callbacks from executor threads
    def _on_progress(self, run_id: str, fraction: float) -> None:
        if self.stopping:
            return
        now = time.monotonic()
        with self._lock:
            previous = self._last_write.get(run_id)
            starting = previous is None
            if not starting and fraction < 1.0:
                last_time, last_fraction = previous
                if (
                    now - last_time < _PROGRESS_WRITE_S
                    and fraction - last_fraction < _PROGRESS_WRITE_STEP
                ):
                    return
            self._last_write[run_id] = (now, fraction)
        with self.sessions() as session:
            runs.mark_progress(session, run_id=run_id, fraction=fraction, starting=starting)

    def _on_done(self, run_id: str, future: Future[Any]) -> None:
        with self._lock:
            self._last_write.pop(run_id, None)
            self._active.discard(run_id)
        if self.stopping:
            return  # left unfinished on purpose: re-queued at the next start
        try:
            with self.sessions() as session:
                if future.cancelled():
                    return
                error = future.exception()
                if error is None:
                    result, series = split_output(future.result())
                    runs.store_success(session, run_id=run_id, result=result, series=series)
                    log.info("run %s succeeded", run_id)
                elif isinstance(error, RunCancelled):
                    runs.store_failure(
                        session, run_id=run_id, reason=error.reason, status="cancelled"
                    )
                elif isinstance(error, RunFailed):
                    runs.store_failure(session, run_id=run_id, reason=error.reason)
                    log.warning("run %s failed: %s", run_id, error.reason)
                else:
                    reason = f"internal error: {type(error).__name__}: {error}"
                    runs.store_failure(session, run_id=run_id, reason=reason)
                    log.error("run %s failed: %s", run_id, reason)
        except Exception:
            log.exception("could not store the outcome of run %s", run_id)
