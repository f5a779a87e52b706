# Parameters of every robot_node (issue 6), keyed by node name under ros__parameters.
# `/**/robot_node` matches the node in any namespace (/robot_0, /robot_1, ...); set robot_id
# and robot_type per robot on the command line or in a team file (config/team*.yaml).
# Learning values equal config/learning.yaml (the core's defaults); change them in both
# places only together, or the ROS team stops matching the embedded runner.
/**/robot_node:
  ros__parameters:
    team_size: 4            # project: the paper's teams have four robots (exps 1, 2, 5)
    mechanism: preference   # paper s3: Preference Advice; none / exchange for the baselines
    seed: 0                 # project: the learner built at start; a coordinator sets one per trial
    advice_timeout: 0.05    # issue 6: an adviser not answering within 50 ms is unavailable
    adviser_wait: 10.0      # project: begin_run waits this long for advisers to be discovered
    checkpoint_dir: ''      # project: '' = $ROS_HOME/preference_advice_ros/checkpoints
    publish: true           # project: preference and advice_events at every act phase
    learner:
      method: q_learning    # paper s4: Q-learning (eq 4)
      gamma: 0.3            # paper s4
      sigma: 0.9            # paper s4: alpha = 1 / (1 + v_t(s))^0.9
      p_min: 0.02           # paper s4: minimum action probability
      q_init: 0.0           # paper s4: novices start at zero
    preference_advice:
      delta: 2.5            # paper s4: eq 20
      rho: 0.99             # notes (ref): eq 22
      epsilon: 0.05         # paper s4: meta-MDP epsilon-greedy
      gamma_a: 0.3          # notes (ref)
      psi_bins: 50          # notes (ref)
      experience_bins: 50   # notes (ref)
      strict_confidence: true   # paper s3.3
      clip_similarity: false    # paper eq 21
    advice_exchange:
      delta: 0.95           # notes (ref)
      rho: 0.95             # notes (ref)
      cq_decay: 0.9         # notes (ref)
      bq_decay: 0.9         # notes (ref)
