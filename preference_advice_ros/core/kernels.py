"""The paper's equations compiled with numba: the one implementation that runs.

Each equation of sections 3 and 4 is one small compiled function below, named with its
equation number; preference.py validates inputs and calls these, the learner calls them for
its policy and its advice, and `preference_advice` (Algorithm 1) calls them for every
decision of Preference Advice. Nothing else computes these quantities. The learning update
(eqs 4 and 5) is `td_update`, and `learn_step` is a robot's whole learn phase around it (the
update and the visit count of the state reached) in one call.

Bit for bit: numba compiles without fast-math, so every operation is the IEEE double
operation written here, in the order written (sums run left to right from the first term,
as CPython's `sum` and the unrolled n = 4 code before them did; Q values (float32) are
widened to double before any arithmetic). The trajectory pins (test/experiments/pins.py)
hold these bits.

Algorithm 1 runs in one compiled call, `preference_advice`, on a mechanism's packed buffers
(`PreferenceAdvice` in advice.py lays them out; the F_* and I_* constants name the slots);
core/algorithm1.py is its executable specification in plain Python over the same equations
(the meta-MDP's among them), and test_core_algorithm1.py holds the two to the same decisions.
Advisers are polled lazily, in relevance order, as the paper says: an adviser whose advice
is not known yet makes the kernel undo what it changed and return the adviser's slot; the
caller asks that adviser and calls again (the kernel is a pure function of its buffers, so
the second call repeats the first's steps exactly). Local advisers (`RobotAgent`s in the
same process) are read straight from their tables, which reach the kernel as arrays (one
`learner_tables` array per learner, the advisee's and its advisers' in a tuple): no kernel
sees a memory address, and every table it reads is held by its caller for the call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, TypeVar

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from numba.core.dispatcher import Dispatcher

_Kernel = TypeVar('_Kernel', bound=Callable[..., object])


class _Compiler(Protocol):
    """What `njit(...)` with options returns: a decorator that keeps the signature."""

    def __call__(self, kernel: _Kernel, /) -> Dispatcher[_Kernel]: ...


# numba's stubs list only its public options, not the private `_nrt`.
borrowing: _Compiler = njit(cache=True, _nrt=False)  # type: ignore[call-overload]
"""For the kernels Python calls at every step: they borrow their arrays for the call (the
caller holds them) and allocate none, so numba's reference counts are left out (`_nrt`):
with them each array argument costs ~70 ns to unbox and every slice two atomic updates."""

# A subnormal Q gap would make tau infinite and inf * 0 = NaN: cap it (still greedy).
TAU_MAX = 1e300
ACCEPT, SKIP, CEASE = 0, 1, 2

# --- the equations ----------------------------------------------------------------------


@njit(cache=True)
def boltzmann(row: np.ndarray, visits: float, p_min: float, modified: bool,
              out: np.ndarray) -> None:
    """Eqs 6 and 16 with section 4's floor p_min, into out (row: Q(s, .) as doubles).

    modified: the authors' temperature tau = ln((1 - n p_min) / v + n p_min) / (min Q -
    max Q); else eq 16 as it stands, mixed with the uniform distribution (preference.py's
    `boltzmann` explains both). Uniform where v <= 1 or all Q are equal.
    """
    n = row.shape[0]
    if visits > 1.0:
        hi = row[0]
        lo = row[0]
        for a in range(1, n):
            x = row[a]
            if x > hi:
                hi = x
            if x < lo:
                lo = x
        gap = hi - lo
        if gap > 0.0:
            if modified:
                tau = -math.log((1.0 - n * p_min) / visits + n * p_min) / gap
                keep = 1.0
                floor = 0.0
            else:
                tau = math.log(visits) / gap
                keep = 1.0 - n * p_min
                floor = p_min
            if tau > TAU_MAX:
                tau = TAU_MAX
            total = 0.0
            for a in range(n):
                w = math.exp(tau * (row[a] - hi))
                out[a] = w
                total += w
            scale = keep / total
            for a in range(n):
                out[a] = out[a] * scale + floor
            return
    for a in range(n):
        out[a] = 1.0 / n


@njit(cache=True)
def filled_boltzmann(row: np.ndarray, visits: float, p_min: float, modified: bool,
                     fill: float, out: np.ndarray) -> None:
    """`boltzmann` with untried (zero) Q values set to fill * sum Q first (RCISL Policy)."""
    n = row.shape[0]
    if fill != 0.0:
        total = 0.0
        zero = False
        for a in range(n):
            total += row[a]
            if row[a] == 0.0:
                zero = True
        if total == 0.0:
            for a in range(n):
                out[a] = 1.0 / n
            return
        if zero:
            value = fill * total
            for a in range(n):
                if row[a] == 0.0:
                    row[a] = value
    boltzmann(row, visits, p_min, modified, out)


@njit(cache=True)
def confidence(p: np.ndarray) -> float:
    """Eq 19: psi = sqrt(||p - eps||^2 / (1 - eps)), at most 1."""
    n = p.shape[0]
    eps = 1.0 / n
    total = 0.0
    for a in range(n):
        d = p[a] - eps
        total += d * d
    psi = math.sqrt(total * (n / (n - 1)))  # 1 / (1 - eps) = n / (n - 1)
    return psi if psi < 1.0 else 1.0


@njit(cache=True)
def preference_levels(p: np.ndarray, out: np.ndarray) -> float:
    """Eq 9, k(a) = sign(d) d^2 with d = p(a) - eps, into out; returns eq 19's psi of p."""
    n = p.shape[0]
    eps = 1.0 / n
    for a in range(n):
        d = p[a] - eps
        out[a] = d * abs(d)
    return confidence(p)


