# Hyperparameters of the learning core (issue 3), read by preference_advice_ros.core.params.
# Each value says where it comes from: the paper (../shared/paper, section / equation) or the
# project's notes on where the paper is silent ("notes"; "ref" = the authors' MATLAB code).
# The dataclass defaults in core/params.py equal these values (a test compares them).

learner:
  method: q_learning    # paper sec 4: Q-learning, eq 4; 'sarsa' = SARSA(0), eq 5 (sec 3.2)
  gamma: 0.3            # paper sec 4: discount factor
  sigma: 0.9            # paper sec 4: alpha = 1 / (1 + v_t(s))^sigma
  p_min: 0.02           # paper sec 4: every action keeps probability >= 0.02
  # paper sec 4: "a modified version of tau_t(s) in (16)" keeps p >= p_min. 'modified' =
  # tau = ln((1 - n p_min)/v + n p_min) / (min Q - max Q), the authors' reference code
  # (core/IndividualLearning.m, GLIE policy); p_min = 0 gives eq 16 exactly. 'mix' = eq 16 then
  # mixed with uniform (the notes' first reading): measured 2-5x slower learning, see
  # docs/learning-rate-and-temperature.md.
  temperature: modified
  # paper sec 4: alpha = 1/(1 + v_t(s))^sigma with v_t(s) the visits to STATE s (the notes
  # agree; the paper wins). 'state_action' = per (s, a) updates as in the authors' older
  # reference code (QLearning.m exp_table(s, a)): learns several times faster here.
  alpha_visits: state
  q_init: 0.0           # paper sec 4: novices start with zero-initialised Q

preference_advice:
  delta: 2.5            # paper sec 4: coefficient of the advice reward, eq 20
  rho: 0.99             # notes (ref): relevance decay, eq 22
  epsilon: 0.05         # paper sec 4: epsilon-greedy exploration of the meta-MDP
  gamma_a: 0.3          # notes (ref): meta-MDP discount (alpha = 1 / (1 + visits))
  psi_bins: 50          # notes (ref): bins of psi_o in the meta-MDP state
  experience_bins: 50   # notes (ref): bins of 1 / v_t(s) in the meta-MDP state
  strict_confidence: true   # paper sec 3.3: psi_m > psi_o (false = the ref's >=)
  clip_similarity: false    # paper eq 21: beta may be negative (true = the ref's clip at 0)

advice_exchange:
  delta: 0.95           # notes (ref, Nunes & Oliveira): q_ep_i < delta q_ep_k
  rho: 0.95             # notes (ref): sum_a Q_i(s, a) < rho sum_a Q_k(s, a)
  cq_decay: 0.9         # notes (ref): cq <- 0.9 cq + 0.1 q_ep after each run
  bq_decay: 0.9         # notes (ref): bq <- 0.9 bq when a run does not beat it
