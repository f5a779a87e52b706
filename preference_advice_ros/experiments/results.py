"""Result files: atomic writes, per-trial files (resume), runs.csv, relevance.csv, manifest.

Every file is written to a temporary file in the same folder, fsynced, then moved over the
target with `os.replace`, so a crash or Ctrl-C leaves either the old file or the new one,
never half of one. A trial's file is written once, when the trial is complete; a rerun keeps
every trial file whose fingerprint matches and recomputes only the missing ones.

Trial files and experts' meta.json carry the SHA-256 of their own content (`sha256`, over the
canonical JSON of everything else), so a corrupt or hand-edited file is recomputed, never
trusted.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from preference_advice_ros.atomic import (
    atomic_write_bytes as atomic_write_bytes,  # re-exported: figures and the study write by it
)
from preference_advice_ros.experiments.loop import RunRecord

RUNS_COLUMNS = ('condition', 'trial', 'run', 'iterations', 'effort', 'avg_reward',
                'advice_requested', 'advice_accepted')
RELEVANCE_COLUMNS = ('condition', 'trial', 'run', 'advisee', 'adviser', 'relevance')
#: runs.csv of experiments 6 and 7: the communication used, per run, summed over the robots.
COMMUNICATION_COLUMNS = (*RUNS_COLUMNS, 'advice_polls', 'advice_given')
TRIAL_FORMAT = 1
CHECKSUM = 'sha256'


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 `text` to `path` atomically."""
    atomic_write_bytes(path, text.encode('utf-8'))


def atomic_write_json(path: str | Path, data: Any) -> None:
    """Write `data` as indented JSON to `path` atomically."""
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True) + '\n')


def read_json(path: str | Path) -> Any | None:
    """Read a JSON file; None when it is missing or does not parse."""
    try:
        with open(path, encoding='utf-8') as handle:
            return json.load(handle)
    except (OSError, ValueError):
        return None


def content_digest(data: dict[str, Any]) -> str:
    """SHA-256 of `data` without its checksum field, as canonical JSON."""
    body = {k: v for k, v in data.items() if k != CHECKSUM}
    text = json.dumps(body, sort_keys=True, separators=(',', ':'), allow_nan=True)
    return hashlib.sha256(text.encode('utf-8')).hexdigest()


def write_checked_json(path: str | Path, data: dict[str, Any]) -> None:
    """Write `data` with its checksum (`sha256`) as JSON, atomically."""
    atomic_write_json(path, {**data, CHECKSUM: content_digest(data)})


@dataclass(frozen=True)
class Kept:
    """What a result file on disk is worth.

    Attributes:
        state: 'ok', 'missing', 'corrupt' (unreadable, truncated, checksum) or 'other'
            (intact, but made with other arguments).
        data: The content when it can be read.
        reason: Why it is not 'ok' (one line).
        fingerprint: The file's fingerprint when it is 'other'.
    """

    state: str
    data: dict[str, Any] | None = None
    reason: str = ''
    fingerprint: dict[str, Any] | None = None


def read_checked(path: str | Path) -> Kept:
    """Read a file written by `write_checked_json`, checking its checksum."""
    try:
        with open(path, encoding='utf-8') as handle:
            data = json.load(handle)
    except FileNotFoundError:
        return Kept('missing')
    except (OSError, ValueError) as error:
        return Kept('corrupt', None, f'does not parse ({type(error).__name__})')
    if not isinstance(data, dict):
        return Kept('corrupt', None, 'is not a JSON object')
    if CHECKSUM not in data:
        return Kept('corrupt', None, 'has no checksum (written by an older version)')
    if data[CHECKSUM] != content_digest(data):
        return Kept('corrupt', None, 'checksum mismatch (corrupt or edited)')
    return Kept('ok', data)


def format_value(value: object) -> str:
    """A CSV cell: floats with repr (exact round trip), None as the empty cell."""
    if value is None:
        return ''
    if isinstance(value, float):
        return repr(value)
    return str(value)


