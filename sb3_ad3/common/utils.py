"""Small pieces every part of the package uses: importing a class from its path, and writing a file whole.

Files are written through a temporary file beside them (``<name>.tmp``), flushed to disk and renamed over the
target (``os.replace``): a process killed while writing leaves the old file, never half a new one.
"""

from __future__ import annotations

import contextlib
import csv
import importlib
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_open", "load_class", "write_atomically", "write_csv_atomically"]


def load_class(path: str) -> Any:
    """The object a class path names: ``"package.module:Name"`` (``Name`` may be dotted, ``Outer.Inner``) or
    ``"package.module.Name"``. A path with neither a colon nor a dot is refused with a ``ValueError``."""
    if ":" in path:
        module, _, name = path.partition(":")
    else:
        module, _, name = path.rpartition(".")
    if not module or not name:
        raise ValueError(f"{path!r} is not a class path such as 'sb3_ad3.NoiseDecayCallback' or 'sb3_ad3:AD3'")
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open(path, mode)`` for writing, through ``<path>.tmp`` renamed over ``path`` when the block ends
    without an error (the temporary file is removed after one)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, mode, **kwargs) as file:
            yield file
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomically(path: str | Path, data: bytes) -> None:
    """``data`` into ``path``: the file is whole or as it was."""
    with atomic_open(path, "wb") as file:
        file.write(data)


def write_csv_atomically(path: str | Path, rows: Iterable[Mapping[str, Any]], fieldnames: Sequence[str]) -> None:
    """A CSV with a header of ``fieldnames`` and one line per row (a mapping), written whole."""
    with atomic_open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(fieldnames))
        writer.writeheader()
        writer.writerows(rows)
