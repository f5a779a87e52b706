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
(`PreferenceAdvice` in advice.py lays them out; the F_* and I_* constants name the slots).
Advisers are polled lazily, in relevance order, as the paper says: an adviser whose advice
is not known yet makes the kernel undo what it changed and return the adviser's slot; the
caller asks that adviser and calls again (the kernel is a pure function of its buffers, so
the second call repeats the first's steps exactly). Local advisers (`RobotAgent`s in the
same process) are read straight from their Q tables, so the embedded runner decides in one
call.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit, types
from numba.core.extending import intrinsic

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
def policy(q: np.ndarray, tv: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
           out: np.ndarray) -> None:
    """A learner's p(s, .) from its flat float32 Q table and visit counts, into out."""
    _policy(q, tv, s, p_min, modified, fill, out, np.empty(out.shape[0]))


@njit(cache=True)
def _policy(q: np.ndarray, tv: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
            out: np.ndarray, row: np.ndarray) -> None:
    n = out.shape[0]
    for a in range(n):
        row[a] = q[s * n + a]  # float32 -> double, exactly
    filled_boltzmann(row, float(tv[s]), p_min, modified, fill, out)


@njit(cache=True)
def answer(q: np.ndarray, tv: np.ndarray, s: int, p_min: float, modified: bool, fill: float,
           p: np.ndarray, k: np.ndarray) -> float:
    """A learner's advice for s: p(s, .) and K(s) (eq 9) into p and k; returns psi(s)."""
    _policy(q, tv, s, p_min, modified, fill, p, k)  # k is the row's scratch first
    return preference_levels(p, k)


@njit(cache=True)
def own_action(lt: np.ndarray, pp: np.ndarray, s: int, u: float, out: np.ndarray) -> int:
    """A learner's p(s, .) into out (`policy`, tables as `learner_row`) and the action u picks.

    pp: the policy's parameters (p_min, modified, fill).
    """
    states = lt[L_STATES]
    q = carray(_float32_at(lt[L_Q]), (states * lt[L_N],))
    tv = carray(_uint32_at(lt[L_UPDATES] if lt[L_UPDATES] != 0 else lt[L_VISITS]), (states,))
    _policy(q, tv, s, pp[0], pp[1] != 0.0, pp[2], out, np.empty(out.shape[0]))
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


# --- the learning update (eqs 4 and 5) ------------------------------------------------------

# A learner's tables reach the kernels as one int64 row (`learner_row`): the addresses of Q
# (float32 [S * n]), of the visit counts v_t(s) and, when they exist, of the per (s, a) and per
# state update counts (uint32; 0 = none), then S, n and the rule's flags.
(L_Q, L_VISITS, L_SA, L_UPDATES, L_STATES, L_N, L_SARSA, L_EARLIER, L_COLUMNS) = range(9)
MAX_COUNT = 4294967295
# A learner's float row (`learner_floats`): gamma, alpha's exponent, then alpha for v = 0, 1,
# ... (precomputed: a power costs more than a lookup).
(P_GAMMA, P_EXPONENT, P_ALPHA) = range(3)

_uint32_np = np.uint32


@njit(cache=True)
def td_update(lt: np.ndarray, par: np.ndarray, s: int, a: int, r: float, s_next: int,
              a_next: int) -> float:
    """Eq 4 (Q-learning) or eq 5 (SARSA(0), lt[L_SARSA]) for Q(s, a); returns the new value.

    s_next < 0: terminal (the target is r alone). alpha = 1 / (1 + v)^sigma with v = v_t(s)
    counted so far; with per (s, a) counts (lt[L_SA]) v = the updates of (s, a), this one
    included, or with lt[L_EARLIER] ('rcisl') the earlier ones and exponent 1. Counts
    saturate at 2^32 - 1. Arithmetic in double, Q stored as float32.
    """
    n = lt[L_N]
    q = carray(_float32_at(lt[L_Q]), (lt[L_STATES] * n,))
    if s_next < 0:
        target = r
    else:
        j = s_next * n
        if lt[L_SARSA] != 0:
            target = r + par[P_GAMMA] * np.float64(q[j + a_next])
        else:
            hi = np.float64(q[j])
            for b in range(1, n):  # Python's max: the first of equal values
                x = np.float64(q[j + b])
                if x > hi:
                    hi = x
            target = r + par[P_GAMMA] * hi
    i = s * n + a
    alpha = learning_rate(lt, par, s, a, True)
    old = np.float64(q[i])
    q[i] = old + alpha * (target - old)
    return np.float64(q[i])


