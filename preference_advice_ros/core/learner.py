"""The tabular learner each robot runs: Q-learning or SARSA(0) with GLIE Boltzmann.

Updates follow eq 4 (Q-learning) or eq 5 (SARSA(0)); exploration eqs 6 and 16 with the 0.02
floor of section 4.

Storage: Q is float32 [n_states, n_actions] and the visit counts v_t(s) uint32 [n_states],
12.5 MB at 625,000 x 4, all in one uint32 array `tables` (`kernels.learner_tables`), the one
argument that carries a learner into the compiled update and policy (core/kernels.py); `q`,
`visits` (and the update counts some rules keep) are numpy views of it, which checkpoints
read, and memoryviews of it let Python code read single values as plain Python numbers.
"""

from __future__ import annotations

import copy
import functools
import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from preference_advice_ros.core import kernels
from preference_advice_ros.core.checkpoint import (
    CheckpointError,
    expect_array,
    read_checkpoint,
    write_checkpoint,
)
from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.core.params import LearnerParams

KIND = 'tabular_learner'
# Learning rates precomputed for counts below this (`kernels.learning_rate`).
_ALPHA_CACHE = 4096



def _advice_factory() -> Callable[..., Advice]:
    """Return a constructor of `Advice` that skips the frozen dataclass's slow __setattr__."""
    slots = getattr(Advice, '__slots__', ())
    if tuple(slots) != ('preferences', 'confidence', 'known', 'probabilities', 'q_sum',
                        'q_values'):
        return Advice  # pragma: no cover - interfaces changed: take the safe path
    new = object.__new__
    slot = vars(Advice)  # the slots' member descriptors
    set_k = slot['preferences'].__set__
    set_c = slot['confidence'].__set__
    set_known = slot['known'].__set__
    set_p = slot['probabilities'].__set__
    set_q = slot['q_sum'].__set__
    set_values = slot['q_values'].__set__

    def make(preferences: tuple[float, ...], confidence: float, known: bool,
             probabilities: tuple[float, ...], q_sum: float,
             q_values: tuple[float, ...] = ()) -> Advice:
        advice = new(Advice)
        set_k(advice, preferences)
        set_c(advice, confidence)
        set_known(advice, known)
        set_p(advice, probabilities)
        set_q(advice, q_sum)
        set_values(advice, q_values)
        return advice

    return make


make_advice = _advice_factory()

@functools.lru_cache(maxsize=8)
def _alphas(exponent: float) -> np.ndarray:
    """The learning rates 1 / (1 + v)^exponent for v < _ALPHA_CACHE (lookups, not powers)."""
    table = np.array([(1.0 + v) ** -exponent for v in range(_ALPHA_CACHE)])
    table.flags.writeable = False  # shared by every learner with this exponent
    return table


