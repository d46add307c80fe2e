description: custom 4-DoF capsule arm beside one small box (sparse obstacles, a thin band of 1-5 cm clearance)
package_paths: {bench_scenes: .}
robot:
  model_instance: arm4
  end_effector: link4
planning:
  d_min: 0.01
  d_max: 0.05
  path_resolution: 0.01
directives:
  - add_model:
      name: arm4
      file: package://pc_drake/robots/arm4.sdf
  - add_weld:
      parent: world
      child: arm4::base
  - add_model:
      name: small_box
      file: package://bench_scenes/small_box.sdf
  - add_weld:
      parent: world
      child: small_box::base
