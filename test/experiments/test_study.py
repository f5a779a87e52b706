"""Issue 9: `preference-advice study divergences`: each divergence switched alone, resumable."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from preference_advice_ros.experiments import results, study
from preference_advice_ros.experiments.settings import load_settings
from preference_advice_ros.experiments.study import CSV_COLUMNS, Divergence, plan_variants

TINY = ['--exp', '1', '--trials', '2', '--runs', '2', '--max-iterations', '40', '--jobs', '1',
        '--seed', '11']


@pytest.fixture(scope='module')
def tiny(tmp_path_factory) -> Path:  # noqa: ANN001
    out = tmp_path_factory.mktemp('study')
    assert study.main(['divergences', *TINY, '--out', str(out), '--divergences',
                       'eq11_flattening', 'ae_q_ep']) == 0
    return out


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / 'divergences.csv', newline='') as handle:
        return list(csv.DictReader(handle))


def test_it_writes_the_csv_with_exactly_the_issue_columns(tiny: Path) -> None:
    with open(tiny / 'divergences.csv', newline='') as handle:
        assert tuple(next(csv.reader(handle))) == CSV_COLUMNS
    rows = _rows(tiny)
    cells = {(r['divergence'], r['profile'], r['condition']) for r in rows}
    # Each divergence only on the conditions it can change, from both profiles.
    for profile in ('paper', 'rcisl'):
        assert ('eq11_flattening', profile, 'exp1/preference_advice') in cells
        assert ('eq11_flattening', profile, 'exp1/no_advisers') in cells  # the control
        assert ('eq11_flattening', profile, 'exp1/no_advice') not in cells
        assert ('ae_q_ep', profile, 'exp1/advice_exchange') in cells
        assert ('ae_q_ep', profile, 'exp1/preference_advice') not in cells
        for condition in ('exp1/no_advice', 'exp1/preference_advice', 'exp1/advice_exchange',
                          'exp1/no_advisers'):
            assert ('none', profile, condition) in cells
    for row in rows:
        assert row['trials'] == '2'
        assert float(row['ci_low']) <= float(row['mean']) <= float(row['ci_high'])
    metrics = {r['metric'] for r in rows if r['divergence'] == 'eq11_flattening'}
    assert {'iterations_transient', 'iterations_transient_change',
            'iterations_transient_change_pct', 'iterations_final_change'} <= metrics


def test_the_report_has_the_section_the_figure_and_the_claims(tiny: Path) -> None:
    report = (tiny / 'report.md').read_text()
    assert "## The paper as written vs the authors' code" in report
    assert '![divergences](divergences.png)' in report
    assert (tiny / 'divergences.png').stat().st_size > 0
    assert '| eq11_flattening | exp1/no_advisers | → `true`:' in report
    assert '→ `false`:' in report  # from rcisl back to the paper
    assert '| ae_q_ep | exp1/advice_exchange | → `own`:' in report
    assert '### Which claims depend on which divergence' in report
    assert '- 1.1 (exp 1: Preference Advice needs fewer iterations than no advice)' in report
    manifest = json.loads((tiny / 'manifest.json').read_text())
    switched = [v for v in manifest['variants'] if v['divergence'] == 'eq11_flattening']
    assert {v['profile'] for v in switched} == {'paper', 'rcisl'}
    for v in switched:
        assert v['configuration']['values']['preference_advice.flatten_eq11']['source'] == \
            'study'


def test_a_switched_option_changes_its_trials_on_the_same_seeds(tiny: Path) -> None:
    def trial(variant: str, condition: str) -> dict:
        path = results.trial_path(tiny / 'variants' / 'paper' / variant, 1, condition, 0)
        return json.loads(path.read_text())

    base, flat = trial('base', 'no_advisers'), trial('eq11_flattening', 'no_advisers')
    assert base['fingerprint']['trial_seed'] == flat['fingerprint']['trial_seed']
    assert flat['fingerprint']['config']['preference_advice']['flatten_eq11'] is True
    assert base['runs'] != flat['runs']


def test_a_rerun_keeps_every_trial(tiny: Path, capsys) -> None:  # noqa: ANN001
    before = (tiny / 'divergences.csv').read_text()
    assert study.main(['divergences', *TINY, '--out', str(tiny), '--divergences',
                       'eq11_flattening', 'ae_q_ep']) == 0
    assert capsys.readouterr().out.startswith('0 job(s) computed')
    assert (tiny / 'divergences.csv').read_text() == before


@pytest.mark.parametrize('extra, word', [
    (['--divergences', 'nope'], 'nope'),
    (['--profile', 'nope'], 'nope'),
    (['--set', 'learner.gamma=7'], 'gamma'),
    (['--trials', '0'], '--trials'),
])
def test_bad_arguments_exit_2_and_write_nothing(tmp_path: Path, capsys, extra,  # noqa: ANN001
                                                word) -> None:  # noqa: ANN001
    out = tmp_path / 'out'
    assert study.main(['divergences', *TINY, '--out', str(out), *extra]) == 2
    assert word in capsys.readouterr().err
    assert not out.exists()


def test_a_new_divergence_is_one_row(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    row = Divergence('otherwise_reward', 'arena.reward_otherwise', 'Table 1 last row 1.0 vs 0.9',
                     study.TEAM_CONDITIONS, 'a made-up row', alternative=0.9)
    monkeypatch.setattr(study, 'DIVERGENCES', (*study.DIVERGENCES, row))
    variants, notes = plan_variants(['paper', 'rcisl'], [], [row], [1], tmp_path)
    switched = [v for v in variants if v.divergence is row]
    assert [v.profile for v in switched] == ['paper', 'rcisl'] and not notes
    assert all(v.value == 0.9 and v.config.value('arena.reward_otherwise') == 0.9
               for v in switched)
    assert switched[0].conditions == ('exp1/no_advice', 'exp1/preference_advice',
                                      'exp1/advice_exchange')
    # Paired: the switched variant's trials have the profile's seeds.
    from preference_advice_ros.experiments import suite

    settings = load_settings().replace(trials=1, runs_team=1, max_iterations=10)
    specs = study.study_experiments(settings)
    base = next(v for v in variants if v.profile == 'paper' and v.divergence is None)
    seeds = []
    for variant in (base, switched[0]):
        options = suite.SuiteOptions(settings, (1,), variant.out, config=variant.config)
        the_plan = suite.plan(options, specs, [(1, 'no_advice')])
        seeds.append(the_plan.trial_jobs[(1, 'no_advice', 0)].seed)
    assert seeds[0] == seeds[1]
    assert not any(tmp_path.iterdir())  # planning writes nothing


def test_parts_run_into_one_folder_add_up_to_the_whole_study(tiny: Path, tmp_path: Path,
                                                             capsys) -> None:  # noqa: ANN001
    """The study can be made in parts (`--divergences` subsets) into one --out: each part keeps
    what the others made, and the whole study then computes nothing and reports every part."""
    import shutil

    whole = tmp_path / 'whole'
    shutil.copytree(tiny, whole)  # the first part: eq11_flattening and ae_q_ep
    part = ['divergences', *TINY, '--out', str(whole), '--divergences', 'meta_learning_rate']
    assert study.main(part) == 0
    first = capsys.readouterr().out
    # The baselines are the first part's: only the new divergence's trials are computed.
    assert not first.startswith('0 job(s)') and ', 0 kept' not in first, first
    assert study.main(['divergences', *TINY, '--out', str(whole), '--divergences',
                       'eq11_flattening', 'ae_q_ep', 'meta_learning_rate']) == 0
    assert capsys.readouterr().out.startswith('0 job(s) computed')
    rows = _rows(whole)
    assert {r['divergence'] for r in rows} == {'none', 'eq11_flattening', 'ae_q_ep',
                                              'meta_learning_rate'}
    # The whole's rows of the first part are the first part's own.
    assert [r for r in rows if r['divergence'] in ('eq11_flattening', 'ae_q_ep')] == \
        [r for r in _rows(tiny) if r['divergence'] in ('eq11_flattening', 'ae_q_ep')]
    report = (whole / 'report.md').read_text()
    assert '| meta_learning_rate | exp1/preference_advice |' in report
    assert '| eq11_flattening | exp1/no_advisers |' in report


def test_a_rule_of_every_team_switches_the_control_too_and_terrain_only_experiment_2(
        tmp_path: Path) -> None:
    """A claim against the control is tested with both sides switched: a rule of the learner
    or the arena changes the control's robots as much as the others'. The in-terrain ray rule
    changes only a team with a rugged robot, so experiment 1 (4 S-NR) is not run for it."""
    by_name = {d.name: d for d in study.DIVERGENCES}
    variants, _ = plan_variants(['paper'], [], [by_name['learning_rate'],
                                                by_name['carried_item_angle'],
                                                by_name['rays_in_terrain']], [1, 2], tmp_path)
    conditions = {v.name: v.conditions for v in variants}
    for name in ('learning_rate', 'carried_item_angle'):
        assert f'exp1/{study.CONTROL}' in conditions[name]
        assert set(conditions[name]) == set(study.EVERY_TEAM)
    assert conditions['rays_in_terrain'] == ('exp2/no_advice', 'exp2/preference_advice')
    variants, notes = plan_variants(['paper'], [], [by_name['rays_in_terrain']], [1], tmp_path)
    assert [v.name for v in variants] == ['base']
    assert not any(tmp_path.iterdir())


def test_the_sensing_row_switches_every_team_of_both_experiments_to_the_exact_caster(
        tmp_path: Path) -> None:
    """Both profiles cast rays with pybullet, so the row switches each to `exact` (its
    alternative); every robot senses, so it runs every team of experiments 1 and 2, the control
    among them, unlike the in-terrain rule."""
    by_name = {d.name: d for d in study.DIVERGENCES}
    variants, notes = plan_variants(['paper', 'rcisl'], [], [by_name['sensing']], [1, 2],
                                    tmp_path)
    assert not notes
    switched = [v for v in variants if v.name == 'sensing']
    bases = [v for v in variants if v.divergence is None]
    assert [v.profile for v in switched] == [v.profile for v in bases] == ['paper', 'rcisl']
    for variant, base in zip(switched, bases, strict=True):
        assert base.config.value('arena.sensing') == 'pybullet'
        assert variant.value == 'exact' and variant.config.value('arena.sensing') == 'exact'
        assert variant.conditions == study.EVERY_TEAM
        assert f'exp1/{study.CONTROL}' in variant.conditions
        assert variant.out == tmp_path / 'variants' / variant.profile / 'sensing'
    variants, _ = plan_variants(['paper'], [], [by_name['sensing']], [2], tmp_path)
    assert [v.conditions for v in variants if v.name == 'sensing'] == \
        [('exp2/no_advice', 'exp2/preference_advice')]
    assert not any(tmp_path.iterdir())