@njit(cache=True)
def influence(k_o: np.ndarray, visits: float) -> float:
    """Eq 17: lambda = (eps / v - 1)^2 + k_o(a_min) / eps^2, clamped at 0 (notes)."""
    n = k_o.shape[0]
    eps = 1.0 / n
    k_min = k_o[0]
    for a in range(1, n):
        if k_o[a] < k_min:
            k_min = k_o[a]
    lam = (eps / visits - 1.0) ** 2 + k_min * (1.0 / (eps * eps))
    if lam < 0.0:
        lam = 0.0
    return lam


@njit(cache=True)
def combine(k_o: np.ndarray, k_m: np.ndarray, lam: float, out: np.ndarray) -> None:
    """Eq 10: k_hat(a) = k_o(a) + lambda k_m(a), into out."""
    for a in range(k_o.shape[0]):
        out[a] = k_o[a] + lam * k_m[a]


@njit(cache=True)
def advised_probabilities(k_hat: np.ndarray, flatten: bool, out: np.ndarray) -> float:
    """Eq 11 into out (numerators below 0 clamped); returns the sum of the numerators.

    flatten: the authors' code's form, eps + sign(k) sqrt((1 - eps) |k|). A zero sum
    leaves out undefined (the caller checks it).
    """
    n = k_hat.shape[0]
    eps = 1.0 / n
    root = math.sqrt(1.0 - eps) if flatten else 1.0
    total = 0.0
    for a in range(n):
        k = k_hat[a]
        x = eps + root * math.sqrt(k) if k >= 0.0 else eps - root * math.sqrt(-k)
        if x < 0.0:
            x = 0.0
        out[a] = x
        total += x
    if total > 0.0:
        scale = 1.0 / total
        for a in range(n):
            out[a] = out[a] * scale
    return total


@njit(cache=True)
def level_confidence(k: np.ndarray) -> float:
    """The confidence straight from preference levels, sqrt(sum |k| / (1 - eps)) (RCISL)."""
    n = k.shape[0]
    total = 0.0
    for a in range(n):
        total += abs(k[a])
    return math.sqrt(total * n / (n - 1))


@njit(cache=True)
def similarity(k_m: np.ndarray, k_o: np.ndarray, clip: bool) -> float:
    """Eq 21: the cosine of K_m and K_o (0 when either is zero), in [-1, 1].

    clip: both unit vectors clipped at 0 first, as the authors' code does: in [0, 1].
    """
    n = k_m.shape[0]
    dot = 0.0
    mm = 0.0
    oo = 0.0
    for a in range(n):
        x = k_m[a]
        y = k_o[a]
        if not clip or (x > 0.0 and y > 0.0):
            dot += x * y
        mm += x * x
        oo += y * y
    if clip and (mm == 0.0 or oo == 0.0):
        return 0.0
    norm = math.sqrt(mm * oo)
    if norm == 0.0:
        return 0.0
    beta = dot / norm
    if beta > 1.0:
        return 1.0
    return -1.0 if beta < -1.0 else beta


@njit(cache=True)
def relevance(omega: float, beta: float, rho: float) -> float:
    """Eq 22: omega <- rho omega + (1 - rho) beta."""
    return rho * omega + (1.0 - rho) * beta


@njit(cache=True)
def advice_reward(accepted: bool, psi_o: float, psi_hat: float, delta: float) -> float:
    """Eq 20: (1 + delta (psi_hat - psi_o))^2 when accepted, else (1 + psi_o)^2."""
    if accepted:
        return (1.0 + delta * (psi_hat - psi_o)) ** 2
    return (1.0 + psi_o) ** 2


@njit(cache=True)
def policy(t: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
           out: np.ndarray) -> None:
    """A learner's p(s, .) (eqs 6, 16) from its tables t (`learner_tables`), into out."""
    _policy(t, s, p_min, modified, fill, out, np.empty(out.shape[0]))


@njit(cache=True)
def _policy(t: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
            out: np.ndarray, row: np.ndarray) -> None:
    q_values(t, s, row)
    filled_boltzmann(row, temperature_visit_count(t, s), p_min, modified, fill, out)


