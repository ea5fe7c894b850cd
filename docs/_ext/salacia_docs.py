"""Sphinx extension of Salacia's documentation: the pages generated from the code.

At the start of every build (``builder-inited``) this writes Markdown files into
``docs/_generated/`` (ignored by git and excluded from the sources), which the pages pull
in with MyST's ``{include}``:

- ``config-reference.md``: every ``config.ini`` section and key from the schema of
  `salacia.config` (``SECTIONS``, the dataclass fields and their ``param`` metadata: unit,
  doc, lo/hi, choices), with its default, unit, allowed range and meaning;
- ``results-variables.md``: the time series of results.nc from `salacia.io.results.RUN_SERIES`
  and the dimensions from `salacia.io.results.DIM_LONG_NAMES`;
- ``summary-keys.md``: the keys of summary.json in the order of
  `salacia.post.neptunus.SUMMARY_KEYS`, each with its unit (from the key's suffix) and the
  meaning written in `SUMMARY_MEANINGS` below.  A key the code has and this file does not
  explain is a build warning (an error under ``-W``): the table cannot fall behind;
- ``examples.md`` and ``studies.md``: the shipped ``examples/*.ini`` and ``studies/*.ini``
  with the header comment each file carries;
- ``command-line.md``: the ``--help`` of every command (`COMMANDS`), from its own parser;
- ``figures.md``: the run figures of `salacia.post.neptunus.FIGURES`, by name.

It also keeps the API reference readable from docstrings written as plain text: a ``|x|``
(an absolute value) is escaped before docutils reads it as a substitution, and the markup
problems docutils still finds *inside docstrings of salacia/*.py* are collected into
``<outdir>/docstring-markup.txt`` instead of failing the build (their count is printed at
the end).  ``SALACIA_DOCS_STRICT_DOCSTRINGS=1`` counts them as warnings again.  Problems in
the pages themselves always count.
"""

from __future__ import annotations

import configparser
import logging
import math
import os
import re
from dataclasses import MISSING, fields
from pathlib import Path

try:  # Sphinx's logger inside a build; the standard one where the tests import this module
    from sphinx.util import logging as sphinx_logging
except ImportError:  # the [test] extra has no Sphinx
    sphinx_logging = logging

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"

log = sphinx_logging.getLogger(__name__)

#: a citation of a section of the project's former design notes in the schema's docstrings
#: ("design" + section sign + N; the notes are not part of the repository) points at the
#: page that now holds that part; the generated pages link there
DESIGN_SECTIONS = {
    "2": ("Architecture", "/architecture.md"),
    "3": ("Theory: sea", "/theory/sea.md"),
    "4": ("Theory: hull", "/theory/hull.md"),
    "5": ("Theory: leg", "/theory/leg.md"),
    "6": ("Theory: jack house", "/theory/jack-house.md"),
    "7": ("Theory: seabed", "/theory/seabed.md"),
    "8": ("Theory: induction machine", "/theory/machine.md"),
    "9": ("Theory: inverters and control", "/theory/control.md"),
    "10": ("Outputs", "/user-guide/outputs.md"),
    "11": ("Theory: integration", "/theory/integration.md"),
}

