"""A throwaway PostgreSQL server of one test, in a scratch folder on 127.0.0.1.

For tests that stop and start the database server itself (a restart under load), which
must not touch the server other tests share (``LTDSIM_TEST_POSTGRES_URL``)::

    with PostgresServer() as pg:        # initdb + start; skips (fails under CI) without
        url = pg.url                    # postgresql+psycopg://postgres@127.0.0.1:<port>/postgres
        pg.stop()                       # fast shutdown: sessions are ended
        pg.start()                      # same data, same port
                                        # left: stopped, its folder removed

PostgreSQL refuses to run as root, so as root (CI, containers) its programs run as the
``postgres`` user through ``runuser``, as ``.ci/run`` does; as anyone else, as that user.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from pathlib import Path

from tests.support.parts import require
from tests.support.server import free_port


def _bin_dir() -> Path | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if found:
        return Path(found[-1]).parent
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb else None


class PostgresServer:
    """One PostgreSQL cluster made by ``initdb`` in a temporary folder (trust auth)."""

    def __init__(self) -> None:
        bin_dir = _bin_dir()
        require(bin_dir is not None, "PostgreSQL's programs (initdb, pg_ctl) are not installed")
        assert bin_dir is not None
        self.bin_dir = bin_dir
        self.as_user: str | None = None
        if os.geteuid() == 0:
            try:
                pwd.getpwnam("postgres")
            except KeyError:
                require(False, "running as root and there is no postgres user to run PostgreSQL")
            require(shutil.which("runuser") is not None, "runuser is needed to run as postgres")
            self.as_user = "postgres"
        self.folder = Path(tempfile.mkdtemp(prefix="ltdsim-pg-"))
        if self.as_user:
            shutil.chown(self.folder, user=self.as_user)
        self.data = self.folder / "data"
        self.port = free_port()
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def _run(self, program: str, *args: str) -> None:
        command = [str(self.bin_dir / program), *args]
        if self.as_user:
            command = ["runuser", "-u", self.as_user, "--", *command]
        done = subprocess.run(command, capture_output=True, text=True, timeout=60)
        if done.returncode != 0:
            log = self.folder / "log"
            raise RuntimeError(
                f"{program} failed ({done.returncode}): {done.stderr or done.stdout}\n"
                + (log.read_text(errors="replace") if log.exists() else "")
            )

    def initdb(self) -> None:
        self._run("initdb", "-D", str(self.data), "-A", "trust", "-U", "postgres")

    def start(self) -> None:
        options = f"-h 127.0.0.1 -p {self.port} -k {self.folder}"
        self._run(
            "pg_ctl",
            "-D",
            str(self.data),
            "-l",
            str(self.folder / "log"),
            "-w",
            "-o",
            options,
            "start",
        )

    def stop(self) -> None:
        """Fast shutdown (the sessions are ended), waiting until it is down."""
        self._run("pg_ctl", "-D", str(self.data), "-m", "fast", "-w", "stop")

    @property
    def running(self) -> bool:
        return (self.data / "postmaster.pid").exists()

    def __enter__(self) -> PostgresServer:
        try:
            self.initdb()
            self.start()
        except BaseException:
            shutil.rmtree(self.folder, ignore_errors=True)
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        try:
            if self.running:
                self.stop()
        finally:
            shutil.rmtree(self.folder, ignore_errors=True)
