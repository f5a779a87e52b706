"""`preference-advice publish`: a finished suite into docs/, and the README's claims table.

    preference-advice publish --from results/paper --to docs/results/paper
    preference-advice publish --from results/study --to docs/results/study
    preference-advice publish --readme            # README claims table from docs/results/*/
    preference-advice publish --rerender docs/results/paper   # claims, metrics, report again

The first copies what anyone needs to check a report against its data (report.md,
manifest.json, claims.csv, every exp<N>/runs.csv, relevance.csv, metrics.csv and figure) and
nothing else (trial files and expert checkpoints stay behind). A finished divergence study
(`preference-advice study divergences`) is published the same way: its report.md,
manifest.json, divergences.csv and divergences.png. The copy is made next to the destination
and swapped in, so an interrupted publish leaves the old folder or the new one.

The second reads every docs/results/<folder>/claims.csv and rewrites the README between
`<!-- claims:begin -->` and `<!-- claims:end -->` with the verdicts side by side, one column
per profile.

The third writes a published suite's claims.csv, report.md, figures and exp<N>/metrics.csv
again from its manifest.json, runs.csv and relevance.csv alone (no trial files, nothing run;
the data files are only read): how new statistics reach results already published.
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
        if (source / folder / 'metrics.csv').is_file():  # transfer metrics, where written
            files.append(folder / 'metrics.csv')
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


def _cell(row: dict[str, str]) -> str:
    """A README cell: the verdict (Holm's beside it when it differs), the effect, interval."""
    verdict = row.get('verdict', 'not run')
    if 'verdict_holm' not in row:  # a claims.csv from before the three-way verdicts
        return f'**{verdict}**' if verdict == 'holds' else verdict
    text = f'**{verdict}**' if verdict == 'supported' else verdict
    if row['verdict_holm'] and row['verdict_holm'] != verdict:
        text += f' (Holm: {row["verdict_holm"]})'
    if row.get('effect', '') != '':
        effect, low, high = (float(row[k]) if row[k] != '' else float('nan')
                             for k in ('effect', 'ci_low', 'ci_high'))
        if row.get('effect_unit') == 'share':
            text += f'<br>{effect:.0%} [{low:.0%}, {high:.0%}]'
        else:
            text += f'<br>{effect * 100:+.1f} % [{low * 100:+.1f}, {high * 100:+.1f}]'
    return text


def headline(profile: str, rows: list[dict[str, str]], link: str) -> str:
    """One profile's counts: distinct tests by verdict, raw and with Holm's adjustment."""
    if not rows or 'verdict_holm' not in rows[0]:
        held = sum(r.get('holds') == '1' for r in rows)
        return (f'- `{profile}` profile: **{held} of {len(rows)} claims hold** '
                f'([report]({link}), data beside it).')
    seen: dict[str, dict[str, str]] = {}
    for row in rows:  # a test and its aliases count once
        names = frozenset([row['claim'], *row['aliases'].split()])
        seen.setdefault(min(names), row)
    def count(column: str, what: str) -> int:
        return sum(r[column] == what for r in seen.values())
    return (f'- `{profile}` profile: {len(rows)} claims, {len(seen)} distinct tests: '
            f'**{count("verdict", "supported")} supported, '
            f'{count("verdict", "contradicted")} contradicted, '
            f'{count("verdict", "inconclusive")} inconclusive**; with Holm '
            f'{count("verdict_holm", "supported")} / {count("verdict_holm", "contradicted")} / '
            f'{count("verdict_holm", "inconclusive")} ([report]({link}), data beside it).')


def claims_table(folders: Sequence[Path], readme_dir: Path) -> str:
    """Markdown: every claim's verdict, effect and interval under each profile, side by side."""
    columns = [(folder, *read_claims(folder)) for folder in folders]
    order: list[tuple[int, str]] = []
    figures: dict[tuple[int, str], str] = {}
    # Some statements are written from the data (experiment 7 names the best baseline at
    # each budget), so one claim id can test different statements under two profiles.
    statements: dict[tuple[int, str], dict[str, str]] = {}
    cells: dict[tuple[Path, int, str], str] = {}
    aliases: dict[tuple[int, str], set[str]] = {}
    for folder, profile, rows in columns:
        for row in rows:
            key = (int(row['experiment']), row['claim'])
            if key not in figures:
                order.append(key)
                figures[key] = row['figure']
                statements[key] = {}
                aliases[key] = set()
            statements[key][profile] = row['statement']
            cells[(folder, *key)] = _cell(row)
            aliases[key] |= set(row.get('aliases', '').split())
    order.sort(key=lambda k: (k[0], [claim_part(p) for p in k[1].split('.')]))
    lines = []
    for folder, profile, rows in columns:
        lines.append(headline(profile, rows, os.path.relpath(folder / 'report.md', readme_dir)))
    lines += ['', 'Each cell: the verdict (Holm-adjusted beside it where that differs), the '
              'effect (change relative to the reference condition, or a share) and its 95 % '
              'bootstrap interval over trials. Test, p, power and trials are in each '
              "folder's claims.csv and report.", '',
              '| claim | figure | claim tested | '
              + ' | '.join(f'`{p}`' for _, p, _ in columns) + ' |',
              '|---|---|---|' + '---|' * len(columns)]
    for key in order:
        by_profile = statements[key]
        if len(set(by_profile.values())) == 1:
            statement = next(iter(by_profile.values()))
        else:
            statement = '<br>'.join(f'`{p}`: {s}' for p, s in by_profile.items())
        if aliases[key]:
            statement += f' (the same test as {", ".join(sorted(aliases[key]))})'
        row_cells = [cells.get((folder, *key), 'not run') for folder, _, _ in columns]
        statement = statement.replace('|', '\\|')
        lines.append(f'| {key[1]} | {figures[key]} | {statement} | ' + ' | '.join(row_cells)
                     + ' |')
    return '\n'.join(lines)


def rerender(folder: Path) -> list[Path]:
    """Write a published suite's claims, metrics, figures and report from its data files.

    runs.csv, relevance.csv and manifest.json are only read.

    Returns:
        The files written.

    Raises:
        PublishError: If the folder is not a published suite.
    """
    from preference_advice_ros.experiments import outputs, published

    folder = Path(folder)
    try:
        suite = published.load(folder)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise PublishError(f'{folder} cannot be re-rendered: {error}') from None
    note = ("Re-rendered by `preference-advice publish --rerender` from this folder's "
            'runs.csv, relevance.csv and manifest.json (the runs themselves are those the '
            'manifest describes).')
    return outputs.write_analysis(
        folder, suite.experiments, suite.conditions, settings=suite.settings, stats=suite.stats,
        config=suite.config, backend=str(suite.manifest.get('backend', 'embedded')), note=note)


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
    parser.add_argument('--rerender', type=Path, action='append', default=[],
                        metavar='DIR', help="write a published suite's claims, metrics, "
                        'figures and report again from its data files (repeatable)')
    parser.add_argument('--readme', action='store_true',
                        help="rewrite the README's side-by-side claims table")
    parser.add_argument('--results', type=Path, default=ROOT / 'docs' / 'results',
                        help='published suites, one folder each (default docs/results)')
    parser.add_argument('--readme-file', type=Path, default=ROOT / 'README.md',
                        help='the README to rewrite')
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if (args.source is None) != (args.destination is None):
        parser.error('--from and --to go together')
    if args.source is None and not args.readme and not args.rerender:
        parser.error('nothing to do: give --from DIR --to DIR, --rerender DIR, --readme')
    try:
        if args.source is not None:
            written = publish(args.source, args.destination)
            print(f'published {len(written)} files from {args.source} to {args.destination}')
        for folder in args.rerender:
            written = rerender(folder)
            print(f're-rendered {len(written)} files in {folder}')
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