@borrowing
def answer(t: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
           p: np.ndarray, k: np.ndarray) -> float:
    """A learner's advice for s: p(s, .) and K(s) (eq 9) into p and k; returns psi(s)."""
    _policy(t, s, p_min, modified, fill, p, k)  # k is the row's scratch first
    return preference_levels(p, k)


@borrowing
def own_action(t: np.ndarray, pp: np.ndarray, s: int, u: float, out: np.ndarray,
               row: np.ndarray) -> int:
    """A learner's p(s, .) (`policy`) into out and the action u picks (row: scratch).

    t: the learner's `learner_tables`; pp: its policy's parameters (p_min, modified, fill).
    """
    _policy(t, s, pp[0], pp[1] != 0.0, pp[2], out, row)
    return sample(out, u)


@njit(cache=True)
def sample(p: np.ndarray, u: float) -> int:
    """The action whose cumulative probability first exceeds u (the last one otherwise)."""
    total = 0.0
    for a in range(p.shape[0]):
        total += p[a]
        if u < total:
            return a
    return p.shape[0] - 1


# --- a learner's tables -------------------------------------------------------------------

# A learner keeps its tables in one uint32 array (`learner_tables`), so that one argument
# carries them into a kernel: a header (these slots), then Q (float32 bits, [S * n]), the
# visit counts v_t(s) [S] and, when the rule keeps them, the per (s, a) and per state update
# counts (their offsets; 0 = none). The learner's numpy arrays are views of it.
(T_STATES, T_ACTIONS, T_VISITS, T_SA, T_UPDATES, T_SARSA, T_EARLIER) = range(7)
T_HEADER = 8
MAX_COUNT = 4294967295
# A learner's float row (`learner_floats`): gamma, alpha's exponent, then alpha for v = 0, 1,
# ... (precomputed: a power costs more than a lookup).
(P_GAMMA, P_EXPONENT, P_ALPHA) = range(3)

_uint32_np = np.uint32


def learner_tables(n_states: int, n_actions: int, state_action: bool, updates: bool,
                   sarsa: bool, earlier: bool) -> np.ndarray:
    """A zeroed tables array (header filled) for S states and n actions (see T_*)."""
    size = T_HEADER + n_states * n_actions + n_states
    header = np.zeros(T_HEADER, dtype=np.int64)
    header[T_STATES], header[T_ACTIONS] = n_states, n_actions
    header[T_VISITS] = T_HEADER + n_states * n_actions
    if state_action:
        header[T_SA], size = size, size + n_states * n_actions
    if updates:
        header[T_UPDATES], size = size, size + n_states
    header[T_SARSA], header[T_EARLIER] = sarsa, earlier
    if size >= MAX_COUNT:
        raise ValueError(f'tables of {n_states} x {n_actions} are too large')
    tables = np.zeros(size, dtype=np.uint32)
    tables[:T_HEADER] = header
    return tables


@njit(cache=True)
def _field(t: np.ndarray, slot: int) -> int:
    # uint32 arithmetic would widen mixed sums to float. The ignores here and in `count`
    # and `learning_rate`: numba's int64 is the annotated int (Python receives an int).
    return np.int64(t[slot])  # type: ignore[return-value]


# Where each count is in t (and Q in t.view(np.float32)): indices, not views, as the kernels
# Python calls keep no reference counts (`borrowing`) and so return no arrays.


@njit(cache=True)
def q_index(t: np.ndarray, s: int, a: int) -> int:
    """Q(s, a) is t.view(np.float32)[q_index(t, s, a)]."""
    return T_HEADER + s * _field(t, T_ACTIONS) + a


@njit(cache=True)
def visits_index(t: np.ndarray, s: int) -> int:
    """v_t(s), the visits counted in the learn phase, is t[visits_index(t, s)]."""
    return _field(t, T_VISITS) + s


@njit(cache=True)
def temperature_index(t: np.ndarray, s: int) -> int:
    """The v_t(s) of the temperature, eq 17 and the meta state: the updates when counted."""
    return _field(t, T_UPDATES) + s if t[T_UPDATES] != 0 else visits_index(t, s)


@njit(cache=True)
def q_values(t: np.ndarray, s: int, out: np.ndarray) -> None:
    """Q(s, .) into out, widened to double (exactly)."""
    q = t.view(np.float32)
    at = q_index(t, s, 0)
    for a in range(out.shape[0]):
        out[a] = q[at + a]


@njit(cache=True)
def temperature_visit_count(t: np.ndarray, s: int) -> float:
    """The temperature's v_t(s) as a double."""
    return float(t[temperature_index(t, s)])


@njit(cache=True)
def count(t: np.ndarray, i: int) -> int:
    """Visit saturation: t[i] += 1 unless it is 2^32 - 1; returns the count before."""
    v = np.int64(t[i])
    if v < MAX_COUNT:
        t[i] = _uint32_np(v + 1)
    return v  # type: ignore[return-value]


