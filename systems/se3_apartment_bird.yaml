description: SE(3) bird-like body (x, y, z, yaw, pitch, roll) flying in the three-room apartment
robot:
  model_instance: apartment_bird
  end_effector: body
planning:
  # x, y (, z) in metres (the room's interior), angles in rad; the box is the joint limits
  d_min: 0.02
  d_max: 0.3
  path_resolution: 0.02
  periodic: [yaw]           # a yaw given outside [-pi, pi] wraps into it
directives:
  - add_model:
      name: apartment_bird
      file: package://pc_drake/robots/apartment_bird.sdf
  - add_weld:
      parent: world
      child: apartment_bird::base
  - add_model:
      name: apartment
      file: package://pc_drake/environments/apartment.sdf
  - add_weld:
      parent: world
      child: apartment::base
  - add_weld:
      parent: world
      child: apartment::floor
