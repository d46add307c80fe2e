# The benchmark tables, declared: `pc-drake bench-suite NAME` runs a suite (resumable: run folders
# under runs/suites/NAME/<scene>), `pc-drake bench-suite --list` lists them. Each table is written
# to `output` ({scene} filled in) as .json, .md and .png. With --methods, only those methods are
# planned; the table's other methods are carried over from the committed table of the same pairs.
#
#   scenes, methods   which scenes, which planners (pc-drake bench --methods)
#   pairs, seed       the pair set: the same (scene, pairs, seed) always draws the same pairs
#   time_limit        seconds per query of the sampling planners
#   first             plan only the first K pairs of the set (RRT* spends its whole limit on each)

manipulators:
  description: every method on 100 pairs per manipulator scene
  scenes: [arm4_crafted, arm6_crafted, ur5_single_cabinet, ur5_dual_cabinet, panda_cabinet]
  methods: [rrt_star, rrt_connect, lazy_prm_star, fmm, ntfields, pntfields, pc_noadapt, pc_paper, pc]
  pairs: 100
  seed: 12345
  time_limit: 5
  output: benchmarks/results/bench_{scene}

manipulators1000:
  description: RRT-Connect, LazyPRM* and the neural planners on 1,000 pairs per manipulator scene
  scenes: [arm4_crafted, arm6_crafted, ur5_single_cabinet, ur5_dual_cabinet]
  methods: [rrt_connect, lazy_prm_star, ntfields, pntfields, pc_noadapt, pc_paper, pc]
  pairs: 1000
  seed: 12345
  time_limit: 5
  output: benchmarks/results/bench1000_{scene}

rigid:
  description: every method but RRT* on 100 pairs per rigid-body scene
  scenes: &rigid [se2_line_fixed, se2_triangle_fixed, se2_line_cluttered, se2_triangle_cluttered,
                  se2_apartment_mobile_base, se2_apartment_bear, se3_apartment_bird, se2_house_piano,
                  se2_house_toy_car, se3_house_drone]
  methods: [rrt_connect, lazy_prm_star, fmm, ntfields, pntfields, pc_noadapt, pc_paper, pc]
  pairs: 100
  seed: 12345
  time_limit: 10
  output: benchmarks/results/rigid/{scene}_all

rigid_rrtstar:
  description: RRT* beside the others on the first 20 of the 100 pairs per rigid-body scene
  scenes: *rigid
  methods: [rrt_star, rrt_connect, lazy_prm_star, fmm, ntfields, pntfields, pc_noadapt, pc]
  pairs: 100
  first: 20
  seed: 12345
  time_limit: 10
  output: benchmarks/results/rigid/{scene}_rrtstar20

rigid1000:
  description: RRT-Connect and the neural planners on 1,000 pairs per rigid-body scene
  scenes: *rigid
  methods: [rrt_connect, ntfields, pntfields, pc_noadapt, pc_paper, pc]
  pairs: 1000
  seed: 12345
  time_limit: 10
  output: benchmarks/results/rigid/{scene}_pc1000
