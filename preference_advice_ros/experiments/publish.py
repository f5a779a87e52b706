"""`preference-advice publish`: a finished suite into docs/, and the README's claims table.

    preference-advice publish --from results/paper --to docs/results/paper
    preference-advice publish --from results/study --to docs/results/study
    preference-advice publish --readme            # README claims table from docs/results/*/

The first copies what anyone needs to check a report against its data (report.md,
manifest.json, claims.csv, every exp<N>/runs.csv, relevance.csv and figure) and nothing else
(trial files and expert checkpoints stay behind). A finished divergence study (`preference-advice
study divergences`) is published the same way: its report.md, manifest.json, divergences.csv
and divergences.png. The copy is made next to the destination
and swapped in, so an interrupted publish leaves the old folder or the new one.

The second reads every docs/results/<folder>/claims.csv and rewrites the README between
`<!-- claims:begin -->` and `<!-- claims:end -->` with the verdicts side by side, one column
per profile.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from preference_advice_ros.atomic import atomic_write_bytes
from preference_advice_ros.bench import replace_section

ROOT = Path(__file__).resolve().parents[2]
BEGIN = '<!-- claims:begin -->'
END = '<!-- claims:end -->'
TOP_FILES = ('report.md', 'manifest.json', 'claims.csv')
STUDY_FILES = ('report.md', 'manifest.json', 'divergences.csv', 'divergences.png')
DATA_FILES = ('runs.csv', 'relevance.csv')


class PublishError(ValueError):
    """The source is not a finished suite, or the destination cannot take it (exit 2)."""


def files_to_publish(source: Path) -> list[Path]:
    """The files of a finished suite in `source` that publishing copies, relative to it.

    Raises:
        PublishError: If a file the report needs is missing.
    """
    if (source / 'divergences.csv').is_file() and not (source / 'claims.csv').exists():
        missing = [name for name in STUDY_FILES if not (source / name).is_file()]
        if missing:
            raise PublishError(f'{source} is not a finished study: no {", ".join(missing)} '
                               '(run `preference-advice study divergences --out` there to '
                               'the end)')
        return [Path(name) for name in STUDY_FILES]
    missing = [name for name in TOP_FILES if not (source / name).is_file()]
    if missing:
        raise PublishError(f'{source} is not a finished suite: no {", ".join(missing)} '
                           '(run `preference-advice experiments --out` there to the end)')
    try:
        manifest = json.loads((source / 'manifest.json').read_text(encoding='utf-8'))
        experiments = [int(e) for e in manifest['experiments']]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise PublishError(f'{source}/manifest.json cannot be read ({error})') from None
    files = [Path(name) for name in TOP_FILES]
    for number in experiments:
        folder = Path(f'exp{number}')
        for name in DATA_FILES:
            if not (source / folder / name).is_file():
                raise PublishError(f'{source / folder / name} is missing: the suite did not '
                                   'finish writing its outputs')
            files.append(folder / name)
        files += sorted(p.relative_to(source) for p in (source / folder).glob('*.png'))
    return files


def publish(source: Path, destination: Path) -> list[Path]:
    """Copy a finished suite's report, figures and data from `source` to `destination`.

    Returns:
        The files written, relative to `destination`.

    Raises:
        PublishError: If `source` is not a finished suite or `destination` is inside it.
    """
    source, destination = source.resolve(), destination.resolve()
    if destination == source or source in destination.parents:
        raise PublishError(f'--to {destination} is inside --from {source}')
    files = files_to_publish(source)
    destination.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f'.{destination.name}.', dir=destination.parent))
    try:
        for rel in files:
            (staging / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source / rel, staging / rel)
        old = None
        if destination.exists():
            old = destination.with_name(f'.{destination.name}.old')
            shutil.rmtree(old, ignore_errors=True)
            os.replace(destination, old)
        os.replace(staging, destination)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return files


def read_claims(folder: Path) -> tuple[str, list[dict[str, str]]]:
    """A published folder's profile (from its manifest) and claims.csv rows."""
    manifest = json.loads((folder / 'manifest.json').read_text(encoding='utf-8'))
    profile = str(manifest.get('configuration', {}).get('profile', folder.name))
    with open(folder / 'claims.csv', encoding='utf-8', newline='') as handle:
        return profile, list(csv.DictReader(handle))