#: meaning of every summary.json key (`salacia.post.neptunus.SUMMARY_KEYS`); SI units from the suffix
SUMMARY_MEANINGS = {
    "complete": "whether the run reached its duration",
    "stop_reason": "why it stopped (`duration reached`, an interrupt, a divergence with its diagnosis, a trip)",
    "t_end_s": "last simulated time written",
    "wall_time_s": "wall-clock time of the run",
    "simulated_per_wall": "simulated seconds per wall second",
    "first_impact_time_s": "first contact of the spudcan tip with the seabed",
    "impact_count": "separate contact episodes (tip below the mudline), counted at every step",
    "settlement_time_s": "start of the last contact episode, the one that lasts to the end (null if the "
                         "spudcan is off the seabed at the end or the run is incomplete)",
    "bearing_episode_count": "episodes in which the soil pushes (V > 0) while the tip is below the mudline",
    "last_bearing_start_s": "start of the last bearing episode",
    "max_penetration_m": "largest depth of the spudcan tip below the mudline",
    "peak_seabed_vertical_N": "largest vertical seabed reaction on the spudcan",
    "peak_seabed_horizontal_N": "largest horizontal seabed reaction, \u221a(Hx\u00b2 + Hy\u00b2)",
    "peak_seabed_moment_Nm": "largest seabed moment on the spudcan, \u221a(Mx\u00b2 + My\u00b2)",
    "peak_impact_velocity_m_s": "largest downward spudcan speed at the first step of a contact episode",
    "peak_chord_tension_N": "largest chord axial tension (tension positive)",
    "peak_chord_compression_N": "largest chord axial compression",
    "q2_max": "largest chord compression over its Euler buckling load, q\u00b2 = P/P_cr",
    "peak_pinion_force_N": "largest pinion force on a rack",
    "pinion_contact_losses": "backlash traversals of all pinions (teeth leaving contact)",
    "load_sharing_spread": "largest (max \u2212 min)/mean of the pinion forces within a chord (output samples)",
    "rack_phase_difference_max_m": "largest spread of the three racks' displacement relative to the hull "
                                   "at the lowest pinion level (output samples)",
    "beta_observed": "jacking share of the leg bending moment, moment-weighted over the run "
                     "([jack house](/theory/jack-house.md))",
    "peak_leg_moment_roll_Nm": "largest leg bending moment about x at the jack house",
    "peak_leg_moment_pitch_Nm": "largest leg bending moment about y at the jack house",
    "peak_machine_torque_Nm": "largest electromagnetic torque of any machine",
    "peak_torque_over_breakdown": "that torque over the machine's breakdown torque",
    "leg_speed_rms_error_m_s": "rms of the leg speed (from the rotor speeds) against its setpoint",
    "energy_regenerated_J": "terminal energy of the controller samples in which the machines regenerate, "
                            "summed (not an energy flow: DTC exchanges energy with the bus inside a sample)",
    "energy_consumed_J": "terminal energy of the samples in which the machines consume, summed",
    "energy_supplied_J": "net energy from the supply (negative: the ideal source took energy back)",
    "energy_chopper_J": "energy burnt in the brake chopper (`[inverter] dcLink = chopper`)",
    "energy_copper_loss_J": "copper losses of all machines",
    "energy_shaft_loss_J": "work of the machines' shaft loss torque (iron, friction, windage)",
    "energy_gear_friction_J": "work of the gearboxes' tooth friction",
    "peak_dc_link_voltage_V": "largest voltage of the shared DC bus",
    "hull_heave_initial_amplitude_m": "hull heave amplitude over the first wave period",
    "hull_heave_final_amplitude_m": "hull heave amplitude over the last wave period",
    "hull_lift_m": "mean hull heave over the last wave period: the lift above the initial draught",
}

#: unit of a summary key from its suffix (longest first)
_SUFFIX_UNITS = (("_m_s", "m/s"), ("_Nm", "N m"), ("_N", "N"), ("_J", "J"), ("_V", "V"), ("_A", "A"),
                 ("_rad", "rad"), ("_s", "s"), ("_m", "m"))


# --------------------------------------------------------------------------- helpers


def _md(text: str) -> str:
    """Plain text of the code (docstrings, metadata) as safe Markdown inline text."""
    text = text.replace("``", "`")
    out, literal = [], False
    for part in re.split(r"(`)", text):
        if part == "`":
            literal = not literal
            out.append(part)
        elif literal:
            out.append(part.replace("|", "\\|"))
        else:
            out.append(re.sub(r"([\\*|<>$\[\]])", r"\\\1", part))
    return _design_links("".join(out))


_SECTION = "\u00a7"
_DESIGN_CITATION = re.compile("design " + _SECTION + r"(\d+)([-\u2013]" + _SECTION + r"\d+)?(?: estimate)?")


def _design_target(m: re.Match) -> tuple[str, str]:
    """(title, page) of a design-note citation; a range of sections → the Theory index."""
    if m.group(2):
        return "Theory", "/theory/index.md"
    return DESIGN_SECTIONS.get(m.group(1), ("Theory", "/theory/index.md"))


def _design_links(text: str) -> str:
    """A design-note citation (outside the repository) → a link to the page that holds it."""
    def one(m: re.Match) -> str:
        title, target = _design_target(m)
        return f"[{title}]({target})"
    return _DESIGN_CITATION.sub(one, text)


