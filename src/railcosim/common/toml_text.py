"""Where a key stands in a TOML text: for messages that name the file and the line."""

from __future__ import annotations

import re

__all__ = ["line_of"]


def line_of(text: str, parts: list[str]) -> int | None:
    """The line that sets the key *parts* (its tables, then the key itself, which may hold dots when quoted in the
    file: ``["air_spring", "calibration.M"]``): the last part within its table, or a table header naming it."""
    table, key = parts[:-1], parts[-1]
    current: list[str] = []
    found = None
    key_re = re.compile(r'^\s*("?)' + re.escape(key) + r'\1\s*=')
    for n, line in enumerate(text.splitlines(), start=1):
        header = re.match(r"^\s*\[+\s*([^\]]+?)\s*\]+", line)
        if header:
            current = [p.strip().strip('"') for p in header.group(1).split(".")]
            if current == parts:
                found = found or n
            continue
        if current == table and key_re.match(line):
            return n
        if not table and not current and key_re.match(line):
            return n
    return found
