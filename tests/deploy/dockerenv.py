"""A private Docker engine for the container smoke test, with no registry and no bridge.

No Docker daemon runs here and no image registry is reachable, so the test brings its own:

- ``dockerd`` started with ``--bridge=none --iptables=false`` on a unix socket of its own
  (data root cached between runs, exec root and pid file fresh per run), stopped by PID;
- a base image made with ``debootstrap --variant=minbase bookworm`` (+ python3, venv)
  from the Debian mirror apt is configured with, imported with ``docker import``; the
  root filesystem tarball is cached, so later runs only import it (or find the image);
- every container on ``--network=host`` bound to 127.0.0.1, removed by container id.

The cache lives in ``$LTDSIM_CI_CACHE`` (default /var/cache/ltdsim-ci).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

CACHE_DIR = Path(os.environ.get("LTDSIM_CI_CACHE", "/var/cache/ltdsim-ci"))
BASE_IMAGE = "ltdsim-base:bookworm"
SUITE = "bookworm"
# passwd for useradd (as in debian:bookworm-slim); python3-venv for `python3 -m venv`.
BASE_PACKAGES = ("python3", "python3-venv", "passwd")
FALLBACK_MIRROR = "http://deb.debian.org/debian"
# What an official image sets and `docker import` does not.
BASE_CHANGES = (
    "ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin",
    "ENV LANG=C.UTF-8",
    'CMD ["python3"]',
)


def missing_tools() -> list[str]:
    """The system parts the smoke test needs that this machine lacks."""
    missing = [tool for tool in ("dockerd", "docker", "debootstrap") if shutil.which(tool) is None]
    if os.geteuid() != 0:
        missing.append("root (dockerd and debootstrap need it)")
    return missing


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


# ---- the Debian mirror apt already uses ------------------------------------------------------


def _deb822_stanzas(text: str) -> Iterator[dict[str, str]]:
    for block in re.split(r"\n\s*\n", text):
        fields: dict[str, str] = {}
        key = None
        for line in block.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            if line[0].isspace() and key:
                fields[key] += " " + line.strip()
            elif ":" in line:
                key, value = line.split(":", 1)
                key = key.strip().lower()
                fields[key] = value.strip()
        if fields:
            yield fields


def debian_mirror(apt_dir: Path = Path("/etc/apt"), suite: str = SUITE) -> str:
    """The first configured ``deb`` source serving ``suite`` itself (not -security/-updates)."""
    for path in sorted(apt_dir.glob("sources.list.d/*.sources")):
        for stanza in _deb822_stanzas(path.read_text(encoding="utf-8", errors="replace")):
            if stanza.get("enabled", "yes").lower() == "no":
                continue
            if (
                "deb" in stanza.get("types", "").split()
                and suite in stanza.get("suites", "").split()
            ):
                return stanza.get("uris", "").split()[0]
    lists = [apt_dir / "sources.list", *sorted(apt_dir.glob("sources.list.d/*.list"))]
    for path in lists:
        if not path.is_file():
            continue
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            words = re.sub(r"\[[^]]*\]", "", line.split("#", 1)[0]).split()
            if len(words) >= 3 and words[0] == "deb" and words[2] == suite:
                return words[1]
    return FALLBACK_MIRROR


# ---- the base image root filesystem ---------------------------------------------------------


@contextlib.contextmanager
def cache_lock(cache_dir: Path = CACHE_DIR) -> Iterator[None]:
    """Serialise concurrent smoke tests sharing one cache."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    with open(cache_dir / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def base_rootfs_tarball(cache_dir: Path = CACHE_DIR, log=print) -> Path:
    """Debian bookworm minbase + python3 as a tarball, built once with debootstrap and cached."""
    tarball = cache_dir / f"ltdsim-base-{SUITE}.tar"
    if tarball.is_file():
        return tarball
    mirror = debian_mirror()
    log(f"debootstrap {SUITE} from {mirror} (cached afterwards in {tarball})")
    with tempfile.TemporaryDirectory(dir=cache_dir, prefix="rootfs-") as tmp:
        root = Path(tmp) / "root"
        cmd = ["debootstrap", "--variant=minbase", "--include=" + ",".join(BASE_PACKAGES)]
        subprocess.run([*cmd, SUITE, str(root), mirror], check=True, capture_output=True)
        # What a slim image leaves out: package caches and lists, documentation.
        for junk in (
            "var/cache/apt/archives",
            "var/lib/apt/lists",
            "usr/share/doc",
            "usr/share/man",
        ):
            shutil.rmtree(root / junk, ignore_errors=True)
            (root / junk).mkdir(parents=True, exist_ok=True)
        partial = tarball.with_suffix(".partial")
        subprocess.run(["tar", "-C", str(root), "-cf", str(partial), "."], check=True)
        partial.rename(tarball)
    return tarball


