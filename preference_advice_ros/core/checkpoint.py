"""Checkpoint files: numpy arrays plus a JSON header, checksummed, written atomically.

Layout: the magic `PADVCKPT`, the header length (uint64, little endian), the UTF-8 JSON
header (kind, metadata, and name / dtype / shape of every array), the raw C-order bytes of the
arrays, and finally the SHA-256 of everything before it. A file is written to a temporary
file in the same folder, fsynced and moved over the target with `os.replace`, so a crash
mid-save leaves the previous file intact; reading checks the checksum before trusting a byte.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from preference_advice_ros.atomic import atomic_writer

MAGIC = b'PADVCKPT'
VERSION = 1
_DIGEST = 32


class CheckpointError(ValueError):
    """A checkpoint file is missing, corrupt, or does not match what reads it."""


def write_checkpoint(path: str | os.PathLike[str], kind: str, meta: Mapping[str, Any],
                     arrays: Mapping[str, np.ndarray]) -> None:
    """Write `arrays` and `meta` to `path` atomically.

    Args:
        path: The target file; its folder is created if missing.
        kind: What the file holds, checked on reading (for example 'tabular_learner').
        meta: JSON-serialisable metadata.
        arrays: Named numpy arrays (any shape, numeric dtype).
    """
    target = Path(path)
    specs = []
    for name, array in arrays.items():
        specs.append({'name': name, 'dtype': np.dtype(array.dtype).str,
                      'shape': list(array.shape)})
    header = json.dumps({'version': VERSION, 'kind': kind, 'meta': meta, 'arrays': specs},
                        sort_keys=True).encode('utf-8')
    digest = hashlib.sha256()
    with atomic_writer(target) as handle:
        for chunk in (MAGIC, struct.pack('<Q', len(header)), header):
            handle.write(chunk)
            digest.update(chunk)
        for array in arrays.values():
            # numpy's stubs give ndarray the buffer protocol only for Python >= 3.12.
            data = memoryview(np.ascontiguousarray(array)).cast('B')  # type: ignore[arg-type]
            handle.write(data)
            digest.update(data)
        handle.write(digest.digest())


def read_checkpoint(path: str | os.PathLike[str],
                    kind: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and verify a checkpoint written by `write_checkpoint`.

    Returns:
        (meta, arrays): the metadata and fresh arrays (not views of the file).

    Raises:
        CheckpointError: If the file is missing, truncated, corrupt (checksum), of another
            kind or version, or its header is malformed; the message names the file.
    """
    target = Path(path)
    body = _verified_body(target)
    (header_len,) = struct.unpack_from('<Q', body, len(MAGIC))
    start = len(MAGIC) + 8
    try:
        header = json.loads(body[start:start + header_len].decode('utf-8'))
        version, file_kind = header['version'], header['kind']
        meta, specs = header['meta'], header['arrays']
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as error:
        raise CheckpointError(f'{target}: malformed header ({error})') from None
    if version != VERSION:
        raise CheckpointError(f'{target}: checkpoint version {version}, expected {VERSION}')
    if file_kind != kind:
        raise CheckpointError(f'{target}: holds a {file_kind!r}, expected a {kind!r}')
    arrays: dict[str, np.ndarray] = {}
    offset = start + header_len
    for spec in specs:
        try:
            dtype = np.dtype(spec['dtype'])
            shape = tuple(int(x) for x in spec['shape'])
        except (KeyError, TypeError, ValueError) as error:
            raise CheckpointError(f'{target}: malformed array entry ({error})') from None
        nbytes = dtype.itemsize * int(np.prod(shape, dtype=np.int64))
        if offset + nbytes > len(body):
            raise CheckpointError(f'{target}: array {spec["name"]!r} is truncated')
        arrays[spec['name']] = np.frombuffer(
            body, dtype=dtype, count=nbytes // dtype.itemsize, offset=offset
        ).reshape(shape).copy()
        offset += nbytes
    if offset != len(body):
        raise CheckpointError(f'{target}: {len(body) - offset} unexpected trailing bytes')
    return meta, arrays


def verify_checkpoint(path: str | os.PathLike[str]) -> None:
    """Check that `path` is a whole checkpoint file (magic, checksum), whatever it holds.

    Raises:
        CheckpointError: If it is missing, unreadable, truncated or corrupt.
    """
    _verified_body(Path(path))


