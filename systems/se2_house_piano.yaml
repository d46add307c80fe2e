description: SE(2) upright piano (x, y, yaw) moved through a 10 m x 8 m five-room house
robot:
  model_instance: house_piano
  end_effector: body
  # it moves at a fixed height: its distance to the floor is constant, so the floor is filtered
  filtered_pairs: [[body, house::floor]]
planning:
  # x, y (, z) in metres (the room's interior), angles in rad; the box is the joint limits
  d_min: 0.02
  d_max: 0.3
  path_resolution: 0.02
  periodic: [yaw]           # a yaw given outside [-pi, pi] wraps into it
directives:
  - add_model:
      name: house_piano
      file: package://pc_drake/robots/house_piano.sdf
  - add_weld:
      parent: world
      child: house_piano::base
  - add_model:
      name: house
      file: package://pc_drake/environments/house.sdf
  - add_weld:
      parent: world
      child: house::base
  - add_weld:
      parent: world
      child: house::floor
