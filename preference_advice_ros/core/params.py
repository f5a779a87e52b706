"""Hyperparameters of the learner and the advice mechanisms.

Frozen dataclasses; every field is a `param(default, allowed, doc)`: its default, its allowed
values and what it means, kept in the field's metadata so that the checks here and the ROS
parameter descriptions and ranges read the same facts (`describe()`). The defaults equal
`config/learning.yaml` (a test compares them); `from_mapping` builds one from a YAML section
or ROS parameters and rejects unknown keys and out-of-range values with a message naming the
key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import Field, dataclass, field, fields
from typing import Any, ClassVar, NamedTuple, TypeVar

from preference_advice_ros.config import load_section

_T = TypeVar('_T', bound='_Params')

# (low, high, low_inclusive, high_inclusive) per numeric field, or a tuple of allowed strings.
_Range = tuple[float, float, bool, bool]


class FieldInfo(NamedTuple):
    """What a field means and which values it takes.

    Attributes:
        doc: Its description, on one line.
        allowed: (low, high, low_inclusive, high_inclusive) of a number, the allowed strings,
            or None (any value of its type).
    """

    doc: str
    allowed: _Range | tuple[str, ...] | None


def param(default: Any, allowed: _Range | tuple[str, ...] | None, doc: str) -> Any:
    """A dataclass field with its default, allowed values and description (in its metadata).

    Args:
        default: The default value (equal to the config file's).
        allowed: See `FieldInfo.allowed`.
        doc: What the field means; white space is folded to single spaces.
    """
    return field(default=default, metadata={'info': FieldInfo(' '.join(doc.split()), allowed)})


def describe(cls: type) -> dict[str, FieldInfo]:
    """Every field of a dataclass made with `param`: name -> description and allowed values."""
    return {spec.name: spec.metadata['info'] for spec in fields(cls)
            if 'info' in spec.metadata}


class _Params:
    """Validation shared by the parameter dataclasses."""

    _SECTION = ''
    # Declared for the type checker: every subclass is a dataclass, so `fields` takes it.
    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def __post_init__(self) -> None:
        name = type(self).__name__
        for spec in fields(self):
            key = spec.name
            value = getattr(self, key)
            allowed = spec.metadata['info'].allowed
            if spec.type in ('bool', bool):
                if not isinstance(value, bool):
                    raise ValueError(f'{name}.{key}: expected true/false, got {value!r}')
                continue
            if spec.type in ('str', str):
                if not isinstance(value, str) or (allowed and value not in allowed):
                    raise ValueError(f'{name}.{key}: expected one of {allowed}, got {value!r}')
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{name}.{key}: expected a number, got {value!r}')
            if spec.type in ('int', int):
                if int(value) != value:
                    raise ValueError(f'{name}.{key}: expected an integer, got {value!r}')
                object.__setattr__(self, key, int(value))
            elif not math.isfinite(value):
                raise ValueError(f'{name}.{key}: must be finite, got {value!r}')
            else:
                object.__setattr__(self, key, float(value))
            if allowed is not None:
                low, high, low_in, high_in = allowed
                ok = (value >= low if low_in else value > low) and (
                    value <= high if high_in else value < high)
                if not ok:
                    lo_b = '[' if low_in else '('
                    hi_b = ']' if high_in else ')'
                    raise ValueError(
                        f'{name}.{key}: {value!r} is outside {lo_b}{low}, {high}{hi_b}')

    @classmethod
    def from_mapping(cls: type[_T], mapping: Mapping[str, Any] | None) -> _T:
        """Build from a mapping (a YAML section, ROS parameters); missing keys keep defaults.

        Raises:
            ValueError: If a key is unknown or a value is of the wrong type or out of range;
                the message names the key.
        """
        mapping = dict(mapping or {})
        known = {spec.name for spec in fields(cls)}
        unknown = sorted(set(mapping) - known)
        if unknown:
            raise ValueError(
                f'{cls.__name__}: unknown key(s) {unknown}; known keys are {sorted(known)}')
        return cls(**mapping)

    @classmethod
    def from_config(cls: type[_T], file_name: str = 'learning.yaml') -> _T:
        """Build from this class's section of a YAML file in `config/`."""
        return cls.from_mapping(load_section(file_name, cls._SECTION))

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a plain dict (for checkpoints and ROS parameters)."""
        return {spec.name: getattr(self, spec.name) for spec in fields(self)}


@dataclass(frozen=True)
class LearnerParams(_Params):
    """Hyperparameters of the tabular learner (paper section 4)."""

    method: str = param(
        'q_learning', ('q_learning', 'sarsa'),
        """Update rule: 'q_learning' (eq 4, the paper's choice) or 'sarsa' (SARSA(0), eq 5).""")

    gamma: float = param(
        0.3, (0.0, 1.0, True, False),
        """Discount factor gamma of eqs 4 and 5 (paper section 4).""")

    sigma: float = param(
        # alpha's decay must satisfy Robbins-Monro
        0.9, (0.5, 1.0, False, True),
        """Exponent of the learning rate alpha = 1 / (1 + v_t(s))^sigma (paper section 4).""")

    p_min: float = param(
        # checked against n (p_min * n <= 1) by the learner
        0.02, (0.0, 0.5, True, True),
        """Minimum probability every action keeps (paper section 4).""")

    temperature: str = param(
        'modified', ('modified', 'mix'),
        """How p_min enters eq 16: 'modified' tau (section 4's wording; the authors' reference
        code) or 'mix' (eq 16, then mixed with uniform). See `preference.boltzmann`.""")

    alpha_visits: str = param(
        'state', ('state', 'state_action', 'rcisl'),
        """The learning rate. 'state': alpha = 1/(1 + v_t(s))^sigma, v_t(s) the visits to s
        counting the current one (paper section 4). 'state_action': 1/(1 + n)^sigma with n the
        updates of (s, a) including this one (a project variant). 'rcisl': exactly the authors'
        code, alpha = 1/(1 + n(s, a)) with n the EARLIER updates of (s, a), so the first update has
        alpha = 1, and exponent 1 whatever sigma says (QLearning.m, Configuration.m IL.QL.alpha_max
        = alpha_rate = 1). Both per-pair rules keep 10 MB more per robot.""")

    visit_count: str = param(
        'visits', ('visits', 'updates'),
        """What v_t(s) counts in the temperature (eq 16) and, for Preference Advice, in eq 17 and
        the meta state's 1/v: 'visits' = visits to s including the current one (the paper's
        v_t(s)); 'updates' = the Q updates made from s so far, one fewer while the robot is in s
        (RCISL: sum(experience) of the state, IndividualLearning.m Policy and PreferenceAdvice.m
        getAdvice). The learning rate has its own count (alpha_visits).""")

    untried_fill: float = param(
        0.0, (0.0, 1.0, True, True),
        """Before the Boltzmann step, Q values equal to 0 count as untried and are replaced by
        untried_fill * sum_a Q(s, a) (a row summing to 0 is uniform). 0 = off (paper eq 6); RCISL
        uses 0.05 (IndividualLearning.m Policy). Only the probabilities change, never Q.""")

    q_init: float = param(
        0.0, (-1e30, 1e30, True, True),
        """Initial value of every Q(s, a): novices start from zero (paper section 4).""")
    _SECTION = 'learner'


@dataclass(frozen=True)
class PreferenceAdviceParams(_Params):
    """Hyperparameters of the Preference Advice mechanism (paper section 3.3)."""

    delta: float = param(
        2.5, (0.0, 1e6, False, True),
        """Coefficient delta of the accept reward, eq 20 (paper section 4).""")

    rho: float = param(
        0.99, (0.0, 1.0, True, True),
        """Decay rate rho of the relevance moving average, eq 22 (notes, ref).""")

    epsilon: float = param(
        0.05, (0.0, 1.0, True, True),
        """Probability of a random meta-MDP action (epsilon-greedy, paper section 4).""")

    gamma_a: float = param(
        0.3, (0.0, 1.0, True, False),
        """Discount of the meta-MDP's Q-learning; its alpha is 1 / (1 + visits) (notes, ref).""")

    psi_bins: int = param(
        50, (1, 10_000, True, True),
        """Discretisation intervals u of the confidence psi_o in the meta state (notes, ref).""")

    experience_bins: int = param(
        50, (1, 10_000, True, True),
        """Discretisation intervals of the experience 1 / v_t(s) in the meta state (notes,
        ref).""")

    strict_confidence: bool = param(
        True, None,
        """Meta state bit is psi_m > psi_o (paper section 3.3); False uses RCISL's psi_m >= psi_o
        (PreferenceAdvice.m formState).""")

    clip_similarity: bool = param(
        False, None,
        """Eq 21: False keeps the paper's signed beta; True clips every component of the two unit
        vectors at 0 before the dot product, so beta is in [0, 1] (RCISL PreferenceAdvice.m
        getAdvice, K_o_unit = max(0, K_o / |K_o|)).""")

    flatten_eq11: bool = param(
        False, None,
        """Eq 11 as p = eps + sign(k) sqrt((1 - eps) |k|), normalised, at EVERY step of a
        Preference Advice robot, advised or not (RCISL PreferenceAdvice.m getAdvice); it lifts the
        smallest probability from 0.02 to about 0.051 with 4 actions. False = the paper's eps +
        sign(k) sqrt(|k|), and unadvised steps keep the robot's own p (paper eq 11).""")

    meta_alpha: str = param(
        'earlier', ('earlier', 'including_current'),
        """Meta-MDP learning rate alpha = 1/(1 + n): 'earlier' = n counts the earlier updates of
        (s_A, a_A), so the first is 1 (RCISL; the paper does not say, the notes follow RCISL);
        'including_current' = n counts this update too, the first is 1/2 (the project's former
        reading).""")

    reward_baseline: str = param(
        'running', ('running', 'initial'),
        """psi_o of eq 20 (the accept gain and the skip / cease reward): 'running' = the advisee's
        confidence in the decision's own meta state, after the advice accepted before it in the
        step (the paper's R_A(s_A, a_A, s_A') with psi_o in s_A); 'initial' = its confidence before
        any advice of the step (RCISL PreferenceAdvice.m, K_o_norm).""")

    psi_hat: str = param(
        'eq11', ('eq11', 'k_hat'),
        """psi_hat of eq 20 and of the next meta state: 'eq11' = eq 19 of eq 11's advised
        probabilities (paper section 3.3); 'k_hat' = sqrt(sum |k_hat| / (1 - eps)) straight from
        the combined levels, not capped at 1 in the reward (RCISL, K_hat_norm).""")
    _SECTION = 'preference_advice'


@dataclass(frozen=True)
class AdviceExchangeParams(_Params):
    """Hyperparameters of the Advice Exchange baseline (Nunes & Oliveira; notes, ref)."""

    delta: float = param(
        0.95, (0.0, 1e6, False, True),
        """First condition: advice only if q_ep of the advisee < delta * q_ep of the adviser.""")

    rho: float = param(
        0.95, (0.0, 1e6, False, True),
        """Third condition: advice only if sum_a Q_i(s, a) < rho * sum_a Q_k(s, a).""")

    cq_decay: float = param(
        0.9, (0.0, 1.0, True, True),
        """Current quality update after each run: cq <- cq_decay cq + (1 - cq_decay) q_ep.""")

    bq_decay: float = param(
        0.9, (0.0, 1.0, True, True),
        """Best quality decay after a run that does not beat it: bq <- bq_decay bq.""")

    q_ep_source: str = param(
        'adviser', ('adviser', 'own'),
        """Whose Q(s, a_chosen) enters q_ep at a step whose action came from used advice: 'adviser'
        = the adviser's (RCISL AdviceExchange.m; the paper does not say, so RCISL's choice is the
        default) or 'own' = the advisee's own (the project's former reading).""")
    _SECTION = 'advice_exchange'


@dataclass(frozen=True)
class BudgetedAdviceParams(_Params):
    """Hyperparameters of the budgeted advising baselines (core/baselines.py, experiment 7)."""

    budget: int = param(
        1000, (0, 1_000_000_000, True, True),
        """Advice an advisee may receive in a trial: Torrey & Taylor's teacher budget n (their
        experiments: 1000); for AdHocTD / AdHocVisit both the asking budget b_ask and each
        adviser's giving budget b_give. Experiment 7 sweeps it.""")

    importance_threshold: float = param(
        1.0, (0.0, 1e9, True, True),
        """Torrey & Taylor's t: importance advising and mistake correcting advise only where
        I(s) = max_a Q_T(s, a) - min_a Q_T(s, a) >= t. Their t is in Pac-Man's Q units; here a
        project choice in the arena's: 1.0 = one ordinary step's reward (Table 1).""")

    v_a: float = param(
        0.3, (0.0, 1e6, False, True),
        """da Silva et al.'s v_a of P_ask = (1 + v_a)^-sqrt(n_o(s)) (their code,
        predator_prey/adhoctd.py and adhocvisit.py: 0.3).""")

    v_b_td: float = param(
        1.5, (0.0, 1e6, False, True),
        """AdHocTD's v_b of P_give = 1 - (1 + v_b)^-Psi_TD(s) (their code, adhoctd.py: 1.5).""")

    v_b_visit: float = param(
        0.2, (0.0, 1e6, False, True),
        """AdHocVisit's v_b of P_give = 1 - (1 + v_b)^-Psi_visit(s) (their code,
        adhocvisit.py: 0.2).""")
    _SECTION = 'budgeted_advice'


#: A condition's mechanism, in the configuration's words (config/experiments.yaml, the robot
#: node's `mechanism`, the specs) -> the core's name of it (core/advice.py, RobotAgent).
MECHANISMS = {'none': 'none', 'preference': 'preference_advice', 'exchange': 'advice_exchange',
              'early': 'early_advising', 'importance': 'importance_advising',
              'mistake': 'mistake_correcting', 'adhoc_td': 'adhoc_td',
              'adhoc_visit': 'adhoc_visit'}

#: The budgeted mechanisms (config words): their hyperparameters are `budgeted_advice`.
BUDGETED = ('early', 'importance', 'mistake', 'adhoc_td', 'adhoc_visit')

#: The learning sections of config/learning.yaml -> their parameter dataclasses.
LEARNING_PARAMS: dict[str, type[_Params]] = {
    'learner': LearnerParams,
    'preference_advice': PreferenceAdviceParams,
    'advice_exchange': AdviceExchangeParams,
    'budgeted_advice': BudgetedAdviceParams,
}
