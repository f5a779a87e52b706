# The foraging arena (issue 4). Every value says where it comes from:
#   paper s4 = the paper's section 4 (case study) and Table 1;
#   notes    = /work/shared/notes/where-the-paper-is-silent.md;
#   (ref)    = the paper authors' MATLAB simulator (RCISL), as quoted in the notes; file:line
#              are those of github stevendaniluk/RCISL, core/ unless a root file is named
#              (IndividualLearning.m:314-425 and ExecutiveSimulation.m:113-114 as in issue 9).
# The item diameter was checked against RCISL too: its target_size 0.25 (Configuration.m:68)
# is used as a radius in its one rule, returned when d + target_size < goal_size / 2
# (Physics.m:118), which is the paper's 0.5 m item entirely inside the 2 m zone.
# Lengths in metres, angles in radians. Keys must match
# preference_advice_ros.world.config.ArenaConfig exactly (a test compares them).
arena:
  size: 10.0                      # side of the square arena, walls on all four sides (paper s4)
  obstacle_count: 4               # rigid obstacles (paper s4)
  obstacle_diameter: 1.0          # (paper s4)
  zone_diameter: 2.0              # the single target zone (paper s4)
  item_diameter: 0.5              # items, as many as robots (paper s4)
  terrain_diameter: 4.0           # rough terrain, a circle at the arena's centre (paper s4)
  robot_diameter: 0.125           # robot body, a disc (notes, ref)
  grid: 0.1                       # random placement snaps to this grid (notes, ref)
  padding: 0.5                    # clearance between placed objects and from the walls (notes, ref)
  slow_step: 0.2                  # move_forward of S-* robots (paper s4)
  fast_step: 0.4                  # move_forward of F-* robots (paper s4)
  turn_angle: 0.6283185307179586  # rotate_left / rotate_right, pi/5 for every type (paper s4)
  interact_range: 0.5             # interact reaches the own item's centre within this (paper s4)
  max_iterations: 4000            # a run is truncated after this many iterations (paper s4, s5)
  sensor_range: 2.0               # distances are capped here (paper s4)
  distance_bins: 5                # equal distance intervals over [0, sensor_range] (paper s4)
  angle_sectors: 5                # equal angle sectors over [0, 2 pi), 0 centred ahead (paper s4, notes)
  ray_count: 3                    # detection rays (paper s4)
  ray_spacing: 0.3141592653589793 # pi/10 between neighbouring rays: -pi/10, 0, +pi/10 (paper s4)
  delta_d_fraction: 0.3           # delta_d = 30 % of the robot's step (paper s4)
  reward_returned: 50.0           # item returned to the target zone (paper Table 1)
  reward_closer: 5.0              # moved >= delta_d towards the item / item towards the zone (Table 1)
  reward_farther: 0.1             # moved >= delta_d away from the item / item away from the zone (Table 1)
  reward_otherwise: 1.0           # none of the above (paper s4, Table 1)
  zone_robots_block: false        # robots inside the target zone block others; false (notes, ref)
  max_placement_attempts: 10000   # draws per object before placement gives up (project choice)
  rays_detect_items: true         # rays see the other items, rigid (paper s4); (ref) false: IndividualLearning.m:314-425 tests obstacles, terrain, walls
  rays_detect_robots: true        # rays see other robots, rigid (project choice, paper silent); (ref) false: IndividualLearning.m:314-425
  done_robots_act: false          # returned robots stop (notes); (ref) true: ExecutiveSimulation.m:113-114, Robot.m:90-116 (see ArenaConfig)
  carried_item_angle: ahead       # ahead = sector 0 while carrying (notes); (ref) world_x: atan2(0, 0) - heading, IndividualLearning.m:296-304
  rays_behind_terrain: sense     # a ray away from the terrain reads its hit (paper s4); (ref) blank: the `continue` in IndividualLearning.m getStateVector skips its state, bin 0 rigid
  wall_range: exact               # a ray hitting only a wall reads the wall's distance (paper s4); (ref) clipped_end: the end point clipped to the arena, IndividualLearning.m getStateVector
  rays_in_terrain: see_through    # a rugged robot inside the terrain does not see it under itself (project choice, paper silent); (ref) terrain: bin 0 terrain on every ray, IndividualLearning.m getStateVector
  body_shape: cylinder            # pybullet primitive of the round bodies, cylinder or sphere (project choice; world/physics.py)
  sensing: pybullet               # what casts the rays, pybullet or exact (project choice: exact for speed, the same readings up to Bullet's error; world/exact.py)
