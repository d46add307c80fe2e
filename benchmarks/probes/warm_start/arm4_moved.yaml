description: custom 4-DoF capsule arm on a table between pillars, facing a wall with a window
robot:
  model_instance: arm4
  end_effector: link4
planning:
  d_min: 0.01
  d_max: 0.1
  path_resolution: 0.01
directives:
  - add_model:
      name: arm4
      file: package://pc_drake/robots/arm4.sdf
  - add_weld:
      parent: world
      child: arm4::base
  - add_model:
      name: crafted
      file: package://warm_env/crafted_moved.sdf
  - add_weld:
      parent: world
      child: crafted::base
package_paths:
  warm_env: ./env