@njit(cache=True)
def learning_rate(lt: np.ndarray, par: np.ndarray, s: int, a: int, count: bool) -> float:
    """The learning rate of the update of (s, a) (`td_update`); count: count this update."""
    n = lt[L_N]
    if lt[L_SA] == 0:
        v = np.int64(carray(_uint32_at(lt[L_VISITS]), (lt[L_STATES],))[s])
    else:  # updates of (s, a): RCISL's exp_table(s, a) counts the earlier ones
        i = s * n + a
        sa = carray(_uint32_at(lt[L_SA]), (lt[L_STATES] * n,))
        v = np.int64(sa[i])
        if v < MAX_COUNT:
            if count:
                sa[i] = _uint32_np(v + 1)
            if lt[L_EARLIER] == 0:
                v += 1
    if count and lt[L_UPDATES] != 0:
        ua = carray(_uint32_at(lt[L_UPDATES]), (lt[L_STATES],))
        u = np.int64(ua[s])
        if u < MAX_COUNT:
            ua[s] = _uint32_np(u + 1)
    if v < par.shape[0] - P_ALPHA:
        return par[P_ALPHA + v]
    return (1.0 + np.float64(v)) ** -par[P_EXPONENT]


@njit(cache=True)
def learn_step(lt: np.ndarray, par: np.ndarray, s: int, a: int, r: float, state: int,
               terminal: bool) -> None:
    """A learning robot's learn phase: `td_update` of (s, a), then v_t(state) += 1.

    Unless terminal: then no bootstrap and no visit (Q-learning only: SARSA(0) waits for
    the next action and calls `td_update` itself).
    """
    td_update(lt, par, s, a, r, -1 if terminal else state, -1)
    if not terminal:
        visits = carray(_uint32_at(lt[L_VISITS]), (lt[L_STATES],))
        v = np.int64(visits[state])
        if v < MAX_COUNT:
            visits[state] = _uint32_np(v + 1)


# --- Algorithm 1 ----------------------------------------------------------------------------

# Tables reach the kernel as addresses (TABLE_COLUMNS int64s per table: the Q table's, the
# visit counts', the number of states): numba unboxes a tuple of arrays ten times slower
# than one int array, and that call overhead was most of a decision's cost. The owners keep
# the arrays alive and never reallocate them (learner.py copies checkpoints in place).
TABLE_COLUMNS = 3


def _pointer_from_address(item):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
    """A compiled cast of an int64 address to a pointer to `item`s (for numba's carray)."""

    @intrinsic
    def cast(typingctx, address):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
        sig = types.CPointer(item)(types.int64)

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]  # noqa: ANN001, ANN202
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return cast


_float32_at = _pointer_from_address(types.float32)
_uint32_at = _pointer_from_address(types.uint32)
_float64_at = _pointer_from_address(types.float64)
_int64_at = _pointer_from_address(types.int64)


