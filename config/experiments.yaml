# The paper's five experiments (sections 4.1-4.5, results in section 5), read by
# preference_advice_ros.experiments.settings. Each value says where it comes from: the paper
# (../shared/paper, section), the project's notes on where the paper is silent ("notes"), or
# a project choice ("project", with the reason).

suite:
  seed: 20240101        # project: the default experiment seed; every other seed derives from it
  trials: 15            # paper sec 5: "Each experiment is repeated 15 times"
  max_iterations: 4000  # paper sec 4/5: a run ends after 4,000 iterations
  runs_team: 200        # paper sec 5: 200 runs when four robots are used (exps 1, 2, 5)
  runs_single: 100      # paper sec 5: 100 runs when one robot is used (exps 3, 4)
  expert_runs: [10, 50, 100]  # paper sec 4.3-4.5: experts trained for 10, 50 and 100 runs
  # Experts (paper sec 4: trained alone, without advice, frozen while advising) are trained
  # once per trial and cached under DIR/experts/: trial t of exps 3, 4 and 5 uses the experts
  # of training t, and the 10/50/100-run experts are snapshots of one training.
  # project: per trial rather than one set per experiment seed, so that the 15 trials are
  # independent replicates of the whole experiment (a claim such as "the 100-run expert
  # becomes the most relevant" is then tested over 15 independently trained experts, not one
  # lucky or unlucky expert). It costs 15 x 4 single-robot trainings of 100 runs, about 5 %
  # of the suite's robot-steps (measured: ~0.64 M of ~12 M per trial), and the trainings run
  # in parallel like the trials.
  # 'seed' = one set of experts per experiment seed, shared by every trial (15x cheaper).
  experts_per: trial
  # project: conditions the paper says are identical are computed once and shared:
  # exp 5's "peer only advice (identical to experiment 1)" and its no-advice baseline are
  # exp 1's preference_advice and no_advice trials; exp 4's no-advice baseline (Fig. 11) is
  # exp 3's. false = every experiment computes its own (about 25 % more robot-steps).
  share_identical_conditions: true

statistics:
  moving_average: 10    # paper sec 5: "a 10 point moving average (averaged over 10 runs)"
  # project: the paper does not say how the window is placed; 'trailing' = the mean of runs
  # r-9..r (fewer at the start, so run 1 is run 1's value), 'centered' = runs r-4..r+5.
  moving_average_mode: trailing
  transient_runs: 50    # paper sec 5: "the transient stage ... the first 50 runs"
  final_runs: 50        # project: the converged stage = the last 50 runs (151-200 or 51-100)
  alpha: 0.05           # project: significance level of every claim's test
  confidence: 0.95      # project: shaded bands = 95 % confidence interval of the mean (t)

# How a claim ends (experiments/claims.py): supported (the test in the claimed direction at
# statistics.alpha), contradicted (the 95 % interval of the effect rules out every effect of
# interest in the claimed direction, or for "no difference" claims shows one), or
# inconclusive. Read by preference_advice_ros.experiments.claims and transfer.
stats:
  # The smallest effect of interest of each kind of claim, relative to the reference
  # condition's (or adviser's, or stage's) mean: a "fewer"/"more" claim is contradicted when
  # its interval excludes a change this large in the claimed direction; a "no difference"
  # claim is supported by two one-sided tests at +- this change.
  smallest_effect:
    # project: 10 % of the reference's mean: the effect size the divergence study was sized
    # to separate (its intervals' half-widths are 3-10 %, docs/results/README.md) and the
    # tolerance of the anchor comparison with the authors' shipped curve.
    iterations: 0.10
    effort: 0.10        # project: as iterations (effort is the actions over those iterations)
    # project: as iterations: a run's reward is mostly fixed (the items returned), so reward
    # per iteration moves inversely with iterations and 10 % fewer iterations is ~10 % more.
    avg_reward: 0.10
    # project: 10 % of the reference stage's share of steps with advice requested / accepted.
    advice_share: 0.10
    # project: 10 % of the reference adviser's mean omega; omega has no natural unit, so
    # the same relative threshold as the outcome claims.
    relevance: 0.10
    std: 0.10           # project: 10 % of the reference condition's std across trials
    # project: the liar's cost ratios (iterations with a liar / with honest peers) are
    # iterations, so 10 % of the reference mechanism's ratio as for iterations.
    cost_ratio: 0.10
  # project: the paper says the 100-run expert "was consistently polled first": read as in
  # most decisions, so the share of decisions it ranks first must exceed one half; power is
  # computed at one half plus this margin.
  rank_share_margin: 0.10
  # The issue's rule: above this share of capped runs (either condition, the claim's runs) an
  # iteration or effort claim compares each trial's median over its runs, which a capped
  # run cannot move while fewer than half of that trial's runs are capped.
  censored_share: 0.05
  power_target: 0.8     # project: the conventional 80 % for "trials needed"
  bootstrap: 5000       # project: resamples per interval (percentile error < 0.5 % of width)
  seed: 20240101        # project: every bootstrap's generator derives from it (determinism)
  # Transfer metrics (Taylor & Stone 2009) of every advised condition against its control.
  transfer:
    jumpstart_runs: 10     # issue: jumpstart = mean iterations over runs 1-10
    asymptotic_runs: 50    # issue: asymptotic performance = mean over the last 50 runs
    moving_average: 10     # paper sec 5: the 10-run moving average of the curves
    # project: time to threshold = the first run whose trailing 10-run moving average falls
    # below this multiple of the control's asymptotic IQM ("close to where no advice
    # ends up"); a trial that never gets there counts as runs + 1.
    threshold_factor: 1.2
    bootstrap: 2000        # project: resamples per transfer interval

# `--quick`: a smoke test of the whole pipeline in about a minute, not a result.
quick:
  trials: 2
  runs_team: 6
  runs_single: 6
  expert_runs: [2, 4, 6]
  max_iterations: 1000
  out: results/quick

# Experiment 7 (issue 15, beyond the paper): the budgeted advising baselines are run at each
# of these budgets (advice an advisee may receive in a trial; config/learning.yaml
# budgeted_advice.budget). project: Torrey & Taylor's 1000 in the middle, a decade either
# side, so the budget curve spans advice that runs out within the first run and advice that
# lasts most of the transient stage.
experiment7:
  budgets: [100, 1000, 10000]
