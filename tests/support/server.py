"""Start ``ltdsim serve`` as a real subprocess on a free loopback port, for tests.

Usage::

    from tests.support.server import running_server, ServerProcess

    def test_something(tmp_path):
        with running_server(tmp_path, env={"LTDSIM_WORKERS": "1"}) as base_url:
            httpx.get(f"{base_url}/api/v1/health")

    def test_restart(tmp_path):
        with ServerProcess(tmp_path, env={...}) as server:   # started, healthy
            ...
            server.kill()       # SIGKILL, like a crash
            server.start()      # same port, same data dir
            server.terminate()  # SIGTERM (a graceful stop); returns the exit status
            ...                 # left: stopped (SIGTERM, then SIGKILL) and its workers gone

- The data dir is ``<tmp_path>/data`` unless ``LTDSIM_DATA_DIR`` is in ``env``.
- ``LTDSIM_*`` variables of the calling environment are not passed on; ``env`` is added.
- ``start`` waits until GET /api/v1/health answers 200 and, with ``wait_for_workers``
  (default), until every worker process of the pool has warmed up.
- The server's output goes to ``server.log_path``; ``server.log_text()`` reads it (it is
  shown when the server fails to come up).
- Only processes this helper started are signalled, by PID: the server, and after a
  ``kill`` the server's orphaned worker processes if they do not exit by themselves.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import httpx

REPO_ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _command(host: str, port: int) -> list[str]:
    script = Path(sys.executable).with_name("ltdsim")
    base = [str(script)] if script.exists() else [sys.executable, "-m", "app.cli"]
    return [*base, "serve", "--host", host, "--port", str(port)]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


class ServerProcess:
    """One ``ltdsim serve`` subprocess; restartable on the same port and data dir."""

    def __init__(
        self,
        tmp_path: Path,
        env: dict[str, str] | None = None,
        *,
        port: int | None = None,
        api_key: str | None = None,
        wait_for_workers: bool = True,
        start_timeout_s: float = 90.0,
    ):
        self.tmp_path = Path(tmp_path)
        self.port = port or free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.log_path = self.tmp_path / f"server-{self.port}.log"
        self.wait_for_workers = wait_for_workers
        self.start_timeout_s = start_timeout_s
        self.headers = {"Authorization": f"Bearer {api_key}"} if api_key else {}
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("LTDSIM_")}
        self.env["LTDSIM_DATA_DIR"] = str(self.tmp_path / "data")
        # Importable for the server and its workers (test tasks live in tests/).
        self.env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO_ROOT), self.env.get("PYTHONPATH", "")) if p
        )
        self.env.update(env or {})
        self.process: subprocess.Popen[bytes] | None = None
        self.worker_pids: list[int] = []

    @property
    def pid(self) -> int | None:
        return self.process.pid if self.process else None

    def health(self) -> dict:
        return httpx.get(f"{self.base_url}/api/v1/health", timeout=5).json()

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def start(self) -> ServerProcess:
        """Start the server and wait until it is healthy; returns self."""
        if self.process is not None and self.process.poll() is None:
            raise RuntimeError("the server is already running")
        log = self.log_path.open("ab")
        self.process = subprocess.Popen(
            _command("127.0.0.1", self.port),
            cwd=self.tmp_path,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        log.close()
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"ltdsim serve exited with {self.process.returncode}:\n{self.log_text()}"
                )
            try:
                response = httpx.get(f"{self.base_url}/api/v1/health", timeout=2)
                pool = response.json().get("pool", {})
                if response.status_code == 200 and (
                    not self.wait_for_workers or pool.get("alive") == pool.get("workers")
                ):
                    self.worker_pids = [p["pid"] for p in pool.get("processes", []) if p.get("pid")]
                    return self
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"ltdsim serve did not become healthy:\n{self.log_text()}")

    def kill(self, *, reap_workers_s: float = 15.0) -> None:
        """SIGKILL the server (a crash); then wait for its orphaned workers to exit.

        Workers notice a dead service themselves (closed pipe, changed parent); any still
        alive after ``reap_workers_s`` are SIGKILLed by PID and reported as an error.
        """
        if self.process is None:
            return
        with suppress(httpx.HTTPError, ValueError):
            self.worker_pids = [
                p["pid"] for p in self.health().get("pool", {}).get("processes", []) if p.get("pid")
            ] or self.worker_pids
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)
        self.process = None
        deadline = time.monotonic() + reap_workers_s
        while time.monotonic() < deadline and any(_pid_alive(pid) for pid in self.worker_pids):
            time.sleep(0.1)
        stuck = [pid for pid in self.worker_pids if _pid_alive(pid)]
        for pid in stuck:
            os.kill(pid, signal.SIGKILL)
        if stuck:
            raise RuntimeError(f"worker processes {stuck} outlived the killed server")

    def stop(self, timeout_s: float = 20.0) -> None:
        """SIGTERM (graceful shutdown), SIGKILL if it does not exit in time."""
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        self.process = None

    def terminate(self, timeout_s: float = 30.0) -> int:
        """SIGTERM, as Docker or Kubernetes stop a container; waits for the exit and
        returns its status (0: a clean stop). Raises TimeoutError if it does not exit."""
        if self.process is None:
            raise RuntimeError("the server is not running")
        self.process.send_signal(signal.SIGTERM)
        try:
            code = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=10)
            raise TimeoutError(
                f"ltdsim serve did not exit within {timeout_s:g} s of SIGTERM"
            ) from None
        self.process = None
        return code

    def restart(self) -> ServerProcess:
        self.stop()
        return self.start()

    def __enter__(self) -> ServerProcess:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()


@contextmanager
def running_server(
    tmp_path: Path, env: dict[str, str] | None = None, **options: object
) -> Iterator[str]:
    """A started ``ltdsim serve``; yields its base URL (``http://127.0.0.1:<port>``)."""
    with ServerProcess(tmp_path, env, **options) as server:  # type: ignore[arg-type]
        yield server.base_url