def claim_part(part: str) -> tuple[int, int, str]:
    """Sort key of one dot-separated part of a claim id: numbers in order, then words.

    Experiment 7's ids mix both at one depth (`7.single.1`, `7.single.none`).
    """
    return (0, int(part), '') if part.isdigit() else (1, 0, part)


def claims_table(folders: Sequence[Path], readme_dir: Path) -> str:
    """Markdown: every claim's verdict under each folder's profile, side by side."""
    columns = [(folder, *read_claims(folder)) for folder in folders]
    order: list[tuple[int, str]] = []
    figures: dict[tuple[int, str], str] = {}
    # Some statements are written from the data (experiment 7 names the best baseline at
    # each budget), so one claim id can test different statements under two profiles.
    statements: dict[tuple[int, str], dict[str, str]] = {}
    verdicts: dict[tuple[Path, int, str], str] = {}
    for folder, profile, rows in columns:
        for row in rows:
            key = (int(row['experiment']), row['claim'])
            if key not in figures:
                order.append(key)
                figures[key] = row['figure']
                statements[key] = {}
            statements[key][profile] = row['statement']
            verdicts[(folder, *key)] = row['verdict']
    order.sort(key=lambda k: (k[0], [claim_part(p) for p in k[1].split('.')]))
    lines = []
    for folder, profile, rows in columns:
        held = sum(r['holds'] == '1' for r in rows)
        link = os.path.relpath(folder / 'report.md', readme_dir)
        lines.append(f'- `{profile}` profile: **{held} of {len(rows)} claims hold** '
                     f'([report]({link}), data beside it).')
    lines += ['', '| claim | figure | claim tested | '
              + ' | '.join(f'`{p}`' for _, p, _ in columns) + ' |',
              '|---|---|---|' + '---|' * len(columns)]
    for key in order:
        by_profile = statements[key]
        if len(set(by_profile.values())) == 1:
            statement = next(iter(by_profile.values()))
        else:
            statement = '<br>'.join(f'`{p}`: {s}' for p, s in by_profile.items())
        cells = [verdicts.get((folder, *key), 'not run') for folder, _, _ in columns]
        cells = [f'**{c}**' if c == 'holds' else c for c in cells]
        statement = statement.replace('|', '\\|')
        lines.append(f'| {key[1]} | {figures[key]} | {statement} | ' + ' | '.join(cells)
                     + ' |')
    return '\n'.join(lines)


def published_folders(results: Path) -> list[Path]:
    """The published suites under `results` (folders with claims.csv), `paper` first."""
    found = sorted(p.parent for p in results.glob('*/claims.csv'))
    return sorted(found, key=lambda p: (p.name != 'paper', p.name))


def main(argv: Sequence[str] | None = None) -> int:
    """Publish a suite, or rewrite the README's claims table; exit 2 on bad input."""
    parser = argparse.ArgumentParser(prog='preference-advice publish',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--from', dest='source', type=Path, help='a finished suite folder')
    parser.add_argument('--to', dest='destination', type=Path,
                        help='where to publish it (for example docs/results/paper)')
    parser.add_argument('--readme', action='store_true',
                        help="rewrite the README's side-by-side claims table")
    parser.add_argument('--results', type=Path, default=ROOT / 'docs' / 'results',
                        help='published suites, one folder each (default docs/results)')
    parser.add_argument('--readme-file', type=Path, default=ROOT / 'README.md',
                        help='the README to rewrite')
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if (args.source is None) != (args.destination is None):
        parser.error('--from and --to go together')
    if args.source is None and not args.readme:
        parser.error('nothing to do: give --from DIR --to DIR, --readme, or both')
    try:
        if args.source is not None:
            written = publish(args.source, args.destination)
            print(f'published {len(written)} files from {args.source} to {args.destination}')
        if args.readme:
            folders = published_folders(args.results)
            if not folders:
                raise PublishError(f'no published suite (*/claims.csv) under {args.results}')
            text = args.readme_file.read_text(encoding='utf-8')
            body = claims_table(folders, args.readme_file.resolve().parent)
            atomic_write_bytes(args.readme_file,
                               replace_section(text, body, BEGIN, END).encode('utf-8'))
            print(f'wrote the claims table of {args.readme_file} from '
                  f'{", ".join(str(f) for f in folders)}')
    except (PublishError, ValueError, OSError) as error:
        print(f'preference-advice publish: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
