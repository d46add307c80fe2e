description: Franka Panda (example-robot-data, fingers held at 2 cm) on the floor working into a two-shelf cabinet
robot:
  model_instance: panda
  srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf
  end_effector: panda_hand
  fixed_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
planning:
  # the box is the Panda's joint limits (7 joints)
  d_min: 0.01
  d_max: 0.1
  path_resolution: 0.01
directives:
  - add_model:
      name: panda
      file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  - add_weld:
      parent: world
      child: panda::panda_link0
  - add_model:
      name: floor
      file: package://pc_drake/environments/floor.sdf
  - add_weld:
      parent: world
      child: floor::base
  - add_model:
      name: cabinet
      file: package://pc_drake/environments/cabinet.sdf
  - add_weld:
      parent: world
      child: cabinet::base
      X_PC:
        translation: [0.55, 0.0, 0.0]