@njit(cache=True)
def _table(tabs: np.ndarray, t: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Table t of `tabs` as (flat Q [S * n] float32, visit counts [S] uint32) views."""
    states = tabs[TABLE_COLUMNS * t + 2]
    return (carray(_float32_at(tabs[TABLE_COLUMNS * t]), (states * n,)),
            carray(_uint32_at(tabs[TABLE_COLUMNS * t + 1]), (states,)))


def table_addresses(q_tables: tuple, visit_tables: tuple) -> np.ndarray:
    """The `tabs` array of `preference_advice` for C-contiguous float32 Q / uint32 tables."""
    rows = []
    for q, v in zip(q_tables, visit_tables, strict=True):
        if q.dtype != np.float32 or v.dtype != np.uint32 or not (
                q.flags.c_contiguous and v.flags.c_contiguous) or q.size % v.size:
            raise ValueError('tables must be C-contiguous float32 Q and uint32 visit counts')
        rows.extend((q.ctypes.data, v.ctypes.data, v.size))
    return np.array(rows, dtype=np.int64)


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


@njit(cache=True)
def _choose(meta_q: np.ndarray, s_a: int, epsilon: float, rbuf: np.ndarray,
            iw: np.ndarray) -> int:
    """The meta-MDP's epsilon-greedy choice; greedy ties broken at random."""
    if _draw(rbuf, iw) < epsilon:
        return int(_draw(rbuf, iw) * 3)
    i = 3 * s_a
    q0 = meta_q[i]
    q1 = meta_q[i + 1]
    q2 = meta_q[i + 2]
    if q0 > q1:
        if q0 > q2:
            return 0
    elif q1 > q0:
        if q1 > q2:
            return 1
    if q2 > q0 and q2 > q1:
        return 2
    best = max(q0, max(q1, q2))
    count = (1 if q0 == best else 0) + (1 if q1 == best else 0) + (1 if q2 == best else 0)
    pick = int(_draw(rbuf, iw) * count)
    for a in range(3):
        if meta_q[i + a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 2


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
    target = reward + gamma * max(meta_q[j], max(meta_q[j + 1], meta_q[j + 2]))
    old = meta_q[i]
    meta_q[i] = old + (target - old) / (offset + n)
    return undo + 1


@njit(cache=True)
def learn_meta(fw: np.ndarray, iw: np.ndarray, s_a: int, a_a: int, reward: float,
               s_next: int) -> None:
    """One update of the meta-MDP outside a decision (tests, tools)."""
    _learn(fw, iw, s_a, a_a, reward, s_next, 0)


@njit(cache=True)
def _meta_state(psi: float, more: bool, exp_bin: int, pb: int, eb: int) -> int:
    psi_bin = int(psi * pb)
    if psi_bin >= pb:
        psi_bin = pb - 1
    return (psi_bin * 2 + (1 if more else 0)) * eb + exp_bin


@njit(cache=True)
def preference_advice(fw: np.ndarray, iw: np.ndarray, rbuf: np.ndarray, tabs: np.ndarray,
                      m: int, state: int, own: bool, r_start: int, r_end: int, tables: int,
                      fresh: bool) -> int:
    """Algorithm 1 for one step, on a mechanism's buffers; returns DONE, SHORT or a slot.

    fw and iw are the mechanism's buffers (the advisee's p_o(s) and v in fw unless `own`).
    This decision may use the numbers rbuf[r_start:r_end]. The first `tables` rows of tabs
    (`table_addresses`) are Q tables and temperature visit counts: the advisee's (when
    `own`: p_o(s) and v come from it, and the action is sampled), then one per adviser slot;
    slots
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
    iw[I_TABLES] = tables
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
        q0, v0 = _table(tabs, 0, n)
        _policy(q0, v0, state, fw[at_par], fw[at_par + 1] != 0.0, fw[at_par + 2], p_own, sp)
        fw[F_VISITS] = float(v0[state])
    v = fw[F_VISITS]
    if v < 1.0:
        v = 1.0
    psi_cur = preference_levels(p_own, k_cur)
    exp_bin = int(eb / v)
    if exp_bin >= eb:
        exp_bin = eb - 1
    s_a = _meta_state(psi_cur, True, exp_bin, pb, eb)  # optimistic: psi_m > psi_o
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
        status = _status(fw, iw, tabs, j, first_table, state, sp, sk)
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
    p_cur[:] = p_own
    psi_first = psi_cur  # eq 20's baseline with reward_baseline 'initial' (RCISL)
    psi_m = fw[at_psi + slot]
    more = psi_m > psi_cur if strict else psi_m >= psi_cur
    s_a = _meta_state(psi_cur, more, exp_bin, pb, eb)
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
            k_hat[:] = k_cur
            p_hat[:] = p_cur
            psi_hat = psi_cur
            reward = advice_reward(False, psi_base, psi_base, 1.0)
        following = -1
        if a_a != CEASE:
            while position < m:
                j = order[position]
                if iw[I_R_SHORT]:
                    return _abort(fw, iw, j, undo)
                status = _status(fw, iw, tabs, j, first_table, state, sp, sk)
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
        s_next = _meta_state(psi_hat, more, exp_bin, pb, eb)
        undo = _learn(fw, iw, s_a, a_a, reward, s_next, undo)
        k_cur[:] = k_hat
        p_cur[:] = p_hat
        psi_cur = psi_hat
        if following < 0:
            break
        s_a = s_next
        slot = following
        psi_m = psi_next
        _log(iw, slot, LOG_POLLED)
    iw[I_CHANGED] = 1
    return _finish(fw, iw, rbuf, p_cur, k_cur, p_out, undo)


# A mechanism's buffers fw and iw and its `tabs` with m advisers, as one int64 row of addresses
# and sizes (`decide_with_tables`; the mechanism keeps the arrays alive).
(B_FW, B_FW_SIZE, B_IW, B_IW_SIZE, B_TABS, B_TABS_SIZE, B_M, B_COLUMNS) = range(8)


@njit(cache=True)
def decide_with_tables(bufs: np.ndarray, rbuf: np.ndarray, state: int, r_start: int) -> int:
    """`preference_advice` for an advisee and m advisers that all have tables (one call).

    bufs: the B_* row. The numbers from rbuf[r_start] on must cover the decision (3 m + 3
    do). Returns the `outcome`.
    """
    fw = carray(_float64_at(bufs[B_FW]), (bufs[B_FW_SIZE],))
    iw = carray(_int64_at(bufs[B_IW]), (bufs[B_IW_SIZE],))
    tabs = carray(_int64_at(bufs[B_TABS]), (bufs[B_TABS_SIZE],))
    m = bufs[B_M]
    preference_advice(fw, iw, rbuf, tabs, m, state, True, r_start, rbuf.shape[0], m + 1, True)
    return outcome(iw)


@njit(cache=True)
def outcome(iw: np.ndarray) -> int:
    """A finished decision's action + 1, numbers used and advisers polled, 16 bits each."""
    return (iw[I_ACTION] + 1) | (iw[I_USED] << 16) | (iw[I_N_POLLED] << 32)


@njit(cache=True)
def _status(fw: np.ndarray, iw: np.ndarray, tabs: np.ndarray, j: int, first_table: int,
            state: int, p_m: np.ndarray, k_m: np.ndarray) -> int:
    """Adviser slot j's answer status; a local adviser's answer is computed on the spot."""
    status = iw[iw[I_AT_ANS] + j]
    if status == UNKNOWN and iw[I_TABLES] > first_table:
        n = iw[I_N]
        t = j + first_table
        par = iw[I_AT_TAB_PAR] + 3 * t
        at_k = iw[I_AT_K_ANS] + j * n
        q, v = _table(tabs, t, n)
        fw[iw[I_AT_PSI_ANS] + j] = answer(q, v, state, fw[par], fw[par + 1] != 0.0,
                                          fw[par + 2], p_m, k_m)
        fw[at_k:at_k + n] = k_m
        iw[iw[I_AT_ANS] + j] = GIVEN
        return GIVEN
    return status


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
        p_out[:] = p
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
