"""The compiled kernels' cache is keyed by the whole engine's source (engine/jit_cache.py).

numba checks only the file defining a kernel; a change of a function it calls in another
file (steps.accept_step inside rodas.rodas_advance) would load stale machine code.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba

import engine
from engine import jit_cache


def test_the_cache_folder_is_named_by_the_source_digest():
    assert Path(numba.config.CACHE_DIR).name == f"ltdsim-{jit_cache.source_digest()}"
    assert {"rodas.py", "steps.py", "motion.py", "devices.py"} <= set(jit_cache.engine_sources())


def test_a_change_in_any_engine_file_changes_the_digest(tmp_path, monkeypatch):
    """An edit of steps.py (not of rodas.py, which numba would check) moves the folder."""
    copy = tmp_path / "engine"
    shutil.copytree(
        Path(engine.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__")
    )
    monkeypatch.setattr(jit_cache, "_ENGINE_DIR", copy)
    jit_cache.source_digest.cache_clear()
    try:
        before = jit_cache.source_digest()
        steps = copy / "steps.py"
        steps.write_text(steps.read_text(encoding="utf-8") + "\n# changed\n", encoding="utf-8")
        jit_cache.source_digest.cache_clear()
        assert jit_cache.source_digest() != before
    finally:
        jit_cache.source_digest.cache_clear()


def test_a_given_numba_cache_dir_is_kept_as_the_parent(tmp_path):
    """The container sets NUMBA_CACHE_DIR outside the read-only site-packages."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = "import engine, numba; print(numba.config.CACHE_DIR)"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    assert Path(out) == tmp_path / f"ltdsim-{jit_cache.source_digest()}"
