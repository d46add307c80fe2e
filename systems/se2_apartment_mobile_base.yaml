description: SE(2) mobile robot (x, y, yaw) in an 8 m x 6 m three-room apartment built from boxes
robot:
  model_instance: apartment_mobile_base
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
      name: apartment_mobile_base
      file: package://pc_drake/robots/apartment_mobile_base.sdf
  - add_weld:
      parent: world
      child: apartment_mobile_base::base
  - add_model:
      name: apartment
      file: package://pc_drake/environments/apartment.sdf
  - add_weld:
      parent: world
      child: apartment::base
  - add_weld:
      parent: world
      child: apartment::floor
