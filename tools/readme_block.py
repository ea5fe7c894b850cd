"""Replace a generated block between ``<!-- NAME: start -->`` and ``<!-- NAME: end -->``.

The blocks live in the README (the thesis comparison) and in the documentation's result
pages; `BLOCK_FILES` names the file that holds each block, so every tool's default target
follows its block (`target`).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: marker name -> the file (relative to the repository root) that holds the block
BLOCK_FILES = {
    "results-table": "README.md",
    "default-results-table": "docs/results/extended-physics.md",
    "cummins-virgin-results-table": "docs/results/extended-physics.md",
    "irregular-table": "docs/results/irregular-seas.md",
    "energy-table": "docs/results/energy.md",
    "four-legs-table": "docs/results/four-leg-strategies.md",
    "four-legs-300s-table": "docs/results/four-legs.md",
    "benchmarks-table": "docs/results/speed.md",
}


def target(marker: str, given: str | Path | None = None) -> Path:
    """The file a tool writes the block ``marker`` into: ``given`` if set, else the block's
    file of `BLOCK_FILES` (the README for a marker not listed there)."""
    if given is not None:
        return Path(given)
    return ROOT / BLOCK_FILES.get(marker, "README.md")


def replace_block(readme: Path, marker: str, lines: list[str], check: bool) -> int:
    """Write ``lines`` between the markers of ``marker`` in ``readme`` (``check``: only
    compare).  Returns the exit status: 0 written or equal, 1 differs (check), 2 no markers."""
    start, end = f"<!-- {marker}: start -->", f"<!-- {marker}: end -->"
    text = readme.read_text(encoding="utf-8").splitlines()
    try:
        a, b = text.index(start), text.index(end)
    except ValueError:
        print(f"{readme}: markers {start} / {end} not found", file=sys.stderr)
        return 2
    new = text[:a + 1] + lines + text[b:]
    if check:
        return 0 if new == text else 1
    readme.write_text("\n".join(new) + "\n", encoding="utf-8")
    print(f"{readme}: block {marker} written")
    return 0
