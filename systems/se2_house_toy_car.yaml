description: SE(2) toy car (x, y, yaw) in the five-room house
robot:
  model_instance: house_toy_car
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
      name: house_toy_car
      file: package://pc_drake/robots/house_toy_car.sdf
  - add_weld:
      parent: world
      child: house_toy_car::base
  - add_model:
      name: house
      file: package://pc_drake/environments/house.sdf
  - add_weld:
      parent: world
      child: house::base
  - add_weld:
      parent: world
      child: house::floor