# --- the learning update (eqs 4 and 5) ------------------------------------------------------


@borrowing
def td_update(t: np.ndarray, par: np.ndarray, s: int, a: int, r: float, s_next: int,
              a_next: int) -> float:
    """Eq 4 (Q-learning) or eq 5 (SARSA(0), t[T_SARSA]) for Q(s, a); returns the new value.

    s_next < 0: terminal (the target is r alone). alpha = 1 / (1 + v)^sigma with v = v_t(s)
    counted so far; with per (s, a) counts (t[T_SA]) v = the updates of (s, a), this one
    included, or with t[T_EARLIER] ('rcisl') the earlier ones and exponent 1. Counts
    saturate at 2^32 - 1. Arithmetic in double, Q stored as float32.
    """
    n = _field(t, T_ACTIONS)
    q = t.view(np.float32)
    if s_next < 0:
        target = r
    else:
        j = q_index(t, s_next, 0)
        if t[T_SARSA] != 0:
            target = r + par[P_GAMMA] * np.float64(q[j + a_next])
        else:
            hi = np.float64(q[j])
            for b in range(1, n):  # Python's max: the first of equal values
                x = np.float64(q[j + b])
                if x > hi:
                    hi = x
            target = r + par[P_GAMMA] * hi
    i = q_index(t, s, a)
    alpha = learning_rate(t, par, s, a, True)
    old = np.float64(q[i])
    q[i] = old + alpha * (target - old)
    return np.float64(q[i])


@borrowing
def learning_rate(t: np.ndarray, par: np.ndarray, s: int, a: int, count_it: bool) -> float:
    """The learning rate of the update of (s, a) (`td_update`); count_it: count this update."""
    if t[T_SA] == 0:
        v = np.int64(t[visits_index(t, s)])
    else:  # updates of (s, a): RCISL's exp_table(s, a) counts the earlier ones
        i = _field(t, T_SA) + s * _field(t, T_ACTIONS) + a
        v = count(t, i) if count_it else np.int64(t[i])  # type: ignore[assignment]
        if v < MAX_COUNT and t[T_EARLIER] == 0:
            v += 1
    if count_it and t[T_UPDATES] != 0:
        count(t, temperature_index(t, s))
    if v < par.shape[0] - P_ALPHA:
        return par[P_ALPHA + v]
    return (1.0 + np.float64(v)) ** -par[P_EXPONENT]


@borrowing
def learn_step(t: np.ndarray, par: np.ndarray, s: int, a: int, r: float, state: int,
               terminal: bool) -> None:
    """A learning robot's learn phase: `td_update` of (s, a), then v_t(state) += 1.

    Unless terminal: then no bootstrap and no visit (Q-learning only: SARSA(0) waits for
    the next action and calls `td_update` itself).
    """
    td_update(t, par, s, a, r, -1 if terminal else state, -1)
    if not terminal:
        count(t, visits_index(t, state))


# --- Algorithm 1 ----------------------------------------------------------------------------

# Float buffer `fw`: parameters, then the blocks whose offsets the int buffer holds.
(F_EPSILON, F_GAMMA, F_DELTA, F_RHO, F_VISITS, F_HEADER) = range(6)
# Int buffer `iw`: parameters, inputs, outputs, then block offsets.
(I_N, I_PSI_BINS, I_EXP_BINS, I_STRICT, I_FLATTEN, I_META_OFFSET, I_INITIAL_BASELINE,
 I_K_HAT_PSI, I_CLIP, I_M, I_STATE, I_OWN_TABLE, I_SAMPLE, I_R_START, I_R_END,
 I_STATUS, I_USED, I_ACTION, I_N_LOG, I_CHANGED,
 I_AT_P, I_AT_P_OUT, I_AT_K_ANS, I_AT_PSI_ANS, I_AT_OMEGA, I_AT_TAB_PAR, I_AT_META_Q,
 I_AT_ANS, I_AT_LOG, I_AT_META_N, I_AT_UNDO, I_AT_UNDO_F, I_TABLES, I_R_SHORT,
 I_AT_TRACE, I_AT_TRACE_R, I_N_UPDATES, I_AT_SCRATCH, I_AT_ORDER, I_N_POLLED, I_N_ACCEPTED,
 I_AT_POLLED, I_REQUESTED_STEPS, I_ACCEPTED_STEPS, I_POLLS, I_ACCEPTS, I_HEADER) = range(47)
