description: SE(2) line robot (x, y, yaw) in a 1 m 2D map with 15 random obstacles of varying size (seed 2024)
robot:
  model_instance: se2_line
  end_effector: body
planning:
  # x, y in metres (the map interior), yaw in rad; the box is the joint limits
  d_min: 0.01
  d_max: 0.1
  path_resolution: 0.005
  periodic: [yaw]           # a yaw given outside [-pi, pi] wraps into it
directives:
  - add_model:
      name: se2_line
      file: package://pc_drake/robots/se2_line.sdf
  - add_weld:
      parent: world
      child: se2_line::base
  - add_model:
      name: map_cluttered
      file: package://pc_drake/environments/map_cluttered.sdf
  - add_weld:
      parent: world
      child: map_cluttered::base
