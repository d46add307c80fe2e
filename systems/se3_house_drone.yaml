description: SE(3) quadrotor drone (x, y, z, yaw, pitch, roll) in the five-room house
robot:
  model_instance: house_drone
  end_effector: body
planning:
  # x, y (, z) in metres (the room's interior), angles in rad; the box is the joint limits
  d_min: 0.02
  d_max: 0.3
  path_resolution: 0.02
  periodic: [yaw]           # a yaw given outside [-pi, pi] wraps into it
directives:
  - add_model:
      name: house_drone
      file: package://pc_drake/robots/house_drone.sdf
  - add_weld:
      parent: world
      child: house_drone::base
  - add_model:
      name: house
      file: package://pc_drake/environments/house.sdf
  - add_weld:
      parent: world
      child: house::base
  - add_weld:
      parent: world
      child: house::floor