# I_REQUESTED_STEPS ... I_ACCEPTS: the mechanism's per-run counters, counted by `_finish`.
SCRATCH_VECTORS = 8
"""Vectors of n doubles in fw's scratch block (then 2 m doubles: keys, draws)."""
# Advice status per adviser slot (iw[I_AT_ANS + j]).
UNKNOWN, GIVEN, UNAVAILABLE = 0, 1, 2
# Log entries (iw[I_AT_LOG + i]) are slot * 4 + one of these, in polling order.
LOG_POLLED, LOG_ACCEPTED, LOG_UNAVAILABLE = 1, 2, 3
DONE = -1
SHORT = -2
"""Returned when the draws given ran out: nothing changed; call again with more."""


@njit(cache=True)
def _draw(rbuf: np.ndarray, iw: np.ndarray) -> float:
    i = iw[I_R_START] + iw[I_USED]
    iw[I_USED] += 1
    if i >= iw[I_R_END]:
        iw[I_R_SHORT] = 1  # the caller undoes this call and gives more numbers
        return 0.0
    return rbuf[i]


# --- the meta-MDP (section 3.3) --------------------------------------------------------


@njit(cache=True)
def experience_bin(visits: float, bins: int) -> int:
    """The experience element gamma = 1 / v_t(s) of the meta state, one of `bins` (v >= 1)."""
    b = int(bins / visits)
    return b if b < bins else bins - 1


@njit(cache=True)
def meta_state(psi_o: float, more: bool, exp_bin: int, psi_bins: int, exp_bins: int) -> int:
    """The index of s_A = (psi_o bin, psi_m > psi_o, 1 / v bin)."""
    psi_bin = int(psi_o * psi_bins)
    if psi_bin >= psi_bins:
        psi_bin = psi_bins - 1
    return (psi_bin * 2 + (1 if more else 0)) * exp_bins + exp_bin


@njit(cache=True)
def random_meta_action(u: float) -> int:
    """The epsilon-greedy policy's random action: accept, skip or cease, uniformly."""
    return int(u * 3)


@njit(cache=True)
def greedy_meta_action(q0: float, q1: float, q2: float) -> int:
    """The action of the one highest Q_A(s_A, .), or -1 when the highest is tied."""
    if q0 > q1:
        if q0 > q2:
            return 0
    elif q1 > q0:
        if q1 > q2:
            return 1
    if q2 > q0 and q2 > q1:
        return 2
    return -1


@njit(cache=True)
def tied_meta_action(q0: float, q1: float, q2: float, u: float) -> int:
    """One of the actions tied for the highest Q_A(s_A, .), picked uniformly by u."""
    best = max(q0, max(q1, q2))
    count = (1 if q0 == best else 0) + (1 if q1 == best else 0) + (1 if q2 == best else 0)
    pick = int(u * count)
    for a, q in enumerate((q0, q1, q2)):
        if q == best:
            if pick == 0:
                return a
            pick -= 1
    return 2


@njit(cache=True)
def meta_q_learning(old: float, reward: float, gamma: float, best_next: float,
                    updates: int) -> float:
    """Eq 4 for the meta-MDP with alpha = 1 / `updates`: old + alpha (r + gamma max - old)."""
    target = reward + gamma * best_next
    return old + (target - old) / updates


@njit(cache=True)
def _choose(meta_q: np.ndarray, s_a: int, epsilon: float, rbuf: np.ndarray,
            iw: np.ndarray) -> int:
    """The meta-MDP's epsilon-greedy choice; greedy ties broken at random."""
    if _draw(rbuf, iw) < epsilon:
        return random_meta_action(_draw(rbuf, iw))
    i = 3 * s_a
    a = greedy_meta_action(meta_q[i], meta_q[i + 1], meta_q[i + 2])
    if a >= 0:
        return a
    return tied_meta_action(meta_q[i], meta_q[i + 1], meta_q[i + 2], _draw(rbuf, iw))


@njit(cache=True)
def _learn(fw: np.ndarray, iw: np.ndarray, s_a: int, a_a: int, reward: float,
           s_next: int, undo: int) -> int:
    """Q-learning of the meta-MDP, alpha = 1 / (offset + earlier updates); logs for undo."""
    meta_q = fw[iw[I_AT_META_Q]:]
    meta_n = iw[iw[I_AT_META_N]:]
    gamma = fw[F_GAMMA]
    offset = iw[I_META_OFFSET]
    i = 3 * s_a + a_a
    iw[iw[I_AT_UNDO] + undo] = i
    fw[iw[I_AT_UNDO_F] + undo] = meta_q[i]
    trace = iw[I_AT_TRACE] + 3 * undo  # what was learnt, for inspection (`meta_updates`)
    iw[trace] = s_a
    iw[trace + 1] = a_a
    iw[trace + 2] = s_next
    fw[iw[I_AT_TRACE_R] + undo] = reward
    n = meta_n[i]
    meta_n[i] = n + 1
    j = 3 * s_next
    best_next = max(meta_q[j], max(meta_q[j + 1], meta_q[j + 2]))
    meta_q[i] = meta_q_learning(meta_q[i], reward, gamma, best_next, offset + n)
    return undo + 1


