"""Fill docker/wheelhouse/ with every wheel the image needs, for an online or air-gapped build.

The Dockerfile installs with ``pip install --no-index --find-links /wheelhouse``, so the
image build itself never reaches a package index. Run this once where PyPI is reachable
(or on a machine that is, then copy the folder into the air-gapped lab):

    python docker/wheelhouse.py                 # wheels for CPython 3.11 on this CPU arch
    python docker/wheelhouse.py --arch aarch64  # for an ARM host

It reads the dependencies from pyproject.toml (one source of truth), adds the build
backend (setuptools, wheel) that pip needs to build ltdsim inside the image, and downloads
binary wheels for the image's interpreter and glibc (Debian bookworm: CPython 3.11,
glibc 2.36), whatever the Python that runs this script.

Run by the project's virtualenv (``.venv/bin/python docker/wheelhouse.py``, as the
container test does), it pins every dependency to the version installed there
(``constraints.txt``, also used by the image build): the image then runs exactly the
versions the tests ran with. Run by another Python, it takes the newest that match.
"""

from __future__ import annotations

import argparse
import hashlib
import platform
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DEST = ROOT / "docker" / "wheelhouse"
STAMP = ".requirements.sha256"

# The image's interpreter and C library: python:3.11-slim and Debian bookworm both have
# CPython 3.11 on glibc 2.36, so any manylinux wheel up to manylinux_2_36 runs there.
PYTHON_VERSION = "3.11"
GLIBC_MINOR = 36


def _pyproject(path: Path = ROOT / "pyproject.toml") -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def build_requirements() -> list[str]:
    """The build backend pip needs to build ltdsim itself in the image [PEP 508 strings]."""
    return list(_pyproject()["build-system"]["requires"])


def requirements() -> list[str]:
    """pip, the build backend and the runtime dependencies of ltdsim [PEP 508 strings]."""
    # pip itself too: the base image's pip (Debian's 23.0) is upgraded from the wheelhouse.
    return ["pip", *build_requirements(), *_pyproject()["project"]["dependencies"]]


def _canonical(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def installed_pins() -> list[str]:
    """``name==version`` of every package installed beside ltdsim in the running Python;
    empty when ltdsim is not installed there (not the project's environment)."""
    try:
        metadata.version("ltdsim")
    except metadata.PackageNotFoundError:
        return []
    # pip and the build backend follow pyproject's build-system, not the dev environment.
    unpinned = {"ltdsim", "pip", "setuptools", "wheel"}
    unpinned |= {
        _canonical(re.split(r"[<>=!~\[ ;]", r, maxsplit=1)[0]) for r in build_requirements()
    }
    pins = {
        _canonical(dist.metadata["Name"]): dist.version
        for dist in metadata.distributions()
        if dist.metadata["Name"] and _canonical(dist.metadata["Name"]) not in unpinned
    }
    return [f"{name}=={version}" for name, version in sorted(pins.items())]


def manylinux_platforms(arch: str, glibc_minor: int = GLIBC_MINOR) -> list[str]:
    """Every manylinux tag a glibc-2.<glibc_minor> system accepts (pip does not expand these)."""
    tags = [f"manylinux_2_{minor}_{arch}" for minor in range(glibc_minor, 4, -1)]
    return [*tags, f"manylinux2014_{arch}", f"manylinux2010_{arch}", f"manylinux1_{arch}"]


def download(dest: Path, arch: str, pins: list[str], *, force: bool = False) -> bool:
    """Download the wheels into ``dest`` within ``pins`` (constraints); return False when the
    stamp says they are current."""
    reqs = requirements()
    digest = hashlib.sha256("\n".join([arch, PYTHON_VERSION, *reqs, *pins]).encode()).hexdigest()
    stamp = dest / STAMP
    if not force and stamp.is_file() and stamp.read_text().strip() == digest:
        return False
    dest.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--disable-pip-version-check", "--quiet"]
    cmd += ["--dest", str(dest), "--only-binary=:all:", "--implementation", "cp"]
    cmd += ["--python-version", PYTHON_VERSION, "--abi", "cp" + PYTHON_VERSION.replace(".", "")]
    cmd += ["--abi", "abi3", "--abi", "none"]
    for tag in manylinux_platforms(arch):
        cmd += ["--platform", tag]
    constraints = dest / "constraints.txt"
    constraints.write_text("".join(f"{pin}\n" for pin in pins))
    subprocess.run([*cmd, "--constraint", str(constraints), *reqs], check=True)
    # What the image installs before its own source arrives (a layer that stays cached).
    runtime = requirements()[1 + len(build_requirements()) :]
    (dest / "requirements.txt").write_text("\n".join(runtime) + "\n")
    stamp.write_text(digest + "\n")
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=DEFAULT_DEST)
    parser.add_argument("--arch", default=platform.machine(), help="x86_64 or aarch64")
    parser.add_argument("--force", action="store_true", help="download even if up to date")
    args = parser.parse_args(argv)
    pins = installed_pins()
    fetched = download(args.dest, args.arch, pins, force=args.force)
    wheels = sorted(args.dest.glob("*.whl"))
    pinned = "versions of this environment" if pins else "newest versions"
    state = "" if fetched else ", already up to date"
    print(f"{args.dest}: {len(wheels)} wheels ({pinned}{state})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
