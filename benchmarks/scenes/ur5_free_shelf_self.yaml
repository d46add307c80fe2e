description: ur5_free_shelf with the self-distance in the speed model (planning.self_clearance)
package_paths: {bench_scenes: .}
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
  self_clearance: true
directives:
  - add_model:
      name: ur5
      file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  - add_weld:
      parent: world
      child: ur5::base_link
      X_PC:
        translation: [0.0, 0.0, 0.91]
  - add_model:
      name: bookshelf
      file: package://bench_scenes/bookshelf.sdf
  - add_weld:
      parent: world
      child: bookshelf::base
