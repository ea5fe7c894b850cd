"""Salacia: leg lowering, spudcan penetration and hull lifting of a jack-up installation vessel.

The package is a house of rooms, one per physical sub-model (`salacia.sea`, `salacia.hull`,
`salacia.leg`, `salacia.jackhouse`, `salacia.seabed`, `salacia.drives`), with the run's
input and output (`salacia.io`), post-processing (`salacia.post`) and studies
(`salacia.study`); `salacia.geometrybuilder` assembles them, `salacia.triton` integrates
(docs/architecture.md).

Importing the package points numba's disk cache at a folder of its own for this version of
the package's sources (unless ``NUMBA_CACHE_DIR`` is set): numba keys a cached function on
its own file only, so the compiled right-hand side of `salacia.plant`, which links the
sub-models' kernels from their modules, would otherwise stay stale after an edit of, say,
`salacia.jackhouse.contacts`.  The folder is ``~/.cache/salacia/numba/<hash>``, the hash of
the modules that hold compiled code in the package and all its subpackages
(`compiled_sources_digest`; an edit of the others, e.g. the figures, keeps the cache);
``SALACIA_CACHE_DIR`` moves it.  Older versions are removed once there are more than three
and they have not been used for a day.
"""

import hashlib
import os
import pathlib
import shutil
import time

_KEEP_VERSIONS = 3
_KEEP_SECONDS = 86400.0


def compiled_sources_digest(package: pathlib.Path) -> str:
    """16 hex digits of the SHA-256 of the package's modules that hold compiled code (those
    that mention numba or ``jitable``), in every subfolder, with their paths."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text or b"jitable" in text:
            digest.update(path.relative_to(package).as_posix().encode())
            digest.update(text)
    return digest.hexdigest()[:16]


def _numba_cache_dir() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = pathlib.Path(os.environ.get("SALACIA_CACHE_DIR", pathlib.Path.home() / ".cache" / "salacia")) / "numba"
    folder = root / compiled_sources_digest(pathlib.Path(__file__).resolve().parent)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # most recently used
        versions = sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime, reverse=True)
        for old in versions[_KEEP_VERSIONS:]:
            if time.time() - old.stat().st_mtime > _KEEP_SECONDS:
                shutil.rmtree(old, ignore_errors=True)
    except OSError:  # read-only home: numba's default, next to the sources
        return
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    import sys
    if "numba" in sys.modules:  # imported before us: its config was read already
        sys.modules["numba"].config.CACHE_DIR = str(folder)


_numba_cache_dir()
