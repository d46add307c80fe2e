description: UR5 between two opposing two-shelf cabinets, in front of and behind it (the hardest scene)
robot:
  model_instance: ur5
  srdf: package://example-robot-data/robots/ur_description/srdf/ur5.srdf
  end_effector: tool0
planning:
  q_min: [-3.14159, -3.14159, -3.14159, -3.14159, -3.14159, -3.14159]
  q_max: [3.14159, 3.14159, 3.14159, 3.14159, 3.14159, 3.14159]
  d_min: 0.01
  d_max: 0.1
  path_resolution: 0.01
directives:
  - add_model:
      name: ur5
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  - add_weld:
      parent: world
      child: ur5::base_link
      # mounted 12 cm above the floor: on the floor itself the shoulder and the upper arm's
      # root stay a constant 4-5 cm from it, which would cap every clearance below d_max
      X_PC:
        translation: [0.0, 0.0, 0.12]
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
        translation: [0.45, 0.0, 0.0]
  - add_model:
      name: cabinet_back
      file: package://pc_drake/environments/cabinet.sdf
  - add_weld:
      parent: world
      child: cabinet_back::base
      X_PC:
        translation: [-0.5, 0.0, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 180.0] }