# ---- a private dockerd ------------------------------------------------------------------------


class DockerDaemon:
    """``dockerd`` on its own socket without the default bridge, started and stopped by PID."""

    def __init__(self, data_root: Path, run_dir: Path) -> None:
        self.data_root = data_root
        self.run_dir = run_dir
        self.socket = run_dir / "docker.sock"
        self.pidfile = run_dir / "dockerd.pid"
        self.log_path = run_dir / "dockerd.log"
        self.process: subprocess.Popen | None = None
        self.env = {
            **os.environ,
            "DOCKER_HOST": f"unix://{self.socket}",
            "DOCKER_CONFIG": str(run_dir / "client-config"),
            # The classic builder: it needs no buildx plugin and no frontend image.
            "DOCKER_BUILDKIT": "0",
        }

    def start(self, timeout_s: float = 60) -> None:
        self.data_root.mkdir(parents=True, exist_ok=True)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        cmd = [
            "dockerd",
            f"--data-root={self.data_root}",
            f"--exec-root={self.run_dir / 'exec'}",
            f"--pidfile={self.pidfile}",
            f"--host=unix://{self.socket}",
            "--bridge=none",
            "--iptables=false",
            "--ip6tables=false",
            "--ip-forward=false",
            "--ip-masq=false",
            "--userland-proxy=false",
            # Own containerd namespaces: never touch a system Docker's containers.
            "--containerd-namespace=ltdsim-ci",
            "--containerd-plugins-namespace=ltdsim-ci-plugins",
        ]
        with open(self.log_path, "wb") as log:
            self.process = subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"dockerd exited {self.process.returncode}:\n{self.log_tail()}")
            if self.socket.exists() and self.docker("version", check=False).returncode == 0:
                return
            time.sleep(0.3)
        raise RuntimeError(f"dockerd not ready after {timeout_s} s:\n{self.log_tail()}")

    def stop(self, timeout_s: float = 30) -> None:
        """Stop the daemon we started (it stops its own containerd), by its PID."""
        if self.process is None or self.process.poll() is not None:
            return
        self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=10)

    def log_tail(self, lines: int = 30) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def docker(
        self, *args: str, check: bool = True, timeout_s: float = 600, **kwargs
    ) -> subprocess.CompletedProcess:
        """Run the docker CLI against this daemon; output captured as text."""
        proc = subprocess.run(
            ["docker", *args],
            env=self.env,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            **kwargs,
        )
        if check and proc.returncode != 0:
            raise RuntimeError(
                f"docker {' '.join(args[:3])} ... exited {proc.returncode}:\n"
                f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
            )
        return proc

    def has_image(self, ref: str) -> bool:
        return self.docker("image", "inspect", ref, check=False).returncode == 0

    def ensure_base_image(self, tarball: Path) -> None:
        """Import the debootstrap tarball as BASE_IMAGE unless the cached data root has it."""
        if self.has_image(BASE_IMAGE):
            return
        changes = [arg for change in BASE_CHANGES for arg in ("--change", change)]
        self.docker("import", *changes, str(tarball), BASE_IMAGE)

    def run_detached(
        self,
        image: str,
        *command: str,
        env: dict[str, str],
        name: str,
        health_cmd: str = "",
        data_volume: str = "",
    ) -> str:
        """Start a container on the host network; return its id. ``data_volume``: the
        container runs read-only (``--read-only``) with this named volume at /data."""
        options = [arg for key, value in env.items() for arg in ("--env", f"{key}={value}")]
        if health_cmd:
            options.append(f"--health-cmd={health_cmd}")
        if data_volume:
            options += ["--read-only", f"--volume={data_volume}:/data"]
        proc = self.docker(
            "run",
            "--detach",
            "--rm",
            "--network=host",
            f"--name={name}",
            *options,
            image,
            *command,
        )
        return proc.stdout.strip()

    def remove(self, *container_ids: str) -> None:
        """Kill and remove containers (with their anonymous volumes) by id."""
        self.docker("rm", "--force", "--volumes", *container_ids, check=False, timeout_s=120)

    def remove_volumes(self, *names: str) -> None:
        self.docker("volume", "rm", "--force", *names, check=False, timeout_s=60)

    def logs(self, container_id: str) -> str:
        proc = self.docker("logs", "--tail", "60", container_id, check=False, timeout_s=30)
        return proc.stdout + proc.stderr