def _number(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _allowed(meta) -> str:
    if meta.get("choices"):
        return " \\| ".join(f"`{c}`" for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    kind = meta.get("kind", "")
    note = {"windows": "list of t0-t1 windows", "strings": "comma-separated list"}.get(kind, "")
    if lo is None and hi is None:
        return note or "–"
    left = "(" if meta.get("lo_open") or lo is None else "["
    right = ")" if meta.get("hi_open") or hi is None else "]"
    lo_s = "−∞" if lo is None else _number(lo)
    hi_s = "∞" if hi is None or (isinstance(hi, float) and math.isinf(hi)) else _number(hi)
    text = f"{left}{lo_s}, {hi_s}{right}"
    return f"{text}; {note}" if note else text


def _cell(text: str) -> str:
    return text.replace("\n", " ").strip() or "–"


# --------------------------------------------------------------------------- pages


def config_reference() -> str:
    """The config reference: one table per section of the schema."""
    from salacia import config

    lines = ["<!-- generated by docs/_ext/salacia_docs.py from salacia/config.py: do not edit -->", ""]
    for name, cls in config.SECTIONS.items():
        doc = (cls.__doc__ or "").strip()
        head, _, rest = doc.partition("\n")
        title = head.split(":", 1)[1].strip() if head.startswith(f"[{name}]") and ":" in head else head
        title = title[:1].upper() + title[1:]
        lines += [f"## `[{name}]`", "", _md(title), ""]
        body = " ".join(line.strip() for line in rest.strip().splitlines())
        if body:
            lines += [_md(body), ""]
        lines += ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
        for f in fields(cls):
            meta = f.metadata
            default = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
            shown = config.format_value(default)
            shown = f"`{shown}`" if shown else "(empty)"
            lines.append(f"| `{config.snake_to_camel(f.name)}` | {shown} | {_md(meta.get('unit', '-'))} | "
                         f"{_allowed(meta)} | {_cell(_md(meta.get('doc', '')))} |")
        lines.append("")
    n = sum(len(fields(c)) for c in config.SECTIONS.values())
    lines += [f"{len(config.SECTIONS)} sections, {n} keys.", ""]
    return "\n".join(lines)


def results_variables() -> str:
    """results.nc: the time series and the dimensions."""
    from salacia.io import results

    lines = ["<!-- generated by docs/_ext/salacia_docs.py from salacia/io/results.py: do not edit -->", "",
             "| variable | dimensions | units | meaning |", "|---|---|---|---|"]
    for name, s in results.RUN_SERIES.items():
        dims = ", ".join(("time",) + tuple(s.dims))
        lines.append(f"| `{name}` | {dims} | {_md(s.units)} | {_cell(_md(s.long_name))} |")
    lines += ["", "With `[leg] hydrodynamics = morison` the file also holds the leg's hydrodynamic loads:", "",
              "| variable | dimensions | units | meaning |", "|---|---|---|---|"]
    for name, s in results.LEG_HYDRO_SERIES.items():
        dims = ", ".join(("time",) + tuple(s.dims))
        lines.append(f"| `{name}` | {dims} | {_md(s.units)} | {_cell(_md(s.long_name))} |")
    lines += ["", "Dimensions (their coordinates carry these `long_name`s):", "",
              "| dimension | meaning |", "|---|---|", "| `time` | simulated time from the start of the run [s] |"]
    for dim, meaning in results.DIM_LONG_NAMES.items():
        lines.append(f"| `{dim}` | {_cell(_md(meaning))} |")
    lines.append("")
    return "\n".join(lines)


def summary_keys() -> tuple[str, list[str]]:
    """summary.json's keys; the second item names the keys without a meaning here."""
    from salacia.post import neptunus

    missing = [k for k in neptunus.SUMMARY_KEYS if k not in SUMMARY_MEANINGS]
    lines = ["<!-- generated by docs/_ext/salacia_docs.py from salacia/post/neptunus.py SUMMARY_KEYS: do not "
             "edit -->", "", "| key | unit | meaning |", "|---|---|---|"]
    for key in neptunus.SUMMARY_KEYS:
        unit = next((u for suffix, u in _SUFFIX_UNITS if key.endswith(suffix)), "–")
        if key in ("complete", "stop_reason", "impact_count", "bearing_episode_count", "pinion_contact_losses"):
            unit = "–"
        meaning = SUMMARY_MEANINGS.get(key, "(not yet described: add it to docs/_ext/salacia_docs.py)")
        lines.append(f"| `{key}` | {unit} | {meaning} |")
    lines.append("")
    return "\n".join(lines), missing


def _header_comment(path: Path) -> list[str]:
    """The leading ``;`` comment lines of an ini file, without the ``;``."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith(";"):
            break
        out.append(line[1:].rstrip()[1:] if line[1:2] == " " else line[1:].rstrip())
    return out


def examples_page() -> str:
    lines = ["<!-- generated by docs/_ext/salacia_docs.py from examples/*.ini: do not edit -->", ""]
    for path in sorted((ROOT / "examples").glob("*.ini")):
        lines += [f"## `examples/{path.name}`", "", "```text", *_header_comment(path), "```", "",
                  "```bash", f".venv/bin/python solver.py --config examples/{path.name}", "```", ""]
    return "\n".join(lines)


def studies_page() -> str:
    lines = ["<!-- generated by docs/_ext/salacia_docs.py from studies/*.ini: do not edit -->", ""]
    for path in sorted((ROOT / "studies").glob("*.ini")):
        cp = configparser.ConfigParser(inline_comment_prefixes=(";",), interpolation=None)
        cp.optionxform = str
        cp.read(path, encoding="utf-8")
        kind = next((s for s in ("grid", "cases", "one_at_a_time") if cp.has_section(s)), "?")
        axes = ", ".join(f"`{k}`" for k in cp[kind]) if kind != "?" else "–"
        description = cp.get("study", "description", fallback="").strip()
        lines += [f"### `studies/{path.name}`", "", f"{_md(description)}. Axes (`[{kind}]`): {axes}.", "",
                  "```text", *_header_comment(path), "```", ""]
    return "\n".join(lines)


#: (command line shown, module to import, its main's argv for --help)
COMMANDS = (
    ("python solver.py", "solver", ["--help"]),
    ("python visualiser.py", "visualiser", ["--help"]),
    ("python animator.py", "animator", ["--help"]),
    ("python -m salacia.post.vtk_export", "salacia.post.vtk_export", ["--help"]),
    ("python study.py", "study", ["--help"]),
    ("python study.py plot", "study", ["plot", "--help"]),
    ("python study.py report", "study", ["report", "--help"]),
    ("python tools/validation_figures.py", "validation_figures", ["--help"]),
    ("python -m salacia.geometrybuilder modes", "salacia.geometrybuilder", ["modes", "--help"]),
    ("python -m salacia.seabed.curves generate", "salacia.seabed.curves", ["generate", "--help"]),
)


def _help_text(shown: str, module: str, argv: list[str]) -> str:
    """What ``<command> --help`` prints, from the command's own argparse parser."""
    import contextlib
    import importlib
    import io
    import sys

    old_argv, old_columns = sys.argv, os.environ.get("COLUMNS")
    sys.argv = [shown.split()[-1] if shown.startswith("python -m") else shown.split()[1]]
    os.environ["COLUMNS"] = "92"
    buffer = io.StringIO()
    try:
        main = importlib.import_module(module).main
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(io.StringIO()):
            try:
                main(argv)
            except SystemExit:
                pass
    finally:
        sys.argv = old_argv
        if old_columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old_columns
    # a design-note citation in a help text → the docs page that holds that part, as text
    return _DESIGN_CITATION.sub(lambda m: "docs" + _design_target(m)[1], buffer.getvalue().rstrip())


def command_line_page() -> str:
    lines = ["<!-- generated by docs/_ext/salacia_docs.py from each command's parser: do not edit -->", ""]
    for shown, module, argv in COMMANDS:
        text = _help_text(shown, module, argv)
        if not text:
            log.warning("no --help text from %s (%s)", shown, module, type="salacia", subtype="cli")
        lines += [f"### `{shown}`", "", "```text", text, "```", ""]
    return "\n".join(lines)


def figures_page() -> str:
    from salacia.post import neptunus

    lines = ["<!-- generated by docs/_ext/salacia_docs.py from salacia/post/neptunus.py FIGURES: do not edit -->", "",
             "| figure (`--figures NAME`) | shows | needs |", "|---|---|---|"]
    for spec in neptunus.FIGURES:
        needs = ", ".join(f"`{v}`" for v in spec.requires)
        lines.append(f"| `{spec.name}` | {_md(spec.title)} | {needs} |")
    lines.append("")
    return "\n".join(lines)


def _write(name: str, text: str) -> None:
    """Write a generated page (only when it changed, so Sphinx rereads only what changed)."""
    GENERATED.mkdir(exist_ok=True)
    path = GENERATED / name
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def generate(app=None) -> None:
    _write("config-reference.md", config_reference())
    _write("results-variables.md", results_variables())
    text, missing = summary_keys()
    _write("summary-keys.md", text)
    for key in missing:
        log.warning("summary.json key %r (salacia.post.neptunus.SUMMARY_KEYS) has no meaning in "
                    "docs/_ext/salacia_docs.py SUMMARY_MEANINGS", key, type="salacia", subtype="summary")
    _write("examples.md", examples_page())
    _write("studies.md", studies_page())
    _write("command-line.md", command_line_page())
    _write("figures.md", figures_page())


# --------------------------------------------------------------------------- docstrings

_PIPE = re.compile(r"(``.*?``|`[^`]*`)|\|")


def _escape_pipes(line: str) -> str:
    """``|x|`` outside literals and roles → ``\\|x\\|`` (docutils reads ``|x|`` as a substitution)."""
    return _PIPE.sub(lambda m: m.group(1) or "\\|", line)


def _design_roles(line: str) -> str:
    """A design-note citation in a docstring → a ``:doc:`` link to the page that holds it."""
    def one(m: re.Match) -> str:
        title, target = _design_target(m)
        return f":doc:`{title} <{target[:-3]}>`"
    return _DESIGN_CITATION.sub(one, line)


# "name : (n_p, 3) array" in a numpydoc section: the shape, outside literals and roles
_FIELD_TYPE = re.compile(r"^(\s*[\w*, ]+ : )(.*)$")
_SHAPE = re.compile(r"(``.*?``|`[^`]*`)|(\((?:[\w.+\-]+, ?)+[\w.+\-]*\))")


def _shape_literals(line: str) -> str:
    """A shape in a parameter's type, ``(n_p, 3)``, → an inline literal.

    Sphinx turns every word of a plain-text type into a cross-reference; a shape's symbol
    such as ``n_p`` would then link to whichever attribute bears that name.  A type with a
    literal in it is kept as written (no links made from it)."""
    m = _FIELD_TYPE.match(line)
    if m is None:
        return line
    head, spec = m.groups()
    return head + _SHAPE.sub(lambda s: s.group(1) or f"``{s.group(2)}``", spec)


def process_docstring(app, what, name, obj, options, lines) -> None:
    lines[:] = [_design_roles(_shape_literals(_escape_pipes(line))) for line in lines]


class _DocstringMarkupFilter(logging.Filter):
    """Keeps docutils' markup complaints about salacia's docstrings out of the warning count."""

    def __init__(self):
        super().__init__()
        self.held: list[str] = []

    def filter(self, record: logging.LogRecord) -> bool:
        if os.environ.get("SALACIA_DOCS_STRICT_DOCSTRINGS") == "1":
            return True
        try:
            message = record.getMessage()
        except Exception:  # noqa: BLE001 - never break the build's logging
            return True
        location = str(getattr(record, "location", "") or "")
        kind = getattr(record, "type", "")
        in_docstring = "docstring of salacia" in location or "docstring of salacia" in message
        ambiguous = kind == "ref" and "more than one target found" in message
        # docutils' own messages carry the type "docutils" from Sphinx 8.1 on, none before
        if (in_docstring and kind in ("docutils", "", None)) or ambiguous:
            self.held.append(f"{location}: {message}" if location else message)
            return False
        return True


_FILTER = _DocstringMarkupFilter()


def _install_filter(app) -> None:
    for handler in logging.getLogger("sphinx").handlers:
        if type(handler).__name__ == "WarningStreamHandler" and _FILTER not in handler.filters:
            handler.filters.insert(0, _FILTER)


def build_finished(app, exception) -> None:
    if exception is not None:
        return
    out = Path(app.outdir) / "docstring-markup.txt"
    if not _FILTER.held:
        out.unlink(missing_ok=True)  # an earlier build's list no longer holds
        return
    out.write_text("\n".join(_FILTER.held) + "\n", encoding="utf-8")
    log.info("salacia_docs: %d markup problem(s) in salacia docstrings, not counted as warnings: %s",
             len(_FILTER.held), out)


def setup(app):
    _install_filter(app)
    app.connect("builder-inited", generate)
    app.connect("autodoc-process-docstring", process_docstring, priority=100)
    app.connect("build-finished", build_finished)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
