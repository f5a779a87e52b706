# The metrics of one completed run of one experiment condition (paper section 5).
# Published by the coordinator on `run_metrics` at the end of every run.

# Experiment number, 1..7 (6 and 7 beyond the paper).
uint8 experiment
# Condition name, for example preference_advice.
string condition
# Trial index, from 0.
uint32 trial
# Run number within the trial, from 1 (as in runs.csv and the paper's figures).
uint32 run
# Iterations the run took (at most the cap, 4000 by default).
uint32 iterations
# Total effort: actions taken by all robots while they had an item to deliver.
uint32 effort
# Mean over robots of (reward in the run / iterations).
float64 avg_reward
# False for conditions without advice; then the two advice fractions are NaN.
bool has_advice
# Share of robot steps at which at least one adviser was polled, in [0, 1].
float64 advice_requested
# Share of robot steps at which at least one advice was accepted, in [0, 1].
float64 advice_accepted
# Advisers asked by all robots in the run (one advice request and one answer each); 0
# without advice.
uint32 advice_polls
# Advice followed by all robots in the run; 0 without advice.
uint32 advice_given