class TabularLearner:
    """One robot's Q-table, visit counts and GLIE Boltzmann policy.

    Args:
        n_states: Number of discrete states (625,000 in the foraging task).
        n_actions: Number of actions n >= 2 (4 in the foraging task).
        params: Hyperparameters; defaults to `LearnerParams()` (= config/learning.yaml).
        rng: Optional generator for `sample_action` (the agent samples with its own).
    """

    def __init__(self, n_states: int, n_actions: int, params: LearnerParams | None = None,
                 rng: np.random.Generator | None = None) -> None:
        for name, value, low in (('n_states', n_states, 1), ('n_actions', n_actions, 2)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f'{name}: expected an integer, got {value!r}')
            if value < low:
                raise ValueError(f'{name}: must be >= {low}, got {value}')
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.params = params if params is not None else LearnerParams()
        if self.params.p_min * self.n_actions > 1.0:
            raise ValueError(f'p_min: {self.params.p_min} x {n_actions} actions exceeds 1')
        self.rng = rng
        self._gamma = float(self.params.gamma)
        self._sigma = float(self.params.sigma)
        self._p_min = float(self.params.p_min)
        self._sarsa = self.params.method == 'sarsa'
        # alpha_visits 'rcisl': 1 / (1 + n) with n the earlier updates, exponent 1.
        self._earlier = self.params.alpha_visits == 'rcisl'
        exponent = 1.0 if self._earlier else self._sigma
        self._exponent = exponent
        #: (p_min, modified temperature, untried fill): the policy's parameters (kernels).
        self.policy_params = [self._p_min, float(self.params.temperature == 'modified'),
                              float(self.params.untried_fill)]
        self.policy_floats = np.array(self.policy_params)  # the same, for `kernels.own_action`
        self._modified = self.params.temperature == 'modified'
        self._fill = float(self.params.untried_fill)
        #: Every table in one array, the kernels' argument (`kernels.learner_tables`): Q, the
        #: visits and, where the rule keeps them, per (s, a) updates (alpha decays per pair)
        #: and per state updates (the temperature's v, visit_count 'updates').
        self.tables = kernels.learner_tables(
            self.n_states, self.n_actions, self.params.alpha_visits in ('state_action', 'rcisl'),
            self.params.visit_count == 'updates', self._sarsa, self._earlier)
        self._set_views()
        if self.params.q_init != 0.0:
            self.q.fill(self.params.q_init)
        #: The compiled update's parameters (`kernels.td_update`).
        self.kernel_floats = np.concatenate(([self._gamma, exponent], _alphas(exponent)))

    def _set_views(self) -> None:
        """The numpy views (`q`, `visits`, ...) and Python's fast views of `tables`."""
        s, n, t = self.n_states, self.n_actions, self.tables
        q_at, v_at = kernels.T_HEADER, int(t[kernels.T_VISITS])
        sa_at, u_at = int(t[kernels.T_SA]), int(t[kernels.T_UPDATES])
        self.q = t[q_at:q_at + s * n].view(np.float32).reshape(s, n)
        self.visits = t[v_at:v_at + s]
        self.sa_visits = t[sa_at:sa_at + s * n].reshape(s, n) if sa_at else None
        self.updates = t[u_at:u_at + s] if u_at else None
        #: The count the temperature, eq 17 and the meta state read as v_t(s).
        self.temperature_visits = self.updates if self.updates is not None else self.visits
        # memoryviews read and write single values as Python numbers, faster than numpy.
        # numpy's stubs give ndarray the buffer protocol only for Python >= 3.12.
        words = memoryview(t)  # type: ignore[arg-type]
        self._qa = words.cast('B')[4 * q_at:4 * (q_at + s * n)].cast('f')
        self._va = words[v_at:v_at + s]
        self._tva = words[u_at:u_at + s] if u_at else self._va

    def __deepcopy__(self, memo: dict[int, object]) -> TabularLearner:
        """An independent learner with copies of the tables (its views are its own)."""
        clone = copy.copy(self)
        clone.tables = self.tables.copy()
        clone.rng = copy.deepcopy(self.rng, memo)
        clone._set_views()
        return clone

    # --- reading -----------------------------------------------------------------------

    def _check_state(self, s: int, name: str = 'state') -> None:
        if not 0 <= s < self.n_states:
            raise ValueError(f'{name}: {s!r} is outside 0..{self.n_states - 1}')

    def q_row(self, s: int) -> list[float]:
        """Return Q(s, .) as Python floats."""
        self._check_state(s)
        n = self.n_actions
        # typeshed types memoryview.tolist() as list[int] whatever the format; 'f' is float.
        return self._qa[s * n:s * n + n].tolist()  # type: ignore[return-value]

    def probabilities(self, s: int) -> list[float]:
        """Return the GLIE Boltzmann probabilities p(s, .) (eqs 6, 16, floor p_min)."""
        self._check_state(s)
        out = np.empty(self.n_actions)
        kernels.policy(self.tables, s, self._p_min, self._modified, self._fill, out)
        return out.tolist()

    def advice(self, s: int) -> Advice:
        """Return this learner's advice for state `s`: K(s), psi(s), p(s), sum Q(s, .)."""
        if not 0 <= s < self.n_states:
            raise ValueError(f'state: {s!r} is outside 0..{self.n_states - 1}')
        n = self.n_actions
        row = self._qa[s * n:s * n + n].tolist()
        p = np.empty(n)
        k = np.empty(n)
        psi = kernels.answer(self.tables, s, self._p_min, self._modified, self._fill, p, k)
        return make_advice(tuple(k.tolist()), psi, self._tva[s] >= 1, tuple(p.tolist()),
                           math.fsum(row), tuple(row))

    def alpha(self, s: int, a: int = 0) -> float:
        """Return the learning rate the next update of (s, a) would use.

        1 / (1 + v)^sigma with v = v_t(s); with `alpha_visits: state_action` v = the updates
        of (s, a) so far plus this one; with 'rcisl' 1 / (1 + n), n = the updates so far.
        """
        self._check_state(s)
        if not 0 <= a < self.n_actions:
            raise ValueError(f'action: {a!r} is outside 0..{self.n_actions - 1}')
        return kernels.learning_rate(self.tables, self.kernel_floats, s, a, False)

    def sample_action(self, s: int) -> int:
        """Draw an action from p(s, .) with the learner's own generator."""
        if self.rng is None:
            raise RuntimeError('this learner was built without a generator (rng=None)')
        u = float(self.rng.random())
        total = 0.0
        p = self.probabilities(s)
        for action, prob in enumerate(p):
            total += prob
            if u < total:
                return action
        return self.n_actions - 1

    # --- learning ----------------------------------------------------------------------

    def update(self, s: int, a: int, r: float, s_next: int | None, terminal: bool,
               a_next: int | None = None) -> float:
        """Apply one update of Q(s, a): eq 4 (Q-learning) or eq 5 (SARSA(0)).

        alpha = 1 / (1 + v_t(s))^sigma uses the visits counted so far (the lockstep loop
        counts a state when the robot arrives in it, before it acts there); with
        `alpha_visits: state_action` v counts the updates of (s, a), this one included; with
        'rcisl' alpha = 1 / (1 + n), n the earlier updates of (s, a).

        Args:
            s: The state the action was taken in.
            a: The action taken.
            r: The reward received (finite).
            s_next: The state reached; ignored (may be None) when `terminal`.
            terminal: No bootstrap: the target is r alone.
            a_next: SARSA(0) only: the action chosen in `s_next` (required unless terminal).

        Returns:
            The new value of Q(s, a) (as stored, float32).
        """
        n = self.n_actions
        self._check_state(s)
        if not 0 <= a < n:
            raise ValueError(f'action: {a!r} is outside 0..{n - 1}')
        if r - r != 0.0:  # NaN or +-inf
            raise ValueError(f'reward: must be finite, got {r!r}')
        if not terminal:
            if s_next is None:
                raise ValueError('s_next: required unless terminal')
            self._check_state(s_next, 's_next')
            if self._sarsa and (a_next is None or not 0 <= a_next < n):
                raise ValueError(f'a_next: SARSA(0) needs the next action, got {a_next!r}')
        return kernels.td_update(self.tables, self.kernel_floats, s, a, r,
                                 -1 if terminal else s_next,  # type: ignore[arg-type]
                                 -1 if a_next is None else a_next)

    def count_visit(self, s: int) -> int:
        """Count a visit of state `s` (v_t(s) += 1, saturating) and return the new count."""
        self._check_state(s)
        v = self._va[s]
        if v < kernels.MAX_COUNT:  # the kernels' saturation, in one place
            v += 1
            self._va[s] = v
        return v

    def reset(self) -> None:
        """Forget everything: Q back to q_init, visits to 0."""
        self.q.fill(self.params.q_init)
        self.visits.fill(0)
        if self.sa_visits is not None:
            self.sa_visits.fill(0)
        if self.updates is not None:
            self.updates.fill(0)

    # --- persistence -------------------------------------------------------------------

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Return the arrays a checkpoint must hold (views, not copies)."""
        arrays = {'q': self.q, 'visits': self.visits}
        if self.sa_visits is not None:
            arrays['sa_visits'] = self.sa_visits
        if self.updates is not None:
            arrays['updates'] = self.updates
        return arrays

    def check_arrays(self, path: str | os.PathLike[str],
                     arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Validate checkpoint arrays against this learner's shape and dtypes.

        Returns:
            The validated arrays, to hand to `assign_arrays`.
        """
        checked = {
            'q': expect_array(path, arrays, 'q', np.float32, (self.n_states, self.n_actions)),
            'visits': expect_array(path, arrays, 'visits', np.uint32, (self.n_states,)),
        }
        if not np.all(np.isfinite(checked['q'])):
            raise CheckpointError(f'{path}: array q holds NaN or infinite values')
        if self.sa_visits is not None:
            checked['sa_visits'] = expect_array(path, arrays, 'sa_visits', np.uint32,
                                                (self.n_states, self.n_actions))
        if self.updates is not None:
            checked['updates'] = expect_array(path, arrays, 'updates', np.uint32,
                                              (self.n_states,))
        return checked

    def assign_arrays(self, checked: dict[str, np.ndarray]) -> None:
        """Copy arrays validated by `check_arrays` in place (hot-path buffers stay the same)."""
        np.copyto(self.q, checked['q'])
        np.copyto(self.visits, checked['visits'])
        if self.sa_visits is not None:
            np.copyto(self.sa_visits, checked['sa_visits'])
        if self.updates is not None:
            np.copyto(self.updates, checked['updates'])

    def meta(self) -> dict[str, object]:
        """Return the metadata a checkpoint records about this learner."""
        return {'n_states': self.n_states, 'n_actions': self.n_actions,
                'params': self.params.to_dict()}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write Q and the visit counts to `path` atomically (temp file, fsync, replace)."""
        write_checkpoint(path, KIND, self.meta(), self.state_arrays())

    def load(self, path: str | os.PathLike[str]) -> None:
        """Replace Q and the visit counts with those saved in `path`.

        Everything is validated (checksum, kind, shape, dtype, finite values) before the
        learner changes, so a bad file leaves the learner as it was.

        Raises:
            CheckpointError: Naming the file and the problem.
        """
        _, arrays = read_checkpoint(path, KIND)
        self.assign_arrays(self.check_arrays(path, arrays))

    def __repr__(self) -> str:
        return (f'TabularLearner(n_states={self.n_states}, n_actions={self.n_actions}, '
                f'params={self.params!r})')


def learner_from_arrays(q: Sequence[Sequence[float]] | np.ndarray,
                        visits: Sequence[int] | np.ndarray,
                        params: LearnerParams | None = None) -> TabularLearner:
    """Build a learner holding the given Q-table and visit counts (tests, fixed advisers)."""
    q_arr = np.asarray(q, dtype=np.float64)
    v_arr = np.asarray(visits)
    if q_arr.ndim != 2:
        raise ValueError(f'q: expected a 2-D table, got shape {q_arr.shape}')
    if v_arr.shape != (q_arr.shape[0],):
        raise ValueError(f'visits: expected shape ({q_arr.shape[0]},), got {v_arr.shape}')
    if not np.all(np.isfinite(q_arr)):
        raise ValueError('q: contains NaN or infinite values')
    if np.any(v_arr < 0):
        raise ValueError('visits: negative visit counts')
    learner = TabularLearner(q_arr.shape[0], q_arr.shape[1], params)
    learner.q[:] = q_arr
    learner.visits[:] = v_arr
    return learner
