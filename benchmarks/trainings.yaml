# The shipped models' trainings, declared: `pc-drake train-suite NAME` trains a suite's scenes one after
# another (resumable: run folders under runs/train_suites/NAME/<scene>; a scene whose model this recipe
# already made is skipped), `pc-drake train-suite --list` lists them. The models go where `pc-drake train`
# puts them (models/<scene>/<method>.pt) unless --out-dir is given; `pc-drake bench-suite` then remakes
# the tables. Keys (the suite's are defaults, a scene's own keys win):
#
#   method            pc, ntfields or pntfields
#   minutes, steps    the wall-clock budget of the roadmap and the fitting, and/or an optimizer step count
#   pairs             training pairs (data.num_pairs)
#   threads           torch threads (two trainings side by side on two cores: 1 each)
#   set               training settings, as the scene file's training: section (pc-drake train --set);
#                     anchor_weight 0 marks a model trained with the paper's losses, before the anchors' default
#   refine            a second stage warm-started from the first's model (pc-drake train --init): its minutes
#                     and/or steps, and pairs, threads and set where they differ from the first's
#
# The baselines were given the step count of the pc model of their scene, with the budget as a bound.

manipulators_pc:
  description: the shipped pc models of the manipulator scenes
  method: pc
  pairs: 150000
  threads: 2
  scenes:
    arm4_crafted: {minutes: 12, threads: 1, set: {anchor_weight: 0.5}}
    arm6_crafted: {minutes: 20, set: {anchor_weight: 0}, refine: {minutes: 7, threads: 1, set: {anchor_weight: 0.5}}}
    ur5_single_cabinet: {minutes: 22, set: {anchor_weight: 0}}
    ur5_dual_cabinet: {minutes: 22, set: {anchor_weight: 0}}
    panda_cabinet: {minutes: 20, pairs: 200000, set: {anchor_weight: 0}}

manipulators_ntfields:
  description: the shipped NTFields baselines of the manipulator scenes
  method: ntfields
  pairs: 150000
  threads: 1
  scenes:
    arm4_crafted: {minutes: 90, steps: 10433}
    arm6_crafted: {minutes: 28, steps: 18024, threads: 2}
    ur5_single_cabinet: {minutes: 60, steps: 20000}
    ur5_dual_cabinet: {minutes: 60, steps: 18056}

manipulators_pntfields:
  description: the shipped P-NTFields baselines of the manipulator scenes
  method: pntfields
  pairs: 150000
  threads: 1
  scenes:
    arm4_crafted: {minutes: 60, steps: 10433, threads: 2}
    arm6_crafted: {minutes: 30, steps: 18024}
    ur5_single_cabinet: {minutes: 30, steps: 20000}
    ur5_dual_cabinet: {minutes: 30, steps: 18056}

rigid_pc:
  description: the shipped pc models of the rigid-body scenes and the manifold
  method: pc
  pairs: 100000
  threads: 1
  scenes:
    se2_line_fixed: {minutes: 8, set: {anchor_weight: 0.5}}
    se2_triangle_fixed: {minutes: 8, set: {anchor_weight: 0.5}}
    se2_line_cluttered: {minutes: 10, set: {anchor_source: grid, anchor_weight: 0.5, direction_weight: 0.5, model: {grid_levels: 6}}}
    se2_triangle_cluttered: {minutes: 10, set: {anchor_source: grid, anchor_weight: 0.5, direction_weight: 0.5, model: {grid_levels: 6}}}
    se2_apartment_mobile_base: {minutes: 10, set: {anchor_weight: 0.5}}
    se2_apartment_bear: {minutes: 10, set: {anchor_source: grid, anchor_weight: 0.5, direction_weight: 0.5, model: {grid_levels: 6}}}
    se3_apartment_bird: {minutes: 10, set: {anchor_weight: 0.5, direction_weight: 0.5}}
    se2_house_piano: {minutes: 20, set: {anchor_source: grid, anchor_weight: 0.5, direction_weight: 0.5, model: {grid_levels: 6}}}
    se2_house_toy_car: {minutes: 10, set: {anchor_weight: 0.5}}
    se3_house_drone: {minutes: 10, set: {anchor_weight: 0.5}}
    manifold_bunny: {minutes: 8, set: {anchor_weight: 0}}

rigid_ntfields:
  description: the shipped NTFields baselines of the rigid-body scenes
  method: ntfields
  pairs: 100000
  threads: 1
  minutes: 8
  scenes: &rigid_baselines
    se2_line_fixed: {}
    se2_triangle_fixed: {}
    se2_line_cluttered: {}
    se2_triangle_cluttered: {}
    se2_apartment_mobile_base: {}
    se2_apartment_bear: {}
    se3_apartment_bird: {minutes: 7}
    se2_house_piano: {}
    se2_house_toy_car: {}
    se3_house_drone: {}

rigid_pntfields:
  description: the shipped P-NTFields baselines of the rigid-body scenes
  method: pntfields
  pairs: 100000
  threads: 1
  minutes: 8
  scenes: *rigid_baselines
