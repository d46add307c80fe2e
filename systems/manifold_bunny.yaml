description: constrained planning on a manifold - a point robot kept on a bunny-like closed surface (geodesics)
robot:
  model_instance: point3
  end_effector: body
planning:
  # S* = exp(-min(D, d_max)^2 / (beta d_max^2)), D = distance from the point to the surface; no obstacles
  speed_model: manifold
  manifold_mesh: package://pc_drake/environments/bunny.obj
  manifold_beta: 0.3
  d_min: 0.005
  d_max: 0.1
  path_resolution: 0.005
directives:
  - add_model:
      name: point3
      file: package://pc_drake/robots/point3.sdf
  - add_weld:
      parent: world
      child: point3::base
  - add_model:
      name: bunny
      file: package://pc_drake/environments/bunny.sdf
  - add_weld:
      parent: world
      child: bunny::base
