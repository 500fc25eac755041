"""The numba cache lives outside the installed package (issue 13, docs/reliability.md).

A cache written beside the sources stays behind when pip uninstalls the package, and the leftover
``site-packages/model/`` then shadows an editable install as a namespace package.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import platformdirs

from groovewear import model

PACKAGE = Path(model.__file__).resolve().parent

PROBE = """
import json, os, numba
import groovewear.model._kernels as k
import numpy as np
out = np.zeros((1, 1))
k.row_peaks_into(np.array([1e-3]), np.array([1e-4]), np.array([1e9]), np.array([1.0]),
                 np.array([0.0]), np.array([1.0]), 2.5e-5, 8.66e-5, 1e-4, np.array([0.0]), np.array([2.0]), out)
print(json.dumps({"env": os.environ["NUMBA_CACHE_DIR"], "config": numba.config.CACHE_DIR,
                  "force": out[0, 0]}))
"""


def _probe(tmp_path: Path, **env: str) -> dict:
    full = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    full.pop("GROOVEWEAR_NUMBA_CACHE", None)
    full.update(env)
    proc = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=full, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_default_cache_is_the_per_user_cache_folder(tmp_path) -> None:
    got = _probe(tmp_path)
    expected = os.path.join(platformdirs.user_cache_dir("groovewear"), "numba", "groovewear.model")
    assert got["env"] == got["config"] == expected
    assert not Path(expected).resolve().is_relative_to(PACKAGE)
    assert got["force"] > 0  # the kernel ran (and was cached there)


def test_groovewear_numba_cache_moves_it_and_nothing_lands_in_the_package(tmp_path) -> None:
    cache = tmp_path / "cache"
    before = {p for p in PACKAGE.rglob("*.nb[ic]")}
    got = _probe(tmp_path, GROOVEWEAR_NUMBA_CACHE=str(cache))
    assert got["env"] == got["config"] == str(cache)
    assert any(cache.rglob("*.nbi"))  # numba's index files are there ...
    assert {p for p in PACKAGE.rglob("*.nb[ic]")} == before  # ... and none beside the sources