@njit(cache=True)
def learn_meta(fw: np.ndarray, iw: np.ndarray, s_a: int, a_a: int, reward: float,
               s_next: int) -> None:
    """One update of the meta-MDP outside a decision (tests, tools)."""
    _learn(fw, iw, s_a, a_a, reward, s_next, 0)


@njit(cache=True)
def preference_advice(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray,
                      tables: tuple[np.ndarray, ...], m: int, state: int, own: bool,
                      r_start: int, r_end: int, n_tables: int, fresh: bool) -> int:
    """Algorithm 1 for one step, on a mechanism's buffers; returns DONE, SHORT or a slot.

    fw and iw are the mechanism's buffers (the advisee's p_o(s) and v in fw unless `own`).
    This decision may use the numbers rbuf[r_start:r_end]. The first `n_tables` of `tables`
    (a tuple of `learner_tables` arrays) are learners' tables: the advisee's (when `own`:
    p_o(s) and v come from it, and the action is sampled), then one per adviser slot; slots
    without a table are asked for. m: advisers (slots 0..m-1); state: the advisee's s;
    fresh: a new decision (no answer known yet), not a call again after a return.

    Returning a slot j >= 0 means: adviser j's answer is needed; nothing was changed and
    nothing drawn (the caller stores it in fw, marks iw[I_AT_ANS + j], and calls again).
    SHORT: the numbers ran out; nothing was changed (call again with more).
    """
    iw[I_M] = m
    iw[I_STATE] = state
    iw[I_OWN_TABLE] = own
    iw[I_SAMPLE] = own
    iw[I_R_START] = r_start
    iw[I_R_END] = r_end
    iw[I_TABLES] = n_tables
    iw[I_ACTION] = -1
    if fresh:
        at = iw[I_AT_ANS]
        iw[at:at + m] = UNKNOWN
    n = iw[I_N]
    pb = iw[I_PSI_BINS]
    eb = iw[I_EXP_BINS]
    strict = iw[I_STRICT] != 0
    at_k = iw[I_AT_K_ANS]
    at_psi = iw[I_AT_PSI_ANS]
    at_omega = iw[I_AT_OMEGA]
    at_log = iw[I_AT_LOG]
    at_par = iw[I_AT_TAB_PAR]
    meta_q = fw[iw[I_AT_META_Q]:]
    epsilon = fw[F_EPSILON]
    first_table = 1 if own else 0
    undo = 0
    iw[I_R_SHORT] = 0
    iw[I_USED] = 0
    iw[I_N_LOG] = 0
    iw[I_CHANGED] = 0
    p_own = fw[iw[I_AT_P]:iw[I_AT_P] + n]
    p_out = fw[iw[I_AT_P_OUT]:iw[I_AT_P_OUT] + n]
    at_s = iw[I_AT_SCRATCH]
    k_cur = fw[at_s:at_s + n]
    sp = fw[at_s + n:at_s + 2 * n]  # scratch of local advisers' answers
    sk = fw[at_s + 2 * n:at_s + 3 * n]
    p_cur = fw[at_s + 3 * n:at_s + 4 * n]
    k_hat = fw[at_s + 4 * n:at_s + 5 * n]
    p_hat = fw[at_s + 5 * n:at_s + 6 * n]
    keys = fw[at_s + SCRATCH_VECTORS * n:at_s + SCRATCH_VECTORS * n + m]
    draws = fw[at_s + SCRATCH_VECTORS * n + m:at_s + SCRATCH_VECTORS * n + 2 * m]
    order = iw[iw[I_AT_ORDER]:iw[I_AT_ORDER] + m]
    if own:
        t0 = tables[0]
        _policy(t0, state, fw[at_par], fw[at_par + 1] != 0.0, fw[at_par + 2], p_own, sp)
        fw[F_VISITS] = temperature_visit_count(t0, state)
    v = fw[F_VISITS]
    if v < 1.0:
        v = 1.0
    psi_cur = preference_levels(p_own, k_cur)
    exp_bin = experience_bin(v, eb)
    s_a = meta_state(psi_cur, True, exp_bin, pb, eb)  # optimistic: psi_m > psi_o
    if _choose(meta_q, s_a, epsilon, rbuf, iw) == CEASE:
        if iw[I_R_SHORT]:
            return _abort(fw, iw, 0, 0)
        _learn(fw, iw, s_a, CEASE, advice_reward(False, psi_cur, psi_cur, 1.0), s_a, 0)
        return _finish(fw, iw, rbuf, p_own, k_cur, p_out, 1)
    # Descending relevance; ties broken with the advisee's generator.
    for j in range(m):
        order[j] = j
        keys[j] = -fw[at_omega + j]
    ties = False
    for j in range(m):
        for i in range(j):
            if keys[i] == keys[j]:
                ties = True
    draws[:] = 0.0
    if ties and m > 1:
        for j in range(m):
            draws[j] = _draw(rbuf, iw)
    for j in range(1, m):  # insertion sort by (key, draw, index): stable
        x = order[j]
        i = j - 1
        while i >= 0 and (keys[order[i]] > keys[x] or (
                keys[order[i]] == keys[x] and draws[order[i]] > draws[x])):
            order[i + 1] = order[i]
            i -= 1
        order[i + 1] = x
    position = 0
    slot = -1
    while position < m:  # the first available adviser
        j = order[position]
        position += 1
        if iw[I_R_SHORT]:
            return _abort(fw, iw, j, undo)
        status = _status(fw, iw, tables, j, first_table, state, sp, sk)
        if status == UNKNOWN:
            return _abort(fw, iw, j, undo)
        if status == UNAVAILABLE:
            _log(iw, j, LOG_UNAVAILABLE)
            continue
        slot = j
        break
    if slot < 0:
        return _finish(fw, iw, rbuf, p_own, k_cur, p_out, undo)
    _log(iw, slot, LOG_POLLED)
    _copy(p_own, p_cur)
    psi_first = psi_cur  # eq 20's baseline with reward_baseline 'initial' (RCISL)
    psi_m = fw[at_psi + slot]
    more = psi_m > psi_cur if strict else psi_m >= psi_cur
    s_a = meta_state(psi_cur, more, exp_bin, pb, eb)
    while True:
        a_a = _choose(meta_q, s_a, epsilon, rbuf, iw)
        k_m = fw[at_k + slot * n:at_k + slot * n + n]
        beta = similarity(k_m, k_cur, iw[I_CLIP] != 0)
        fw[at_omega + slot] = relevance(fw[at_omega + slot], beta, fw[F_RHO])
        psi_base = psi_first if iw[I_INITIAL_BASELINE] != 0 else psi_cur
        if a_a == ACCEPT:
            combine(k_cur, k_m, influence(k_cur, v), k_hat)
            advised_probabilities(k_hat, False, p_hat)
            psi_hat = confidence(p_hat)
            if iw[I_K_HAT_PSI] != 0:
                psi_hat = level_confidence(k_hat)
            reward = advice_reward(True, psi_base, psi_hat, fw[F_DELTA])
            iw[at_log + iw[I_N_LOG] - 1] = slot * 4 + LOG_ACCEPTED
        else:
            _copy(k_cur, k_hat)
            _copy(p_cur, p_hat)
            psi_hat = psi_cur
            reward = advice_reward(False, psi_base, psi_base, 1.0)
        following = -1
        if a_a != CEASE:
            while position < m:
                j = order[position]
                if iw[I_R_SHORT]:
                    return _abort(fw, iw, j, undo)
                status = _status(fw, iw, tables, j, first_table, state, sp, sk)
                if status == UNKNOWN:
                    return _abort(fw, iw, j, undo)
                position += 1
                if status == UNAVAILABLE:
                    _log(iw, j, LOG_UNAVAILABLE)
                    continue
                following = j
                break
        psi_next = fw[at_psi + following] if following >= 0 else psi_m
        more = psi_next > psi_hat if strict else psi_next >= psi_hat
        s_next = meta_state(psi_hat, more, exp_bin, pb, eb)
        undo = _learn(fw, iw, s_a, a_a, reward, s_next, undo)
        _copy(k_hat, k_cur)
        _copy(p_hat, p_cur)
        psi_cur = psi_hat
        if following < 0:
            break
        s_a = s_next
        slot = following
        psi_m = psi_next
        _log(iw, slot, LOG_POLLED)
    iw[I_CHANGED] = 1
    return _finish(fw, iw, rbuf, p_cur, k_cur, p_out, undo)