def _verified_body(target: Path) -> bytes:
    """The file's bytes before its checksum, once magic and checksum are checked."""
    try:
        blob = target.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f'{target}: no such checkpoint file') from None
    except OSError as error:
        raise CheckpointError(f'{target}: cannot read checkpoint ({error})') from None
    if len(blob) < len(MAGIC) + 8 + _DIGEST or not blob.startswith(MAGIC):
        raise CheckpointError(f'{target}: not a checkpoint file (bad magic or truncated)')
    body, stored = blob[:-_DIGEST], blob[-_DIGEST:]
    if hashlib.sha256(body).digest() != stored:
        raise CheckpointError(f'{target}: checksum mismatch (file is corrupt or truncated)')
    return body


def expect_array(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], name: str,
                 dtype: np.dtype[Any] | type, shape: tuple[int, ...]) -> np.ndarray:
    """Return `arrays[name]` after checking its dtype and shape against what is expected.

    Raises:
        CheckpointError: Naming the file, the array and the mismatch.
    """
    if name not in arrays:
        raise CheckpointError(f'{path}: no array {name!r} (has {sorted(arrays)})')
    array = arrays[name]
    if array.dtype != np.dtype(dtype):
        raise CheckpointError(
            f'{path}: array {name!r} has dtype {array.dtype}, expected {np.dtype(dtype)}')
    if array.shape != tuple(shape):
        raise CheckpointError(
            f'{path}: array {name!r} has shape {array.shape}, expected {tuple(shape)}')
    return array


class CheckpointStore:
    """One learner's numbered checkpoints in one folder: its state after n completed runs.

    A robot node keeps `<dir>/<trial>/robot_<i>.after_<n>.ckpt` (the last `keep`, so it can
    roll back to the end of the last run the whole team completed) and clears them when the
    trial is over; an expert's training keeps `<dir>/runs_<n>.ckpt` snapshots (all of them).
    Anything with `save(path)` and `load(path)` (a `RobotAgent`) is stored; its `save` writes
    atomically.
    """

    def __init__(self, folder: str | os.PathLike[str], prefix: str, digits: int = 6,
                 keep: int | None = None) -> None:
        """Name the files `<folder>/<prefix><n, zero-padded to digits>.ckpt`.

        Args:
            folder: Where the files are (created on the first save).
            prefix: The part of a file name before the run count.
            digits: Zero padding of the run count (file names then sort by count).
            keep: Keep only the newest `keep` files after a save; None keeps all.

        Raises:
            ValueError: If keep is below 1.
        """
        if keep is not None and keep < 1:
            raise ValueError(f'keep must be >= 1 or None, got {keep}')
        self.folder = Path(folder)
        self.prefix = prefix
        self.digits = digits
        self.keep = keep

    def path(self, completed: int) -> Path:
        """The file of the state after `completed` runs."""
        return self.folder / f'{self.prefix}{completed:0{self.digits}d}.ckpt'

    def files(self) -> list[Path]:
        """This learner's checkpoint files, oldest first."""
        return sorted(self.folder.glob(f'{self.prefix}{"[0-9]" * self.digits}.ckpt'))

    def count(self, path: Path) -> int:
        """The run count in the name of one of `files()`."""
        start = len(self.prefix)
        return int(path.name[start:start + self.digits])

    def save(self, learner: Any, completed: int) -> Path:
        """Write the state after `completed` runs, keeping at most `keep` files.

        The files a save makes stale go before it writes, so the folder never holds more
        than `keep` files plus the one being written: those of later counts (a rollback's
        old future) and all but the newest `keep - 1` of the earlier ones.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        target = self.path(completed)
        if self.keep is not None:
            earlier = [p for p in self.files() if self.count(p) < completed]
            later = [p for p in self.files() if self.count(p) > completed]
            for old in [*earlier[:max(0, len(earlier) - (self.keep - 1))], *later]:
                old.unlink(missing_ok=True)
        learner.save(target)
        return target

    def restore(self, learner: Any, completed: int) -> bool:
        """Load the state after `completed` runs into `learner`; False if there is none to load.

        After 0 runs a missing file is no error: a fresh learner is that state.

        Raises:
            CheckpointError: If the file is missing (after 1 run or more) or does not match.
        """
        target = self.path(completed)
        if completed == 0 and not target.exists():
            return False
        learner.load(target)
        return True

    def clear(self) -> None:
        """Remove every checkpoint of this learner here, then the folder if that empties it.

        Also the temporary files of saves killed mid-write (`atomic_writer` names them
        `.<file>.<random>.tmp`), which nothing else would ever remove.
        """
        pattern = f'.{self.prefix}{"[0-9]" * self.digits}.ckpt.*.tmp'
        for old in [*self.files(), *self.folder.glob(pattern)]:
            old.unlink(missing_ok=True)
        try:
            self.folder.rmdir()
        except OSError:  # missing, or other learners' files are still there
            pass
