description: SE(2) bear-like body (x, y, yaw) in the three-room apartment
robot:
  model_instance: apartment_bear
  end_effector: body
  # it moves at a fixed height: its distance to the floor is constant, so the floor is filtered
  filtered_pairs: [[body, apartment::floor]]
planning:
  # x, y (, z) in metres (the room's interior), angles in rad; the box is the joint limits
  d_min: 0.02
  d_max: 0.3
  path_resolution: 0.02
  periodic: [yaw]           # a yaw given outside [-pi, pi] wraps into it
directives:
  - add_model:
      name: apartment_bear
      file: package://pc_drake/robots/apartment_bear.sdf
  - add_weld:
      parent: world
      child: apartment_bear::base
  - add_model:
      name: apartment
      file: package://pc_drake/environments/apartment.sdf
  - add_weld:
      parent: world
      child: apartment::base
  - add_weld:
      parent: world
      child: apartment::floor
