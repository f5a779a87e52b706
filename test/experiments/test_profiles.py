"""Issue 9: the configuration is real. config/*.yaml, a profile and --set are what runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from preference_advice_ros import profiles
from preference_advice_ros.config import load_section
from preference_advice_ros.experiments import backends, cli, jobs, results
from preference_advice_ros.experiments.options import ResultsConflict
from preference_advice_ros.experiments.settings import load_settings
from preference_advice_ros.experiments.suite import SuiteOptions, plan, run_suite
from preference_advice_ros.profiles import ConfigError, load_configuration

# A suite small enough for a unit test: one trial of one run, a short cap.
TINY = ['--trials', '1', '--runs', '1', '--seed', '3']


def _tiny_settings():  # noqa: ANN202
    return load_settings().replace(trials=1, runs_team=1, runs_single=1, max_iterations=60,
                                   seed=3)


# --- the layers ------------------------------------------------------------------------------


def test_defaults_are_the_yaml_files_read_now() -> None:
    config = load_configuration('paper')
    for name, file in (('learner', 'learning.yaml'), ('arena', 'arena.yaml'),
                       ('statistics', 'experiments.yaml')):
        assert config.section(name) == pytest.approx(load_section(file, name)), name
    profile = profiles.read_profile('paper')
    for name, section in config.sources.items():
        for key, source in section.items():
            assert source == ('profile' if key in profile.get(name, {}) else 'default')


def test_profile_then_sets_in_order_each_with_its_source() -> None:
    config = load_configuration('rcisl', ['learner.gamma=0.5', 'learner.gamma=0.4',
                                          'arena.item_diameter=0.3'])
    rcisl = profiles.read_profile('rcisl')
    for name, section in rcisl.items():
        for key, value in section.items():
            if (name, key) not in {('learner', 'gamma'), ('arena', 'item_diameter')}:
                assert config.values[name][key] == value
                assert config.sources[name][key] == 'profile'
    assert config.value('learner.gamma') == 0.4  # the last --set wins
    assert config.sources['learner']['gamma'] == '--set'
    assert config.value('arena.item_diameter') == 0.3
    assert config.sources['arena']['item_diameter'] == '--set'
    assert config.sets == ('learner.gamma=0.5', 'learner.gamma=0.4', 'arena.item_diameter=0.3')
    assert config.build('learner').gamma == 0.4


def test_set_values_are_yaml_scalars_validated_by_the_dataclasses() -> None:
    config = load_configuration(sets=['learner.gamma=0', 'preference_advice.psi_bins=10',
                                      'preference_advice.strict_confidence=false',
                                      'learner.temperature=mix'])
    assert config.value('learner.gamma') == 0.0 and isinstance(config.value('learner.gamma'),
                                                                 float)
    assert config.value('preference_advice.psi_bins') == 10
    assert config.value('preference_advice.strict_confidence') is False
    assert config.value('learner.temperature') == 'mix'


@pytest.mark.parametrize('sets, words', [
    (['learner.gama=0.5'], ['gama', 'gamma', 'sigma']),                  # lists the keys
    (['lerner.gamma=0.5'], ['lerner', 'learner', 'preference_advice']),  # lists the sections
    (['learner.gamma=1.5'], ['learner.gamma', '1.5']),
    (['learner.gamma=high'], ['gamma', 'high']),
    (['learner.temperature=hot'], ['temperature', 'modified', 'mix']),   # lists the choices
    (['preference_advice.strict_confidence=maybe'], ['strict_confidence', 'true/false']),
    (['learner.gamma'], ['section.key=value']),
    (['learner.gamma='], ['single value']),
    (['learner.gamma=[1, 2]'], ['single value']),
    (['arena.item_diameter=3.0'], ['item_diameter', 'zone_diameter']),
])
def test_a_bad_set_is_refused_naming_it_and_the_choices(sets, words) -> None:  # noqa: ANN001
    with pytest.raises(ConfigError) as error:
        load_configuration(sets=sets)
    for word in words:
        assert word in str(error.value)


def test_an_unknown_profile_is_refused_listing_the_profiles() -> None:
    with pytest.raises(ConfigError, match=r"unknown profile 'nope'; profiles: .*paper.*rcisl"):
        load_configuration('nope')


def test_manifest_records_every_value_and_its_source() -> None:
    config = load_configuration('rcisl', ['learner.gamma=0.5'])
    manifest = config.manifest()
    assert manifest['profile'] == 'rcisl' and manifest['sets'] == ['learner.gamma=0.5']
    n_values = sum(len(s) for s in config.values.values())
    assert len(manifest['values']) == n_values
    assert manifest['values']['learner.gamma'] == {'value': 0.5, 'source': '--set'}
    assert manifest['values']['learner.q_init'] == {'value': 0.0, 'source': 'default'}
    assert {v['source'] for v in manifest['values'].values()} == {'default', 'profile',
                                                                 '--set'}


def test_result_values_hold_only_what_a_condition_depends_on() -> None:
    config = load_configuration()
    assert set(config.result_values('none')) == {'learner', 'arena'}
    assert set(config.result_values('preference')) == {'learner', 'arena', 'preference_advice'}
    assert set(config.result_values('exchange')) == {'learner', 'arena', 'advice_exchange'}


# --- the command line: exit 2, nothing written --------------------------------------------------


@pytest.mark.parametrize('extra, word', [
    (['--profile', 'nope'], 'nope'),
    (['--set', 'learner.gama=0.5'], 'gama'),
    (['--set', 'learner.gamma=2'], 'gamma'),
])
def test_experiments_refuses_bad_configuration_with_2_and_writes_nothing(
        tmp_path: Path, capsys, extra, word) -> None:  # noqa: ANN001
    out = tmp_path / 'out'
    assert cli.main(['--exp', '1', *TINY, '--out', str(out), *extra]) == 2
    assert word in capsys.readouterr().err
    assert not out.exists()


def test_team_launcher_refuses_bad_configuration_before_starting_a_node(capsys) -> None:
    pytest.importorskip('rclpy')
    from preference_advice_ros.ros_backend import team

    assert team.main(['--exp', '1', '--set', 'preference_advice.rho=7']) == 2
    err = capsys.readouterr()
    assert 'rho' in err.err and 'started' not in err.out


# --- the values reach what runs -----------------------------------------------------------------


def test_the_embedded_team_and_arena_are_built_from_the_effective_values(tmp_path) -> None:
    config = load_configuration('paper', ['learner.gamma=0.1', 'preference_advice.delta=1.5',
                                          'advice_exchange.rho=0.5',
                                          'arena.reward_returned=40'])
    options = SuiteOptions(_tiny_settings(), (1,), tmp_path, config=config)
    the_plan = plan(options)
    job = the_plan.trial_jobs[(1, 'preference_advice', 0)]
    team, world = backends.embedded_backend(jobs.team_spec(job))
    try:
        agent = team.agents[0]
        assert agent.learner.params.gamma == 0.1
        assert agent.mechanism.params.delta == 1.5
        assert agent.exchange._cq_decay == config.value('advice_exchange.cq_decay')
        assert world.config.reward_returned == 40.0
        assert world.config.max_iterations == 60  # the suite's cap wins over the arena's
    finally:
        world.close()


def test_trials_are_keyed_on_the_effective_values_they_depend_on(tmp_path: Path) -> None:
    settings = _tiny_settings()

    def run(*sets: str, overwrite: bool = True) -> tuple[int, int]:
        options = SuiteOptions(settings, (1,), tmp_path, outputs=False,
                               config=load_configuration('paper', list(sets)),
                               overwrite=overwrite)
        result = run_suite(options, on_message=lambda _: None)
        return result.computed, result.kept

    assert run() == (3, 0)
    assert run() == (0, 3)
    # Advice Exchange's parameters change its condition only; the learner changes all three.
    assert run('advice_exchange.rho=0.9') == (1, 2)
    # Results made with other values are never replaced without --overwrite.
    with pytest.raises(ResultsConflict, match=r'learner\.gamma: 0\.\d+ -> 0\.2'):
        run('learner.gamma=0.2', overwrite=False)
    assert run('learner.gamma=0.2') == (3, 0)
    job = plan(SuiteOptions(settings, (1,), tmp_path,
                            config=load_configuration(sets=['learner.gamma=0.2']))
               ).trial_jobs[(1, 'no_advice', 0)]
    kept = results.read_json(job.path)
    assert kept['fingerprint']['config']['learner']['gamma'] == 0.2
    assert 'preference_advice' not in kept['fingerprint']['config']


def test_a_set_changes_the_results_and_manifest_and_report_say_so(tmp_path: Path) -> None:
    assert cli.main(['--exp', '1', *TINY, '--out', str(tmp_path / 'a'), '--jobs', '1']) == 0
    assert cli.main(['--exp', '1', *TINY, '--out', str(tmp_path / 'b'), '--jobs', '1',
                     '--set', 'learner.p_min=0.2']) == 0
    a = (tmp_path / 'a' / 'exp1' / 'runs.csv').read_text()
    b = (tmp_path / 'b' / 'exp1' / 'runs.csv').read_text()
    assert a != b
    manifest = json.loads((tmp_path / 'b' / 'manifest.json').read_text())
    assert manifest['configuration']['values']['learner.p_min'] == {'value': 0.2,
                                                                     'source': '--set'}
    assert manifest['configuration']['profile'] == 'paper'
    report = (tmp_path / 'b' / 'report.md').read_text()
    assert '**profile `paper`**' in report and '`learner.p_min=0.2` (--set)' in report


def test_team_launcher_passes_the_changed_values_to_every_node() -> None:
    pytest.importorskip('rclpy')
    from preference_advice_ros.ros_backend import team

    args = team.parser().parse_args(['--exp', '1', '--profile', 'rcisl', '--set',
                                     'learner.gamma=0.25', '--set', 'arena.reward_returned=40'])
    launcher = team.Team(args, profiles.from_arguments(args))
    robot = ' '.join(launcher.specs['robot_0'][1])
    world = ' '.join(launcher.specs['world'][1])
    assert '-p learner.gamma:=0.25' in robot and '-p arena' not in robot
    for key in launcher.config.changed():
        if key.startswith('learner.'):
            assert f'-p {key}:=' in robot
    assert '-p arena.reward_returned:=40.0' in world and 'learner.' not in world
    coordinator = ' '.join(launcher.coordinator_args or [])
    assert '-p profile:=rcisl' in coordinator
    assert "-p set:=['learner.gamma=0.25','arena.reward_returned=40']" in coordinator


# --- the two profiles ----------------------------------------------------------------------------


def test_paper_profile_states_the_defaults_so_no_profile_is_the_paper() -> None:
    files = {'learner': 'learning.yaml', 'preference_advice': 'learning.yaml',
             'advice_exchange': 'learning.yaml', 'arena': 'arena.yaml'}
    for section, mapping in profiles.read_profile('paper').items():
        base = load_section(files[section], section)
        for key, value in mapping.items():
            assert base[key] == value, f'{section}.{key}'
    assert load_configuration().values == load_configuration('paper').values


def test_rcisl_profile_sets_every_divergence_of_the_study() -> None:
    # Every divergence of RCISL's; the project's options studied alike are set by neither.
    from preference_advice_ros.experiments.study import DIVERGENCES

    paper, rcisl = profiles.read_profile('paper'), profiles.read_profile('rcisl')
    assert {(s, k) for s, m in paper.items() for k in m} == \
        {(s, k) for s, m in rcisl.items() for k in m}
    for divergence in DIVERGENCES:
        section, _, key = divergence.key.partition('.')
        if divergence.project_option:  # not RCISL's: neither profile sets it
            assert key not in rcisl.get(section, {}) and key not in paper.get(section, {})
            continue
        assert key in rcisl[section], divergence.key
        if divergence.alternative is None:  # the paper is explicit: the two differ
            assert rcisl[section][key] != paper[section][key], divergence.key
        else:  # the paper is silent: both take RCISL's, the study tries the alternative
            assert rcisl[section][key] == paper[section][key], divergence.key


def test_experiments_under_the_rcisl_profile_say_so_and_compare_with_the_anchor(
        tmp_path: Path) -> None:
    out = tmp_path / 'rcisl'
    assert cli.main(['--exp', '2', *TINY, '--out', str(out), '--jobs', '1',
                     '--profile', 'rcisl']) == 0
    manifest = json.loads((out / 'manifest.json').read_text())
    assert manifest['configuration']['profile'] == 'rcisl'
    assert manifest['configuration']['values']['learner.alpha_visits'] == {
        'value': 'rcisl', 'source': 'profile'}
    report = (out / 'report.md').read_text()
    assert "**profile `rcisl`** (the authors' MATLAB code (RCISL); it sets" in report
    assert 'RCISL shipped' in report and '`no_advice`, profile `rcisl`' in report
    assert (out / 'exp2' / 'fig5a.png').stat().st_size > 0