# numba unboxes an array argument in ~10 ns but a tuple of arrays in ~50 ns per array and
# more, and every argument costs ~35 ns to dispatch: so the tables are arguments, four (a
# team of four) or six of them (the unused ones `NO_TABLE`), or a tuple beyond.
NO_TABLE = np.zeros(T_HEADER, dtype=np.uint32)


@borrowing
def decide_with_tables(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray, state: int,
                       r_start: int, m: int, t0: np.ndarray, t1: np.ndarray, t2: np.ndarray,
                       t3: np.ndarray) -> int:
    """`preference_advice` for an advisee and m <= 3 advisers that all have tables (one call).

    t0: the advisee's `learner_tables`; t1 ... tm: the advisers' (the others `NO_TABLE`).
    The numbers from rbuf[r_start] on must cover the decision (3 m + 3 do). Returns the
    `outcome`.
    """
    preference_advice(fw, iw, rbuf, (t0, t1, t2, t3), m, state, True, r_start,
                      rbuf.shape[0], m + 1, True)
    return outcome(iw)


@borrowing
def decide_with_six_tables(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray, state: int,
                           r_start: int, m: int, t0: np.ndarray, t1: np.ndarray,
                           t2: np.ndarray, t3: np.ndarray, t4: np.ndarray,
                           t5: np.ndarray) -> int:
    """`decide_with_tables` for m <= 5 advisers (t1 ... t5)."""
    preference_advice(fw, iw, rbuf, (t0, t1, t2, t3, t4, t5), m, state, True, r_start,
                      rbuf.shape[0], m + 1, True)
    return outcome(iw)


