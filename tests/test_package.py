"""The package's import-time set-up: numba's disk cache keyed on the version of the sources."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _cache_dir(env):
    out = subprocess.run([sys.executable, "-c", "import os, salacia; print(os.environ['NUMBA_CACHE_DIR'])"],
                         cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


def test_numba_cache_folder_per_source_version(tmp_path):
    """A folder per hash of the package's sources (so a kernel linked into plant's cached
    right-hand side is recompiled when its own module changes); a user's NUMBA_CACHE_DIR wins."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["SALACIA_CACHE_DIR"] = str(tmp_path)
    folder = _cache_dir(env)
    assert folder.parent == tmp_path / "numba" and len(folder.name) == 16 and folder.is_dir()
    assert _cache_dir(env) == folder  # same sources, same folder
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    assert _cache_dir(env) == tmp_path / "mine"


def test_numba_cache_hash_covers_the_subpackages(tmp_path):
    """An edit of a compiled module inside a room (salacia/jackhouse/contacts.py, whose kernels
    plant's right-hand side links) gives a new cache folder; an edit of a module without
    compiled code (a figure) keeps it."""
    import shutil

    from salacia import compiled_sources_digest

    copy = tmp_path / "salacia"
    shutil.copytree(ROOT / "salacia", copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = compiled_sources_digest(copy)
    assert compiled_sources_digest(ROOT / "salacia") == before
    figures = copy / "study" / "figures.py"
    figures.write_text(figures.read_text() + "\n# an edit without compiled code\n")
    assert compiled_sources_digest(copy) == before
    nested = copy / "jackhouse" / "contacts.py"
    assert b"jitable" in nested.read_bytes()
    nested.write_text(nested.read_text() + "\n# an edit of a compiled module in a subpackage\n")
    assert compiled_sources_digest(copy) != before
