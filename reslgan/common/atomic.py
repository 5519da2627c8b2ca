"""Atomic file output: write under a temporary name in the same folder, then rename.

Every stage writes through this so a crash or a bad input never leaves a half-written file under
the final name (a reader, or Snakemake, would take it for complete).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_output(path: str | os.PathLike, *, fsync: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path``, on error delete it.

    The temporary name keeps the suffix (writers such as matplotlib's pick the format from it).
    ``fsync`` flushes the file to disk before the rename, for files that must survive a crash. A system OSError
    that names no file or the temporary one (a full disk) is raised again naming ``path``; other errors pass.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        yield tmp
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        if exc.errno is not None and exc.filename in (None, str(tmp)):  # the system's (a full disk): name the file
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_output(path) as tmp:
        tmp.write_text(text)


def write_tsv(path: str | os.PathLike, rows: Iterable[dict], fields: tuple[str, ...]) -> None:
    """Write rows as a tab-separated table with exactly ``fields`` as columns, atomically."""
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, delimiter="\t", lineterminator="\n", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
