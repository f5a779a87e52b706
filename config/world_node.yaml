# Parameters of world_node (issue 6), keyed by node name under ros__parameters.
/**/world_node:
  ros__parameters:
    robot_types: [S-NR, S-NR, S-NR, S-NR]  # paper s4.1: experiment 1's team; a coordinator configures each trial's
    max_iterations: 4000  # paper s4, s5: a run ends after 4,000 iterations
    publish_every: 1      # project: arena_state after every step (0: only at reset)
