"""Send a workflow job's stderr (progress bars, warnings, errors) to its Snakemake log and the terminal."""

from __future__ import annotations

import sys
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO


class _Tee:
    def __init__(self, *streams: TextIO) -> None:
        self.streams = streams

    def write(self, text: str) -> int:
        for stream in self.streams:
            stream.write(text)
            stream.flush()
        return len(text)

    def flush(self) -> None:
        for stream in self.streams:
            stream.flush()

    def isatty(self) -> bool:
        return False


@contextmanager
def log_to(path: str | Path) -> Iterator[None]:
    """Copy stderr to ``path`` for the duration.

    A bad-input error (ValueError or OSError, which reslgan.data.download.DownloadError is) ends the job with one
    ``error: ...`` line on the terminal and its traceback in the log only; any other exception propagates as is.
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as fh:
        previous = sys.stderr
        sys.stderr = _Tee(previous, fh)  # type: ignore[assignment]
        try:
            yield
        except (ValueError, OSError) as exc:
            traceback.print_exc(file=fh)
            sys.stderr = previous
            message = " ".join(str(exc).split())
            print(f"error: {message}", file=previous)
            fh.write(f"error: {message}\n")
            raise SystemExit(1) from None
        except BaseException:
            traceback.print_exc(file=fh)
            raise
        finally:
            sys.stderr = previous
