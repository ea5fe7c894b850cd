"""Replace a generated block of the README between ``<!-- NAME: start -->`` and ``<!-- NAME: end -->``."""

from __future__ import annotations

import sys
from pathlib import Path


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
