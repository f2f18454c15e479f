"""Writing files so that a crash never leaves a half-written one behind."""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

import numpy as np


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with _atomic_file(path) as handle:
        handle.write(data)


def atomic_write_npz(
    path: str | Path, arrays: dict[str, np.ndarray], compress: bool = True
) -> None:
    """``arrays`` as an ``.npz`` archive (``np.load`` reads it), streamed to the file. Compressed
    at zlib's fastest level: numpy's ``savez_compressed`` takes the default level, 3.5x slower
    for files only 1.4x smaller (measured on 3000 frames of rows: 1.47 s, 5.0 MB against
    0.41 s, 7.2 MB)."""
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    level = 1 if compress else None
    with (
        _atomic_file(path) as handle,
        zipfile.ZipFile(handle, "w", method, compresslevel=level) as z,
    ):
        for name, array in arrays.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)


@contextmanager
def _atomic_file(path: str | Path) -> Iterator[BinaryIO]:
    """A handle on a temporary file beside ``path`` that replaces it once written in full."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
