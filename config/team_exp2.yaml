# The heterogeneous team of experiment 2 (paper s4.2: one robot of each type) for robots
# started by hand with `ros2 run`, one robot_node per namespace:
#   ros2 run preference_advice_ros robot_node --ros-args -r __ns:=/robot_1 \
#     --params-file config/robot_node.yaml --params-file config/team.yaml \
#     --params-file config/team_exp2.yaml
# Keyed by the nodes' full names; robot order is the experiment's (robot_0 first).
/robot_0/robot_node:
  ros__parameters:
    robot_id: 0
    robot_type: S-NR      # paper s4.2
/robot_1/robot_node:
  ros__parameters:
    robot_id: 1
    robot_type: F-NR      # paper s4.2
/robot_2/robot_node:
  ros__parameters:
    robot_id: 2
    robot_type: S-R       # paper s4.2
/robot_3/robot_node:
  ros__parameters:
    robot_id: 3
    robot_type: F-R       # paper s4.2
/world_node:
  ros__parameters:
    robot_types: [S-NR, F-NR, S-R, F-R]   # paper s4.2, robot order
