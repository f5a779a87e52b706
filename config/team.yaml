# Parameters of the nodes of a team run by a coordinator (issue 6): `preference-advice team`,
# `preference-advice experiments --backend ros` and launch/team.launch.py read this file after
# config/robot_node.yaml and config/world_node.yaml, so its values win. Keyed by node name.
/**/robot_node:
  ros__parameters:
    # project: a coordinated experiment must equal the embedded run bit for bit, which holds
    # only while no advice request is lost. On a loaded two-core machine an adviser that is
    # alive but descheduled misses 50 ms now and then (seen in tests), so experiments wait
    # up to 1 s; a dead adviser is still detected and counted (robot_node's default, for a
    # robot on its own, stays issue 6's 50 ms).
    advice_timeout: 1.0
    adviser_wait: 30.0    # project: robots of a fresh team come up within seconds of each other
/**/world_node:
  ros__parameters:
    publish_every: 1      # project: arena_state after every step, for the monitor
