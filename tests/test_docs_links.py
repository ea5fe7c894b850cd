"""The repository stands alone: nothing points outside it.

A clone has no *shared* folder (the development workspace's, where the design notes and the
thesis text lived): no text file may cite a path under it, nor a section of the design notes
("design" and a section sign), and no relative Markdown link may point at a file that does not exist.  The
thesis is cited as a bibliographic reference (README.md, "Citing") instead.

`CHECKED` lists the text files checked: every tracked text file a reader or a tool opens
(README, changelog, docs and their Sphinx extension, the package, scripts, tests, tools,
benchmarks, studies, examples, config.ini, the seabed curves' README, CI and pyproject).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: text files checked for paths outside the repository (glob patterns from the root)
CHECKED = (
    "README.md",
    "CHANGELOG.md",
    "docs/**/*.md",
    "docs/*.py",
    "docs/_ext/*.py",
    "tools/*.py",
    "benchmarks/*.md",
    "benchmarks/*.py",
    "studies/*.ini",
    "examples/*.ini",
    "seabed_curves/README.md",
    ".ci/run",
    "pyproject.toml",
    "config.ini",
    "solver.py",
    "study.py",
    "visualiser.py",
    "animator.py",
    "tools/validation_figures.py",
    "salacia/**/*.py",
    "tests/*.py",
)

#: a path under the development workspace's shared folder (written so that this file holds no
#: such path itself)
SHARED_PATH = re.compile(r"(?<![\w-])shared" + "/")
#: a section of the former design notes: "design", a section sign, a number
DESIGN_CITATION = re.compile("design \u00a7\\s*\\d")

#: folders never checked (build output, generated pages, environments)
IGNORED_PARTS = {"_build", "_generated", ".venv", "output", ".cache", "__pycache__", ".git"}


def _repository_files() -> set[Path]:
    """Tracked files plus untracked ones git does not ignore (new pages before their commit);
    every file under the root when git is unavailable."""
    try:
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                             cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return {ROOT / line for line in out.splitlines() if line}
    except (OSError, subprocess.CalledProcessError):
        return {p for p in ROOT.rglob("*") if p.is_file()}


FILES = _repository_files()


def _matching(patterns) -> list[Path]:
    out = set()
    for pattern in patterns:
        for path in ROOT.glob(pattern):
            if path.is_file() and path in FILES and not IGNORED_PARTS.intersection(path.relative_to(ROOT).parts):
                out.add(path)
    return sorted(out)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _hits(paths, pattern) -> list[str]:
    hits = []
    for path in paths:
        text = path.read_text(encoding="utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{_rel(path)}:{number}: {line.strip()[:120]}")
    return hits


def test_the_checked_files_exist():
    """Every pattern of CHECKED finds files (a renamed folder would silently check nothing)."""
    empty = [pattern for pattern in CHECKED if not _matching([pattern])]
    assert not empty, f"patterns matching no file: {empty}"


def test_no_path_under_shared():
    hits = _hits(_matching(CHECKED), SHARED_PATH)
    assert not hits, "paths outside the repository (the shared folder is not in a clone):\n" + "\n".join(hits)


def test_no_citation_of_the_design_notes():
    hits = _hits(_matching(CHECKED), DESIGN_CITATION)
    assert not hits, ("citations of design notes the repository does not contain; cite the docs page "
                      "instead (docs/theory/...):\n" + "\n".join(hits))


_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
_CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
#: inline Markdown links and images: [text](target) / ![alt](target), target without spaces
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^()\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def markdown_links(text: str) -> list[str]:
    """The targets of the inline links and images of a Markdown text, outside code."""
    text = _FENCE.sub("", text)
    text = _CODE_SPAN.sub("", text)
    return _LINK.findall(text)


def _broken_links(path: Path) -> list[str]:
    broken = []
    for target in markdown_links(path.read_text(encoding="utf-8")):
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL (https:, mailto:) or an anchor on the same page
        file_part = unquote(target.split("#", 1)[0].split("?", 1)[0])
        if not file_part:
            continue
        if file_part.startswith("/"):
            # MyST: a path from the documentation's source folder
            resolved = ROOT / "docs" / file_part.lstrip("/")
        else:
            resolved = (path.parent / file_part).resolve()
        if not resolved.exists():
            broken.append(f"{_rel(path)}: ({target})")
    return broken


MARKDOWN = [p for p in _matching(CHECKED) if p.suffix == ".md"]


def test_markdown_link_parser():
    text = ("see [a](docs/x.md) and ![fig](f.png \"title\") and [u](https://x.org/a_(b)) and\n"
            "`[not](code.md)` and [anchor](#here) and [with anchor](y.md#sec)\n"
            "```\n[fenced](nope.md)\n```\n")
    assert markdown_links(text) == ["docs/x.md", "f.png", "#here", "y.md#sec"]


@pytest.mark.parametrize("path", MARKDOWN, ids=_rel)
def test_relative_links_point_at_existing_files(path):
    broken = _broken_links(path)
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


def test_generated_pages_link_to_existing_pages():
    """The config reference turns the schema's design-note citations into links to the docs
    pages that now hold them (docs/_ext/salacia_docs.py): those pages exist."""
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import salacia_docs
    finally:
        sys.path.pop(0)
    missing = [target for _, target in salacia_docs.DESIGN_SECTIONS.values()
               if not (ROOT / "docs" / target.lstrip("/")).is_file()]
    assert not missing, missing


def test_every_generated_block_is_in_the_file_its_tool_writes():
    """Each result table's markers are in the file that tools/readme_block.BLOCK_FILES names,
    so the tools' default target follows the block."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import readme_block
    finally:
        sys.path.pop(0)
    missing = []
    for marker, name in readme_block.BLOCK_FILES.items():
        text = (ROOT / name).read_text(encoding="utf-8")
        if f"<!-- {marker}: start -->" not in text or f"<!-- {marker}: end -->" not in text:
            missing.append(f"{marker} not in {name}")
    assert not missing, missing
    assert readme_block.target("results-table") == ROOT / "README.md"
    assert readme_block.target("energy-table", "other.md") == Path("other.md")


def test_docstring_shapes_become_literals_so_sphinx_makes_no_links_of_their_symbols():
    """A shape in a numpydoc type, ``(n_p, 3)``, is made an inline literal before napoleon reads
    it: Sphinx makes a cross-reference of every word of a plain type, and ``n_p`` names
    attributes of two namedtuples (an ambiguous link).  Prose and literals are left alone."""
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import salacia_docs
    finally:
        sys.path.pop(0)
    shape = salacia_docs._shape_literals
    assert shape("    theta_p, omega_p : (n_p,) arrays") == "    theta_p, omega_p : ``(n_p,)`` arrays"
    assert shape("pinion_r : (n_p, 3) array") == "pinion_r : ``(n_p, 3)`` array"
    assert shape("k_g : float or (n_p,)") == "k_g : float or ``(n_p,)``"
    assert shape("x : see ``(a, b)`` and (n,)") == "x : see ``(a, b)`` and ``(n,)``"
    assert shape("plain prose (a, b) is not a field") == "plain prose (a, b) is not a field"
    assert shape("f : float (1/s)") == "f : float (1/s)"


def test_no_control_characters_in_the_text_files():
    """A stray escape (``"\\a"`` of ``\\approx`` written through a Python string) puts a control
    character into a page, which the browser shows as a box in the middle of an equation."""
    control = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
    hits = [f"{_rel(p)}:{n}" for p in _matching(CHECKED)
            for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
            if control.search(line)]
    assert not hits, "control characters at:\n" + "\n".join(hits)
