"""Bad input: the one error type of Salacia's input checks, and the helpers that word them.

The config schema (`salacia.config`) and every sub-model's own checks raise `InputError`
with ``(section, key, value, message)`` problems, so that a user reads which key of
config.ini to change and what is allowed; `InputWarning` is a doubtful input that still runs.
This module imports nothing of the model.
"""

from __future__ import annotations

import math
import re
from typing import Any

__all__ = ["InputError", "InputWarning", "snake_to_camel", "camel_to_snake", "pick_key", "round_down",
           "round_up", "format_value"]


class InputError(ValueError):
    """One or more invalid inputs of a run, each named by its config section and key.

    ``problems`` is a list of ``(section, key, value, message)`` tuples.  ``key`` is the
    config key (``waveHeight``) or the parameter's field name (``wave_height``), which is
    shown as the key: a sub-model names its own parameters without knowing the ini syntax.
    """

    def __init__(self, problems: list[tuple[str, str, Any, str]], source: str = "config",
                 overridden=frozenset()):
        self.problems = list(problems)
        self.source = source
        items = []
        for section, key, value, message in self.problems:
            key = snake_to_camel(key) if "_" in key else key
            where = f"[{section}] {key}" if key else f"[{section}]"
            if (section, key) in overridden:
                where += " (override)"
            shown = "" if value is None else f" = {value!r}"
            items.append(f"{where}{shown}: {message}")
        # one problem: one line naming the file, section, key and value
        if len(items) == 1:
            text = f"{source}: {items[0]}"
        else:
            text = "\n".join([f"{len(items)} problems in {source}:"] + [f"  {s}" for s in items])
        super().__init__(text)


class InputWarning(UserWarning):
    """An input that runs but is doubtful (e.g. a wave shorter than the hull's BEM panels
    resolve): shown as one line ``warning: ...`` on stderr (`salacia.config`'s warning format)."""


def snake_to_camel(name: str) -> str:
    """snake_case field name → camelCase config key (``wave_height`` → ``waveHeight``)."""
    head, *rest = name.split("_")
    return head + "".join(part[:1].upper() + part[1:] for part in rest)


def camel_to_snake(camel: str) -> str:
    """camelCase key → snake_case field name."""
    return re.sub(r"([A-Z])", lambda m: "_" + m.group(1).lower(), camel)


def pick_key(section: str, candidates, default: str, overridden) -> str:
    """The key of ``candidates`` an override set, else ``default``: a relation between keys
    is refused under the key the user changed."""
    return next((key for key in candidates if (section, key) in overridden), default)


def round_down(x: float) -> str:
    """``x`` to 4 significant digits, rounded down (an upper bound stated as allowed)."""
    if not (math.isfinite(x) and x > 0.0):
        return f"{x:g}"
    scale = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.floor(x / scale * (1 + 1e-12)) * scale:.6g}"


def round_up(x: float) -> str:
    """``x`` to 4 significant digits, rounded up (a lower bound stated as allowed)."""
    if not (math.isfinite(x) and x > 0.0):
        return f"{x:g}"
    scale = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.ceil(x / scale * (1 - 1e-12)) * scale:.6g}"


def format_value(value) -> str:
    """A value as config.ini writes it (booleans true/false, lists and windows comma-separated)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        if value and isinstance(value[0], tuple):
            return ", ".join(f"{format_value(a)}-{format_value(b)}" for a, b in value)
        return ", ".join(format_value(v) for v in value)
    return str(value)
