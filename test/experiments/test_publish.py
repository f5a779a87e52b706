"""`preference-advice publish`: a finished suite into docs/, and the README's claims table."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from preference_advice_ros.experiments import publish

CLAIMS = [
    {'experiment': '1', 'claim': '1.2', 'figure': 'Fig. 2a', 'statement': 'A | B',
     'verdict': 'does not hold', 'holds': '0', 'evidence': 'p = 0.3'},
    {'experiment': '1', 'claim': '1.10', 'figure': 'Fig. 4', 'statement': 'C',
     'verdict': 'holds', 'holds': '1', 'evidence': 'p = 0.01'},
    {'experiment': '1', 'claim': '1.1', 'figure': 'Fig. 2a', 'statement': 'D',
     'verdict': 'holds', 'holds': '1', 'evidence': 'p = 0.001'},
]


def _suite(folder: Path, profile: str, claims: list[dict[str, str]],
           experiments: tuple[int, ...] = (1,)) -> Path:
    """A folder shaped like a finished suite, with trial files that must not be copied."""
    folder.mkdir(parents=True)
    (folder / 'report.md').write_text(f'# report {profile}\n')
    (folder / 'manifest.json').write_text(json.dumps(
        {'experiments': list(experiments), 'configuration': {'profile': profile}}))
    with open(folder / 'claims.csv', 'w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(CLAIMS[0]))
        writer.writeheader()
        writer.writerows(claims)
    for number in experiments:
        exp = folder / f'exp{number}'
        (exp / 'trials' / 'no_advice').mkdir(parents=True)
        (exp / 'trials' / 'no_advice' / 'trial_000.json').write_text('{}')
        (exp / 'runs.csv').write_text('condition,trial\n')
        (exp / 'relevance.csv').write_text('condition,trial\n')
        (exp / 'fig2a.png').write_bytes(b'\x89PNG')
    (folder / 'experts').mkdir()
    (folder / 'experts' / 'q.npz').write_bytes(b'x')
    return folder


def test_publish_copies_report_figures_and_data_and_nothing_else(tmp_path):
    source = _suite(tmp_path / 'run', 'paper', CLAIMS)
    destination = tmp_path / 'docs' / 'paper'
    destination.mkdir(parents=True)
    (destination / 'stale.txt').write_text('from an older publish')
    assert publish.main(['--from', str(source), '--to', str(destination)]) == 0
    got = sorted(str(p.relative_to(destination)) for p in destination.rglob('*') if p.is_file())
    assert got == ['claims.csv', 'exp1/fig2a.png', 'exp1/relevance.csv', 'exp1/runs.csv',
                   'manifest.json', 'report.md']
    assert not list(destination.parent.glob('.paper*'))  # no staging or old folder left


@pytest.mark.parametrize('remove', ['claims.csv', 'exp1/runs.csv'])
def test_an_unfinished_suite_is_refused_with_exit_2_and_the_old_copy_kept(tmp_path, capsys,
                                                                          remove):
    source = _suite(tmp_path / 'run', 'paper', CLAIMS)
    (source / remove).unlink()
    destination = tmp_path / 'docs' / 'paper'
    destination.mkdir(parents=True)
    (destination / 'report.md').write_text('old')
    assert publish.main(['--from', str(source), '--to', str(destination)]) == 2
    assert remove.split('/')[-1] in capsys.readouterr().err
    assert (destination / 'report.md').read_text() == 'old'


def test_the_readme_table_puts_every_profile_side_by_side(tmp_path):
    docs = tmp_path / 'docs' / 'results'
    publish.publish(_suite(tmp_path / 'a', 'paper', CLAIMS), docs / 'paper')
    other = [dict(c, verdict='holds', holds='1') for c in CLAIMS[:2]]
    publish.publish(_suite(tmp_path / 'b', 'rcisl', other), docs / 'rcisl')
    shutil.copytree(docs / 'rcisl', docs / 'zz_unpublished_copy')
    (docs / 'zz_unpublished_copy' / 'claims.csv').unlink()
    readme = tmp_path / 'README.md'
    readme.write_text(f'intro\n{publish.BEGIN}\nold table\n{publish.END}\nafter\n')
    assert publish.main(['--readme', '--results', str(docs), '--readme-file', str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith('intro\n') and text.endswith(f'{publish.END}\nafter\n')
    assert 'old table' not in text
    assert '`paper` profile: **2 of 3 claims hold** ([report](docs/results/paper/report.md)' \
        in text
    assert '`rcisl` profile: **2 of 2 claims hold**' in text
    assert '| claim | figure | claim tested | `paper` | `rcisl` |' in text
    rows = [line for line in text.splitlines() if line.startswith('| 1.')]
    assert [r.split(' | ')[0] for r in rows] == ['| 1.1', '| 1.2', '| 1.10']  # numeric order
    assert rows[1] == '| 1.2 | Fig. 2a | A \\| B | does not hold | **holds** |'
    assert rows[0].endswith('| **holds** | not run |')


def test_claim_ids_mixing_numbers_and_words_at_one_depth_sort(tmp_path):
    # Experiment 7's ids: `7.single.none` beside `7.single.1` (it once raised TypeError).
    ids = ['7.single.none', '7.single.2', '7.single.1.pa', '7.single.1', '7.team.1', '6.1']
    claims = [dict(CLAIMS[0], experiment=i.split('.')[0], claim=i) for i in ids]
    docs = tmp_path / 'docs' / 'results'
    publish.publish(_suite(tmp_path / 'a', 'rcisl', claims), docs / 'rcisl')
    readme = tmp_path / 'README.md'
    readme.write_text(f'{publish.BEGIN}\n{publish.END}\n')
    assert publish.main(['--readme', '--results', str(docs), '--readme-file', str(readme)]) == 0
    rows = [line.split(' | ')[0][2:] for line in readme.read_text().splitlines()
            if line.startswith(('| 6.', '| 7.'))]
    assert rows == ['6.1', '7.single.1', '7.single.1.pa', '7.single.2', '7.single.none',
                    '7.team.1']


def test_the_readme_without_markers_is_refused_and_left_alone(tmp_path, capsys):
    docs = tmp_path / 'docs'
    publish.publish(_suite(tmp_path / 'a', 'paper', CLAIMS), docs / 'paper')
    readme = tmp_path / 'README.md'
    readme.write_text('no markers\n')
    assert publish.main(['--readme', '--results', str(docs), '--readme-file', str(readme)]) == 2
    assert 'claims:begin' in capsys.readouterr().err
    assert readme.read_text() == 'no markers\n'


def test_publishing_into_the_source_is_refused(tmp_path):
    source = _suite(tmp_path / 'run', 'paper', CLAIMS)
    with pytest.raises(publish.PublishError, match='inside'):
        publish.publish(source, source / 'docs')


def test_a_finished_study_is_published_and_an_unfinished_one_refused(tmp_path, capsys):
    study = tmp_path / 'study'
    (study / 'variants' / 'x').mkdir(parents=True)
    (study / 'variants' / 'x' / 'trial_000.json').write_text('{}')  # stays behind
    for name in publish.STUDY_FILES:
        (study / name).write_text(name)
    target = tmp_path / 'docs' / 'study'
    assert publish.main(['--from', str(study), '--to', str(target)]) == 0
    assert sorted(p.name for p in target.iterdir()) == sorted(publish.STUDY_FILES)
    assert (target / 'divergences.csv').read_text() == 'divergences.csv'
    (study / 'divergences.png').unlink()  # the figure is written last
    assert publish.main(['--from', str(study), '--to', str(tmp_path / 'other')]) == 2
    assert 'is not a finished study: no divergences.png' in capsys.readouterr().err
    assert not (tmp_path / 'other').exists()
    assert publish.published_folders(tmp_path / 'docs') == []  # not a claims table column


def test_a_claim_whose_statement_differs_by_profile_shows_each_profiles(tmp_path):
    # Experiment 7 names the best baseline from the data: one id, two statements.
    docs = tmp_path / 'docs' / 'results'
    publish.publish(_suite(tmp_path / 'a', 'paper', CLAIMS), docs / 'paper')
    other = [dict(CLAIMS[0], statement='E is best'), *CLAIMS[1:]]
    publish.publish(_suite(tmp_path / 'b', 'rcisl', other), docs / 'rcisl')
    readme = tmp_path / 'README.md'
    readme.write_text(f'{publish.BEGIN}\n{publish.END}\n')
    assert publish.main(['--readme', '--results', str(docs), '--readme-file', str(readme)]) == 0
    rows = {line.split(' | ')[0][2:]: line for line in readme.read_text().splitlines()
            if line.startswith('| 1.')}
    assert rows['1.2'] == ('| 1.2 | Fig. 2a | `paper`: A \\| B<br>`rcisl`: E is best | '
                           'does not hold | does not hold |')
    assert rows['1.1'] == '| 1.1 | Fig. 2a | D | **holds** | **holds** |'  # same: said once
