"""Results written completely or not at all.

A file goes to a temporary name in the same folder and is renamed into place when complete (``atomic_write``). A
run's folder of results goes to ``OUT.partial`` and replaces ``OUT`` only when all of it is written
(``ResultFolder``): a run killed at any point leaves the previous complete result in ``OUT``, or none, and the next
run into ``OUT`` says what it found and cleaned up."""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "write_json", "write_text", "save_figure", "ResultFolder", "recover"]


def atomic_write(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fchmod(f.fileno(), 0o666 & ~_umask())  # mkstemp makes it private; a result is an ordinary file
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _clean(value: Any) -> Any:
    """JSON has no NaN or infinity: write them as null rather than as invalid JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "tolist"):
        return _clean(value.tolist())
    return value


def write_json(path: str | Path, data: Any) -> Path:
    return atomic_write(path, (json.dumps(_clean(data), indent=2, allow_nan=False) + "\n").encode())


def write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, text.encode())


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    return atomic_write(path, buf.getvalue())


def recover(out: str | Path) -> list[str]:
    """Clean up after a run into *out* that was killed: what was found and done, in words ([] if nothing)."""
    out = Path(out)
    partial, previous = out.with_name(out.name + ".partial"), out.with_name(out.name + ".previous")
    notes = []
    if partial.exists():
        shutil.rmtree(partial, ignore_errors=True)
        kept = "the previous complete result is kept" if out.exists() or previous.exists() else "there is none"
        notes.append(f"the last run into {out} was interrupted before it finished; its partial results "
                     f"({partial.name}) were removed and {kept}")
    if previous.exists():
        if out.exists():
            shutil.rmtree(previous, ignore_errors=True)
        else:  # killed between the two renames of a commit: the previous result is the complete one
            os.replace(previous, out)
            notes.append(f"the last run into {out} was interrupted while replacing its result; the previous "
                         "complete result was restored")
    return notes


class ResultFolder:
    """``with ResultFolder(out) as folder:`` write into *folder*; ``commit()`` puts it in place of *out* (done on a
    clean exit; on an exception the partial folder is removed and *out* keeps its previous result, unless it was
    committed first: a complete report of a failed run)."""

    def __init__(self, out: str | Path, quiet: bool = False):
        self.out = Path(out)
        self.partial = self.out.with_name(self.out.name + ".partial")
        self.previous = self.out.with_name(self.out.name + ".previous")
        self.quiet, self.committed = quiet, False

    def __enter__(self) -> Path:
        for note in recover(self.out):
            if not self.quiet:
                print(f"railcosim: {note}", file=sys.stderr)
        self.partial.mkdir(parents=True)
        return self.partial

    def commit(self) -> Path:
        if not self.committed:
            if self.out.exists():
                os.replace(self.out, self.previous)
            os.replace(self.partial, self.out)
            shutil.rmtree(self.previous, ignore_errors=True)
            self.committed = True
        return self.out

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        elif not self.committed:
            shutil.rmtree(self.partial, ignore_errors=True)