def csv_text(columns: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """Render rows as CSV text with a header line."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_value(v) for v in row])
    return buffer.getvalue()


def trial_path(out: Path, exp: int, condition: str, trial: int) -> Path:
    """Where a computed condition's trial is kept: DIR/exp<N>/trials/<condition>/."""
    return out / f'exp{exp}' / 'trials' / condition / f'trial_{trial:03d}.json'


def trial_data(fingerprint: dict[str, Any], records: Sequence[RunRecord], seconds: float,
               backend: str, cpu_seconds: float | None = None) -> dict[str, Any]:
    """The content of one complete trial's file (with its wall and CPU time, for benchmarks)."""
    return {
        'format': TRIAL_FORMAT,
        'fingerprint': fingerprint,
        'backend': backend,
        'seconds': seconds,
        'cpu_seconds': cpu_seconds,
        'robot_steps': sum(r.robot_steps for r in records),
        'runs': [[r.iterations, r.effort, r.avg_reward, r.advice_requested, r.advice_accepted,
                  r.robot_steps] for r in records],
        'relevance': [[run, advisee, adviser, omega]
                      for run, r in enumerate(records) for advisee, adviser, omega in r.relevance],
        'communication': [[r.advice_polls, r.advice_given] for r in records],
    }


def write_trial(path: Path, fingerprint: dict[str, Any], records: Sequence[RunRecord],
                seconds: float, backend: str, cpu_seconds: float | None = None) -> None:
    """Write one complete trial atomically, with its checksum."""
    write_checked_json(path, trial_data(fingerprint, records, seconds, backend, cpu_seconds))


def check_trial(path: Path, fingerprint: dict[str, Any]) -> Kept:
    """What the trial file at `path` is worth to a job with `fingerprint`."""
    kept = read_checked(path)
    if kept.state != 'ok':
        return kept
    data = kept.data or {}
    if data.get('format') != TRIAL_FORMAT:
        return Kept('corrupt', None, f'format {data.get("format")!r}, expected {TRIAL_FORMAT}')
    if data.get('fingerprint') != fingerprint:
        return Kept('other', data, 'made with other arguments', data.get('fingerprint'))
    runs = data.get('runs')
    if not isinstance(runs, list) or len(runs) != fingerprint.get('runs'):
        return Kept('corrupt', None, 'incomplete (runs missing)')
    cap = fingerprint.get('max_iterations')
    try:
        if cap is not None and any(not 0 <= run[0] <= cap for run in runs):
            return Kept('corrupt', None, f'an iteration count outside 0..{cap}')
    except (TypeError, IndexError):
        return Kept('corrupt', None, 'malformed runs')
    return kept


def read_trial(path: Path, fingerprint: dict[str, Any]) -> dict[str, Any] | None:
    """Return a kept trial if it exists, is intact, complete and matches `fingerprint`.

    Anything else is None: a file that does not parse, fails its checksum or belongs to
    other arguments is never trusted (the suite says which, `check_trial`).
    """
    kept = check_trial(path, fingerprint)
    return kept.data if kept.state == 'ok' else None


def records_from_trial(data: dict[str, Any]) -> list[RunRecord]:
    """Rebuild the run records of a kept trial."""
    relevance: list[list[tuple[str, str, float]]] = [[] for _ in data['runs']]
    for run, advisee, adviser, omega in data['relevance']:
        relevance[run].append((advisee, adviser, omega))
    communication = data.get('communication') or [[None, None]] * len(data['runs'])
    return [RunRecord(it, effort, reward, req, acc, tuple(rel), steps, polls, given)
            for (it, effort, reward, req, acc, steps), rel, (polls, given) in zip(
                data['runs'], relevance, communication, strict=True)]


def runs_rows(condition: str, trial: int,
              records: Sequence[RunRecord]) -> list[tuple[object, ...]]:
    """runs.csv rows of one trial (runs numbered from 1, as in the paper)."""
    return [(condition, trial, run + 1, r.iterations, r.effort, r.avg_reward,
             r.advice_requested, r.advice_accepted) for run, r in enumerate(records)]


def communication_rows(condition: str, trial: int,
                       records: Sequence[RunRecord]) -> list[tuple[object, ...]]:
    """runs.csv rows of one trial with the communication columns (experiments 6 and 7)."""
    return [(*row, r.advice_polls, r.advice_given)
            for row, r in zip(runs_rows(condition, trial, records), records, strict=True)]


def relevance_rows(condition: str, trial: int,
                   records: Sequence[RunRecord]) -> list[tuple[object, ...]]:
    """relevance.csv rows of one trial."""
    return [(condition, trial, run + 1, advisee, adviser, omega)
            for run, r in enumerate(records) for advisee, adviser, omega in r.relevance]
