#!/usr/bin/env python
"""Write ``constraints.txt``: the exact versions of every package installed in this
environment, which the test suite passed with.

    .venv/bin/python tools/write_constraints.py          # writes constraints.txt
    .venv/bin/python tools/write_constraints.py --check  # exit 1 if the file differs

A user who needs those versions installs with
``pip install -e '.[test]' -c constraints.txt``; CI installs unconstrained, so that a new
release of a dependency is met at every landing.
"""

from __future__ import annotations

import argparse
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OWN = "salacia-wtiv"
SKIP = {OWN, "pip", "setuptools", "wheel"}


def pinned_versions() -> list[str]:
    """``name==version`` for every distribution of this interpreter, sorted, own package left out."""
    pins = {}
    for dist in metadata.distributions():
        name = dist.metadata["Name"]
        if not name or name.lower() in SKIP:
            continue
        pins[name.lower()] = f"{name.lower()}=={dist.version}"
    return [pins[k] for k in sorted(pins)]


def constraints_text() -> str:
    head = [f"# Versions the test suite last passed with (Python {sys.version_info.major}.{sys.version_info.minor}).",
            "# Written by: .venv/bin/python tools/write_constraints.py",
            "# Install with: .venv/bin/pip install -e '.[test]' -c constraints.txt"]
    return "\n".join(head + pinned_versions()) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "constraints.txt"))
    parser.add_argument("--check", action="store_true", help="exit 1 when the file differs from this environment")
    args = parser.parse_args(argv)
    text, path = constraints_text(), Path(args.out)
    if args.check:
        same = path.exists() and path.read_text() == text
        print(f"{path}: {'up to date' if same else 'differs from this environment'}")
        return 0 if same else 1
    path.write_text(text)
    print(f"wrote {path} ({text.count(chr(10)) - 3} packages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