@borrowing
def decide_with_table_tuple(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray, state: int,
                            r_start: int, tables: tuple[np.ndarray, ...]) -> int:
    """`decide_with_tables` for any number of advisers: tables[0] the advisee's, then theirs."""
    m = len(tables) - 1
    preference_advice(fw, iw, rbuf, tables, m, state, True, r_start, rbuf.shape[0], m + 1,
                      True)
    return outcome(iw)


@njit(cache=True)
def outcome(iw: np.ndarray) -> int:
    """A finished decision's action + 1, numbers used and advisers polled, 16 bits each."""
    return (iw[I_ACTION] + 1) | (iw[I_USED] << 16) | (iw[I_N_POLLED] << 32)


@njit(cache=True)
def _status(fw: np.ndarray, iw: np.ndarray, tables: tuple[np.ndarray, ...], j: int,
            first_table: int, state: int, p_m: np.ndarray, k_m: np.ndarray) -> int:
    """Adviser slot j's answer status; a local adviser's answer is computed on the spot."""
    status = iw[iw[I_AT_ANS] + j]
    if status == UNKNOWN and iw[I_TABLES] > first_table:
        n = iw[I_N]
        t = j + first_table
        par = iw[I_AT_TAB_PAR] + 3 * t
        at_k = iw[I_AT_K_ANS] + j * n
        fw[iw[I_AT_PSI_ANS] + j] = answer(tables[t], state, fw[par], fw[par + 1] != 0.0,
                                          fw[par + 2], p_m, k_m)
        _copy(k_m, fw[at_k:at_k + n])
        iw[iw[I_AT_ANS] + j] = GIVEN
        return GIVEN
    return status


@njit(cache=True)
def _copy(source: np.ndarray, target: np.ndarray) -> None:
    """target[:] = source, element by element (numba's slice copy needs reference counts)."""
    for i in range(source.shape[0]):
        target[i] = source[i]


@njit(cache=True)
def _log(iw: np.ndarray, slot: int, kind: int) -> None:
    iw[iw[I_AT_LOG] + iw[I_N_LOG]] = slot * 4 + kind
    iw[I_N_LOG] += 1


@njit(cache=True)
def _abort(fw: np.ndarray, iw: np.ndarray, slot: int, undo: int) -> int:
    """Undo the meta updates of this call (newest first) and ask for adviser `slot`."""
    meta_q = fw[iw[I_AT_META_Q]:]
    meta_n = iw[iw[I_AT_META_N]:]
    for u in range(undo - 1, -1, -1):
        i = iw[iw[I_AT_UNDO] + u]
        meta_n[i] -= 1
        meta_q[i] = fw[iw[I_AT_UNDO_F] + u]
    iw[I_USED] = 0
    iw[I_N_LOG] = 0
    if iw[I_R_SHORT]:
        slot = SHORT
    iw[I_STATUS] = slot
    return slot


@njit(cache=True)
def _finish(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray, p: np.ndarray, k: np.ndarray,
            p_out: np.ndarray, undo: int) -> int:
    if iw[I_R_SHORT]:
        return _abort(fw, iw, 0, undo)
    iw[I_N_UPDATES] = undo
    polled = 0
    accepted = 0
    at_polled = iw[I_AT_POLLED]
    for i in range(iw[I_N_LOG]):  # the advisers polled, in polling order
        entry = iw[iw[I_AT_LOG] + i]
        kind = entry & 3
        if kind != LOG_UNAVAILABLE:
            iw[at_polled + polled] = entry >> 2
            polled += 1
            if kind == LOG_ACCEPTED:
                accepted += 1
    iw[I_N_POLLED] = polled
    iw[I_N_ACCEPTED] = accepted
    if iw[I_FLATTEN] != 0:
        advised_probabilities(k, True, p_out)
        iw[I_CHANGED] = 1
    else:
        _copy(p, p_out)
    if iw[I_SAMPLE] != 0:
        u = _draw(rbuf, iw)
        if iw[I_R_SHORT]:
            return _abort(fw, iw, 0, undo)
        iw[I_ACTION] = sample(p_out, u)
    if polled:  # counted once the decision is sure to stand
        iw[I_REQUESTED_STEPS] += 1
        iw[I_POLLS] += polled
        if accepted:
            iw[I_ACCEPTED_STEPS] += 1
            iw[I_ACCEPTS] += accepted
    iw[I_STATUS] = DONE
    return DONE
