"""Clearance certificates: a fast test that proves configurations free without asking Drake.

``Certifier.certified(q)`` is True for a configuration whose sphere cover
(``pc_drake.scene.spheres``) clears every environment shape by the checker's padding and whose
spheres of every pair of robot bodies the checker does not filter keep apart by that pair's
padding; both are tested only for the pairs the checker tests. The spheres contain the robot's
collision shapes and the environment's distances are exact or lower bounds, so a certified
configuration is free by Drake's own verdict. Where a sphere misses, the body's shapes themselves
are bounded (``hull_distance``: convex cores, GJK directions, lower bounds), which proves most free
configurations near obstacles that the spheres cannot. ``Scene.is_free`` asks Drake only about the
configurations left uncertified, and its answers are the same (``tests/test_certify.py`` checks
that on thousands of configurations and paths per scene, grazing ones included).

Along a path one certificate also proves the samples after it (conservative advancement): at a
certified configuration each sphere's clearance beyond the padding and its centre's distance from
every joint axis that moves it bound how far the joints may move with that sphere still clear
(``_anchor``, ``_covered``), so most samples cost a weighted distance in joint space, not a check.

The test is one numba kernel over the configurations (the robot's kinematics in NumPy, a
bounding sphere per body first, the body's spheres only where that one is close); where numba
is missing the same function runs as Python.

Its numba kernels release the GIL (``pc_drake.scene.jit``: the planner's workers run them side by side).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pc_drake.scene.hull_distance import HULL_TOLERANCE, RobotCores, core_distance_bound, env_core_radius, environment_vertices
from pc_drake.scene.jit import njit as _njit
from pc_drake.scene.margin import body_lever_arms
from pc_drake.scene.spheres import (ENV_BOX, ENV_CAPSULE, ENV_CYLINDER, ENV_POLYTOPE, ENV_SPHERE,
                                    EnvironmentPrimitives, SphereCover, UnsupportedShape)

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["Certifier"]

_EPS = 1e-9
"""Certificates need this much more than the padding (floating point and Drake's own tolerance)."""
CAP_SAMPLES = 8
"""Pairs whose bodies' bounding spheres clear each other (or an environment shape) by more than the
most they can close over this many path samples (``Scene.path_resolution``, by the lever-arm bounds
of ``margin.body_lever_arms``) are not measured closer: that bound is their margin."""


@_njit
def _polytope_distance(p, k, face_start, faces):
    """A lower bound on the distance from ``p`` to polytope ``k``: its largest face-plane distance."""
    best = -1e300
    for f in range(face_start[k], face_start[k + 1]):
        best = max(best, faces[f, 0] * p[0] + faces[f, 1] * p[1] + faces[f, 2] * p[2] - faces[f, 3])
    return best


@_njit
def _shape_distance(p, k, kind, rot, trans, params):
    """Distance from point ``p`` to analytic environment shape ``k`` (not a polytope); negative inside."""
    # the point in the shape's frame: R^T (p - t)
    dx, dy, dz = p[0] - trans[k, 0], p[1] - trans[k, 1], p[2] - trans[k, 2]
    lx = rot[k, 0, 0] * dx + rot[k, 1, 0] * dy + rot[k, 2, 0] * dz
    ly = rot[k, 0, 1] * dx + rot[k, 1, 1] * dy + rot[k, 2, 1] * dz
    lz = rot[k, 0, 2] * dx + rot[k, 1, 2] * dy + rot[k, 2, 2] * dz
    if kind[k] == ENV_BOX:
        qx, qy, qz = abs(lx) - params[k, 0], abs(ly) - params[k, 1], abs(lz) - params[k, 2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    if kind[k] == ENV_SPHERE:
        return np.sqrt(lx * lx + ly * ly + lz * lz) - params[k, 0]
    if kind[k] == ENV_CYLINDER:
        qr, qz = np.sqrt(lx * lx + ly * ly) - params[k, 0], abs(lz) - params[k, 1]
        o1, o2 = max(qr, 0.0), max(qz, 0.0)
        return np.sqrt(o1 * o1 + o2 * o2) + min(max(qr, qz), 0.0)
    if kind[k] == ENV_CAPSULE:
        z = min(max(lz, -params[k, 1]), params[k, 1])
        return np.sqrt(lx * lx + ly * ly + (lz - z) * (lz - z)) - params[k, 0]
    return lz  # ENV_HALFSPACE: the outward normal is the frame's z, the boundary through its origin


@_njit
def _fk(q, kinds, parents, q_index, X_PF, X_MC, axes, X_root, out):
    """World poses of every body for one configuration into ``out (N, 4, 4)`` (as
    ``kinematics.forward_kinematics``, whose arrays these are)."""
    n = kinds.shape[0]
    _fk_frames(q, kinds, parents, q_index, X_PF, X_MC, axes, X_root, out, np.empty((n, 3)), np.empty((n, 3)))


@_njit
def _fk_frames(q, kinds, parents, q_index, X_PF, X_MC, axes, X_root, out, axis_point, axis_dir):
    """``_fk``, and per body the world position and direction of its inboard joint's axis (the joint
    frame's origin and its axis in world; fixed joints: the frame's origin and garbage)."""
    M = np.empty((4, 4))
    T = np.empty((4, 4))
    for i in range(kinds.shape[0]):
        P = X_root if parents[i] < 0 else out[parents[i]]
        for r in range(3):  # T = P @ X_PF[i] (rigid transforms: the last row stays 0 0 0 1)
            for c in range(4):
                T[r, c] = P[r, 0] * X_PF[i, 0, c] + P[r, 1] * X_PF[i, 1, c] + P[r, 2] * X_PF[i, 2, c] + P[r, 3] * X_PF[i, 3, c]
        T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0
        for r in range(3):
            axis_point[i, r] = T[r, 3]
            axis_dir[i, r] = T[r, 0] * axes[i, 0] + T[r, 1] * axes[i, 1] + T[r, 2] * axes[i, 2]
        for r in range(4):
            for c in range(4):
                M[r, c] = 1.0 if r == c else 0.0
        if kinds[i] == 0:
            x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
            a = q[q_index[i]]
            co, si = np.cos(a), np.sin(a)
            C = 1.0 - co
            M[0, 0], M[0, 1], M[0, 2] = co + x * x * C, x * y * C - z * si, x * z * C + y * si
            M[1, 0], M[1, 1], M[1, 2] = y * x * C + z * si, co + y * y * C, y * z * C - x * si
            M[2, 0], M[2, 1], M[2, 2] = z * x * C - y * si, z * y * C + x * si, co + z * z * C
        elif kinds[i] == 1:
            a = q[q_index[i]]
            M[0, 3], M[1, 3], M[2, 3] = axes[i, 0] * a, axes[i, 1] * a, axes[i, 2] * a
        for r in range(4):  # out[i] = (T @ M) @ X_MC[i]
            t0 = T[r, 0] * M[0, 0] + T[r, 1] * M[1, 0] + T[r, 2] * M[2, 0]
            t1 = T[r, 0] * M[0, 1] + T[r, 1] * M[1, 1] + T[r, 2] * M[2, 1]
            t2 = T[r, 0] * M[0, 2] + T[r, 1] * M[1, 2] + T[r, 2] * M[2, 2]
            t3 = T[r, 0] * M[0, 3] + T[r, 1] * M[1, 3] + T[r, 2] * M[2, 3] + T[r, 3]
            for c in range(4):
                out[i, r, c] = t0 * X_MC[i, 0, c] + t1 * X_MC[i, 1, c] + t2 * X_MC[i, 2, c] + t3 * X_MC[i, 3, c]


@_njit
def _anchor(poses, axis_point, axis_dir, kinds, parents, q_index, sph_body, sph_center, sph_radius, body_center,
            body_radius, body_first, body_count, env_kind, env_rot, env_trans, env_params, face_start, faces, env_pad,
            env_active, env_reach, pair_a, pair_b, pair_pad, pair_reach, pair_only, core_body_first, core_body_count,
            core_first, core_count, core_radius, core_vertices, env_vert_start, env_vertices, world, bworld, p,
            va, vb, vu, todo, todo_v, margin, arm, pair_margin, pair_arm, body_margin, body_arm, hull_margin, hull_arm,
            pair_hull):
    """A certificate at one configuration (``poses``, its joints' axes ``axis_point``/``axis_dir``),
    or False as soon as a pair is not clear of its padding. Fills, per sphere, ``margin``: its
    clearance beyond the padding from every tested environment shape (a lower bound), and ``arm``
    ``(spheres, dof)``: the distance of its centre from each joint axis that moves it (1 for a
    prismatic joint); per tested body pair, ``pair_margin`` and ``pair_arm``: the same for the pair's
    spheres, over the joints that move one body of the pair and not the other.

    Moving the joints from here to any ``q`` one at a time, in the tree's order, moves a sphere's
    centre by at most sum_j |dq_j| arm[s, j]: joint j turns the centre about its axis while the
    joints beyond j still stand as here, so at this configuration's distance from that axis. A
    sphere whose margin exceeds that bound is still clear at ``q`` (``_covered``). A pair whose
    bodies' bounding spheres clear it by more than ``env_reach`` (``pair_reach``) is not measured
    closer: that bound is its margin.

    Where a sphere is not clear, the body's shapes themselves are tried (``hull_distance``: their
    convex cores against the shape): a pair they clear gets that margin (``hull_margin`` per body
    against the environment; ``pair_hull`` marks a body pair) with ``hull_arm``, the lever arms of
    the shapes' points (each within a sphere: centre's arm plus radius)."""
    nb = poses.shape[0]
    dof = arm.shape[1]
    for s in range(sph_center.shape[0]):
        b = sph_body[s]
        for r in range(3):
            world[s, r] = (poses[b, r, 0] * sph_center[s, 0] + poses[b, r, 1] * sph_center[s, 1]
                           + poses[b, r, 2] * sph_center[s, 2] + poses[b, r, 3])
        margin[s] = 1e300
    for b in range(nb):
        hull_margin[b] = 1e300
        if body_radius[b] < 0.0:
            continue
        for r in range(3):
            bworld[b, r] = (poses[b, r, 0] * body_center[b, 0] + poses[b, r, 1] * body_center[b, 1]
                            + poses[b, r, 2] * body_center[b, 2] + poses[b, r, 3])
    n_todo = 0
    for b in range(nb):  # robot against the environment
        if body_radius[b] < 0.0:
            continue
        for k in range(env_kind.shape[0]):
            if not env_active[b, k]:
                continue
            p[0], p[1], p[2] = bworld[b, 0], bworld[b, 1], bworld[b, 2]
            if env_kind[k] == ENV_POLYTOPE:  # the branch here, not in a helper: numba compiles it far faster
                whole = _polytope_distance(p, k, face_start, faces)
            else:
                whole = _shape_distance(p, k, env_kind, env_rot, env_trans, env_params)
            whole -= body_radius[b] + env_pad[b, k]
            if whole >= max(env_reach[b], _EPS):  # the whole body clears this shape by enough: each sphere's bound
                for s in range(body_first[b], body_first[b] + body_count[b]):
                    margin[s] = min(margin[s], whole)
                continue
            hull = False
            for s in range(body_first[b], body_first[b] + body_count[b]):
                p[0], p[1], p[2] = world[s, 0], world[s, 1], world[s, 2]
                if env_kind[k] == ENV_POLYTOPE:
                    v = _polytope_distance(p, k, face_start, faces)
                else:
                    v = _shape_distance(p, k, env_kind, env_rot, env_trans, env_params)
                v -= sph_radius[s] + env_pad[b, k]
                if v <= _EPS:
                    if v + sph_radius[s] <= 0.0:  # the centre (as a rule inside the shape) within the padding: no hope
                        return False
                    hull = True
                    break
                margin[s] = min(margin[s], v)
            if hull:  # the shapes themselves, after every sphere pair (a hopeless one fails at once)
                if core_body_count[b] == 0:
                    return False
                todo[n_todo, 0], todo[n_todo, 1], todo[n_todo, 2], todo_v[n_todo] = 0, b, k, v
                n_todo += 1
    for j in range(pair_a.shape[0]):  # robot against itself
        a, c = pair_a[j], pair_b[j]
        dx, dy, dz = bworld[a, 0] - bworld[c, 0], bworld[a, 1] - bworld[c, 1], bworld[a, 2] - bworld[c, 2]
        whole = np.sqrt(dx * dx + dy * dy + dz * dz) - body_radius[a] - body_radius[c] - pair_pad[j]
        best = whole
        pair_hull[j] = False
        if whole < max(pair_reach[j], _EPS):
            best = 1e300
            for s in range(body_first[a], body_first[a] + body_count[a]):
                for t in range(body_first[c], body_first[c] + body_count[c]):
                    dx, dy, dz = world[s, 0] - world[t, 0], world[s, 1] - world[t, 1], world[s, 2] - world[t, 2]
                    v = np.sqrt(dx * dx + dy * dy + dz * dz) - sph_radius[s] - sph_radius[t] - pair_pad[j]
                    if v <= _EPS:
                        if v + sph_radius[s] + sph_radius[t] <= 0.0:  # the centres within the padding: no hope
                            return False
                        pair_hull[j] = True
                        todo[n_todo, 0], todo[n_todo, 1], todo[n_todo, 2], todo_v[n_todo] = 1, j, 0, v
                        n_todo += 1
                        break
                    best = min(best, v)
                if pair_hull[j]:
                    break
            if pair_hull[j] and (core_body_count[a] == 0 or core_body_count[c] == 0):
                return False
        pair_margin[j] = best
    # the shapes themselves, the pairs whose spheres missed most first (a colliding configuration fails there)
    for m in np.argsort(todo_v[:n_todo]):
        if todo[m, 0] == 0:  # against the environment
            b, k = todo[m, 1], todo[m, 2]
            for g in range(core_body_first[b], core_body_first[b] + core_body_count[b]):
                need = env_pad[b, k] + core_radius[g] + env_core_radius(k, env_kind, env_params) + HULL_TOLERANCE
                v = core_distance_bound(core_vertices, core_first[g], core_count[g], poses[b], 0, 0, poses[b], k,
                                        env_kind, env_rot, env_trans, env_params, env_vert_start, env_vertices,
                                        need + _EPS, va, vb, vu) - need
                if v <= _EPS:
                    return False
                hull_margin[b] = min(hull_margin[b], v)
            continue
        j = todo[m, 1]  # two robot bodies
        a, c = pair_a[j], pair_b[j]
        best = 1e300
        for g in range(core_body_first[a], core_body_first[a] + core_body_count[a]):
            for h in range(core_body_first[c], core_body_first[c] + core_body_count[c]):
                need = pair_pad[j] + core_radius[g] + core_radius[h] + HULL_TOLERANCE
                v = core_distance_bound(core_vertices, core_first[g], core_count[g], poses[a], core_first[h],
                                        core_count[h], poses[c], -1, env_kind, env_rot, env_trans, env_params,
                                        env_vert_start, env_vertices, need + _EPS, va, vb, vu) - need
                if v <= _EPS:
                    return False
                best = min(best, v)
        pair_margin[j] = best
    # clear: the lever arms (only now: most configurations that fail, fail above)
    for b in range(nb):
        for k in range(dof):
            hull_arm[b, k] = 0.0
    for s in range(sph_center.shape[0]):
        for k in range(dof):
            arm[s, k] = 0.0
        i = sph_body[s]
        while i >= 0:
            if kinds[i] == 0:
                dx, dy, dz = (world[s, 0] - axis_point[i, 0], world[s, 1] - axis_point[i, 1],
                              world[s, 2] - axis_point[i, 2])
                ax, ay, az = axis_dir[i, 0], axis_dir[i, 1], axis_dir[i, 2]
                cx, cy, cz = dy * az - dz * ay, dz * ax - dx * az, dx * ay - dy * ax
                arm[s, q_index[i]] = np.sqrt(cx * cx + cy * cy + cz * cz)
                hull_arm[sph_body[s], q_index[i]] = max(hull_arm[sph_body[s], q_index[i]],
                                                        arm[s, q_index[i]] + sph_radius[s])
            elif kinds[i] == 1:
                arm[s, q_index[i]] = 1.0
                hull_arm[sph_body[s], q_index[i]] = 1.0
            i = parents[i]
    for b in range(nb):
        body_margin[b] = 1e300
        for k in range(dof):
            body_arm[b, k] = 0.0
        for s in range(body_first[b], body_first[b] + body_count[b]):
            body_margin[b] = min(body_margin[b], margin[s])
            for k in range(dof):
                body_arm[b, k] = max(body_arm[b, k], arm[s, k])
    for j in range(pair_a.shape[0]):  # pair_only: 1 the joint moves body a alone, 2 body c alone, 0 both or neither
        for k in range(dof):
            o = pair_only[j, k]
            arms = hull_arm if pair_hull[j] else body_arm
            pair_arm[j, k] = arms[pair_a[j], k] if o == 1 else (arms[pair_b[j], k] if o == 2 else 0.0)
    return True


@_njit
def _moved(dq, arms, i):
    """How far joint motion ``dq`` (absolute, per joint) can move a point with lever arms ``arms[i]``."""
    out = 0.0
    for k in range(dq.shape[0]):
        out += dq[k] * arms[i, k]
    return out


@_njit
def _covered(q, q_anchor, margin, arm, pair_margin, pair_arm, body_margin, body_arm, body_first, body_count, hull_margin,
             hull_arm, dq):
    """Whether the certificate at ``q_anchor`` (``_anchor``) also certifies ``q``: a body whose
    spheres' smallest margin exceeds its largest lever arms' bound passes whole, the others sphere
    by sphere."""
    for k in range(q.shape[0]):
        dq[k] = abs(q[k] - q_anchor[k])
    for b in range(body_margin.shape[0]):
        if _moved(dq, body_arm, b) < body_margin[b] - _EPS:
            continue
        for s in range(body_first[b], body_first[b] + body_count[b]):
            if _moved(dq, arm, s) >= margin[s] - _EPS:
                return False
    for b in range(hull_margin.shape[0]):
        if hull_margin[b] < 1e299 and _moved(dq, hull_arm, b) >= hull_margin[b] - _EPS:
            return False
    for j in range(pair_margin.shape[0]):
        if _moved(dq, pair_arm, j) >= pair_margin[j] - _EPS:
            return False
    return True


@_njit
def _run_ends(lines, bounds):
    """Per sample, the index after the last one of its run: the samples after it, within its path,
    with the same ``lines`` id (one straight piece, in order)."""
    n = lines.shape[0]
    out = np.empty(n, dtype=np.int64)
    for k in range(bounds.shape[0] - 1):
        start, end = bounds[k], bounds[k + 1]
        for i in range(end - 1, start - 1, -1):
            out[i] = out[i + 1] if i + 1 < end and lines[i + 1] == lines[i] else i + 1
    return out


@_njit
def _certify(q, bounds, lines, stop, ahead, kinds, parents, q_index, X_PF, X_MC, axes, X_root,
             sph_body, sph_center, sph_radius, body_center, body_radius, body_first, body_count,
             env_kind, env_rot, env_trans, env_params, face_start, faces, env_pad, env_active, env_reach,
             pair_a, pair_b, pair_pad, pair_reach, pair_only, core_body_first, core_body_count, core_first, core_count,
             core_radius, core_vertices, env_vert_start, env_vertices):
    """Per configuration, in order: certified free? A certified configuration (``_anchor``) also
    certifies the later ones its margins cover (``_covered``), so consecutive path samples mostly
    cost a weighted distance in joint space. ``bounds``: the rows of path k are
    ``bounds[k]:bounds[k + 1]``; ``lines``: per row, the id of the straight piece it lies on, in order
    (consecutive rows with one id are collinear); ``stop``: a path ends at its first configuration left
    unproved (its rest stay False); ``ahead``: try certificates ahead of the first uncovered sample
    (below).

    What a certificate covers is convex in ``q`` (``_covered``: bounds on weighted L1 distances from its
    configuration), so of the samples of one straight piece it covers one run: its end is found by
    doubling and bisection, not sample by sample, and the samples behind a certificate tried ahead
    are covered when each piece's first and last are."""
    n, dof = q.shape
    run_end = _run_ends(lines, bounds)
    nb = kinds.shape[0]
    ns = sph_center.shape[0]
    npair = pair_a.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    poses = np.empty((nb, 4, 4))
    axis_point = np.empty((nb, 3))
    axis_dir = np.empty((nb, 3))
    world = np.empty((ns, 3))
    bworld = np.empty((nb, 3))
    p = np.empty(3)
    dq = np.empty(dof)
    margin, arm = np.empty(ns), np.empty((ns, dof))
    pair_margin, pair_arm = np.empty(npair), np.empty((npair, dof))
    body_margin, body_arm = np.empty(nb), np.empty((nb, dof))
    hull_margin, hull_arm = np.empty(nb), np.empty((nb, dof))
    pair_hull = np.zeros(npair, dtype=np.bool_)
    va, vb, vu = np.empty(3), np.empty(3), np.empty(3)
    todo = np.empty((nb * env_kind.shape[0] + npair, 3), dtype=np.int64)
    todo_v = np.empty(nb * env_kind.shape[0] + npair)
    for k in range(bounds.shape[0] - 1):
        i, end = bounds[k], bounds[k + 1]
        anchor = -1  # each path on its own: a batch's verdicts and costs are each path's alone
        look = 0  # how far ahead of an uncovered sample the next certificate is tried (see below)
        while i < end:
            if anchor >= 0 and _covered(q[i], q[anchor], margin, arm, pair_margin, pair_arm, body_margin, body_arm,
                                        body_first, body_count, hull_margin, hull_arm, dq):
                # the covered samples of i's straight piece: one run from i (doubling, then bisection)
                lo, step, last = i, 1, run_end[i]
                hi = last
                while lo + step < last:
                    if not _covered(q[lo + step], q[anchor], margin, arm, pair_margin, pair_arm, body_margin,
                                    body_arm, body_first, body_count, hull_margin, hull_arm, dq):
                        hi = lo + step
                        break
                    lo += step
                    step *= 2
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if _covered(q[mid], q[anchor], margin, arm, pair_margin, pair_arm, body_margin, body_arm,
                                body_first, body_count, hull_margin, hull_arm, dq):
                        lo = mid
                    else:
                        hi = mid
                for m in range(i, lo + 1):
                    ok[m] = True
                i = lo + 1
                continue
            if anchor >= 0 and ahead:  # two thirds of the samples the last certificate covered after its own
                look = 2 * (i - 1 - anchor) // 3
            anchor = -1
            # A certificate reaches behind its configuration about as far as ahead: one tried ``look``
            # samples ahead that also covers the samples back to here covers more than one here
            # (``benchmarks/probes/check_order.py``). Where it does not reach back (the margins
            # shrink), or proves nothing, the certificate is tried here instead.
            j = min(i + look, end - 1)
            while True:  # at j (ahead), and where that fails, here
                _fk_frames(q[j], kinds, parents, q_index, X_PF, X_MC, axes, X_root, poses, axis_point, axis_dir)
                good = _anchor(poses, axis_point, axis_dir, kinds, parents, q_index, sph_body, sph_center,
                               sph_radius, body_center, body_radius, body_first, body_count, env_kind, env_rot,
                               env_trans, env_params, face_start, faces, env_pad, env_active, env_reach, pair_a,
                               pair_b, pair_pad, pair_reach, pair_only, core_body_first, core_body_count, core_first,
                               core_count, core_radius, core_vertices, env_vert_start, env_vertices, world, bworld,
                               p, va, vb, vu, todo, todo_v, margin, arm, pair_margin, pair_arm, body_margin,
                               body_arm, hull_margin, hull_arm, pair_hull)
                m = i
                while good and m < j:  # each straight piece's first and last sample behind j (convexity)
                    last = min(run_end[m], j) - 1
                    good = _covered(q[m], q[j], margin, arm, pair_margin, pair_arm, body_margin, body_arm,
                                    body_first, body_count, hull_margin, hull_arm, dq)
                    if good and last > m:
                        good = _covered(q[last], q[j], margin, arm, pair_margin, pair_arm, body_margin, body_arm,
                                        body_first, body_count, hull_margin, hull_arm, dq)
                    m = last + 1
                if good or j == i:
                    break
                j = i
            if good:
                for m in range(i, j + 1):
                    ok[m] = True
                anchor = j
                i = j + 1
            else:  # (the margins were overwritten part way: no certificate stands)
                look = 0
                i = end if stop else i + 1
    return ok


class Certifier:
    """The certificates of one scene; ``Certifier.for_scene`` returns None where the scene has a
    shape without a conservative cover (a half space on the robot) or a joint the kinematics does
    not know: that scene's checks all go to Drake."""

    def __init__(self, scene: Scene, *, shapes: bool = True, ahead: bool = True):
        """``shapes``: where a sphere misses, bound the shapes themselves (``hull_distance``); False:
        the spheres alone decide (for comparisons). ``ahead``: along a path, try each certificate
        ahead of the first sample the last one left, so that it covers the samples behind it too;
        False: at that sample (for comparisons)."""
        self.ahead = bool(ahead)
        from pydrake.multibody.tree import BodyIndex

        from pc_drake.scene.kinematics import TorchKinematics

        if scene.plant.num_positions(scene.robot_instance) != scene.plant.num_positions():
            raise UnsupportedShape("positions outside the robot: the environment would move with q")
        import torch

        kin = TorchKinematics.from_scene(scene, dtype=torch.float64)
        self.kinematics_body_names = list(kin.body_names)
        """The bodies of ``kinematics`` (and of the sphere cover's ``body`` indices), in order."""
        self.kinematics = (np.asarray(kin.kinds, dtype=np.int64), np.asarray(kin.parents, dtype=np.int64),
                           np.asarray(kin.q_index, dtype=np.int64), kin.X_PF.double().numpy().copy(),
                           kin.X_MC.double().numpy().copy(), kin.axes.double().numpy().copy(),
                           kin.X_root.double().numpy().copy())
        cover = SphereCover.from_scene(scene, kin.body_names)
        order = np.argsort(cover.body, kind="stable")  # each body's spheres in one run
        self.sph_body, self.sph_center, self.sph_radius = cover.body[order], cover.center[order], cover.radius[order]
        nb = len(kin.body_names)
        self.body_count = np.bincount(self.sph_body, minlength=nb).astype(np.int64)
        self.body_first = np.concatenate([[0], np.cumsum(self.body_count)[:-1]]).astype(np.int64)
        self.body_center, self.body_radius = cover.bounds()
        env = EnvironmentPrimitives.from_scene(scene)
        self.env = env
        self.cores = RobotCores.from_scene(scene, kin.body_names) if shapes else RobotCores.none(len(kin.body_names))
        self.env_vert_start, self.env_vertices = environment_vertices(scene, env)
        plant, checker = scene.plant, scene.checker
        filtered = np.asarray(checker.GetFilteredCollisionMatrix())
        padding = np.asarray(checker.GetPaddingMatrix())
        plant_index = [int(plant.GetBodyByName(n, scene.robot_instance).index()) for n in kin.body_names]
        env_index = [int(b.index()) for b in env.body]
        # filtered: 1 never checked, 0 checked, -1 same robot body (the checker's convention)
        self.env_active = np.array([[filtered[i, j] == 0 for j in env_index] for i in plant_index],
                                   dtype=np.bool_).reshape(nb, len(env))
        self.env_pad = np.array([[padding[i, j] for j in env_index] for i in plant_index]).reshape(nb, len(env))
        pairs = [(a, c) for a in range(nb) for c in range(a + 1, nb)
                 if filtered[plant_index[a], plant_index[c]] == 0 and self.body_count[a] and self.body_count[c]]
        self.pair_a = np.array([a for a, _ in pairs], dtype=np.int64)
        self.pair_b = np.array([c for _, c in pairs], dtype=np.int64)
        self.pair_pad = np.array([padding[plant_index[a], plant_index[c]] for a, c in pairs], dtype=float)
        # robot bodies without spheres but with checked pairs would be unseen: refuse to certify then
        shapeless = [kin.body_names[b] for b in range(nb) if self.body_count[b] == 0
                     and _has_proximity(scene, plant.get_body(BodyIndex(plant_index[b])))]
        if shapeless:  # pragma: no cover - SphereCover covers every proximity geometry of a body
            raise UnsupportedShape(f"bodies without a cover: {shapeless}")
        # how fast a pair can close per unit of joint motion: a body's sphere centres move at most its
        # lever arms (the margin module's, each body's radius taken over its geometry and its spheres'
        # centres); two robot bodies only by the joints that move one of them and not the other
        reach = {name: float(np.linalg.norm(self.sph_center[self.sph_body == b], axis=1).max())
                 for b, name in enumerate(kin.body_names) if self.body_count[b]}
        table = body_lever_arms(scene, extra_radii=reach)
        arms = np.stack([table[name] for name in kin.body_names])  # (bodies, dof)
        self.cap = CAP_SAMPLES * float(scene.path_resolution)
        self.pair_only = np.zeros((len(pairs), scene.dof), dtype=np.int64)
        downstream = _downstream_dofs(self.kinematics[0], self.kinematics[1], self.kinematics[2], scene.dof)
        for j, (a, c) in enumerate(pairs):
            self.pair_only[j, downstream[a] & ~downstream[c]] = 1
            self.pair_only[j, downstream[c] & ~downstream[a]] = 2
        self.env_speed = np.maximum(np.linalg.norm(arms, axis=1), 1e-9)
        moves = arms > 0
        self.pair_speed = np.array([max(float(np.sqrt(np.sum((arms[c] * (moves[c] & ~moves[a])) ** 2)
                                                      + np.sum((arms[a] * (moves[a] & ~moves[c])) ** 2))), 1e-9)
                                    for a, c in pairs], dtype=float)

        self.env_reach = self.cap * self.env_speed
        self.pair_reach = self.cap * self.pair_speed
        self._kernel_args = None

    @classmethod
    def for_scene(cls, scene: Scene) -> "Certifier | None":
        try:
            return cls(scene)
        except (UnsupportedShape, NotImplementedError):
            return None

    @property
    def num_spheres(self) -> int:
        return len(self.sph_radius)

    def kernel_inputs(self) -> tuple[bool, tuple]:
        """``ahead`` and the scene's arrays, as the certificate kernel ``_certify`` takes them after its
        first four arguments (for a compiled caller: ``planning.compiled_joins``)."""
        self._pack()
        return self.ahead, self._kernel_args

    def _run(self, q: np.ndarray, stop: bool, bounds: np.ndarray | None = None,
             lines: np.ndarray | None = None) -> np.ndarray:
        if bounds is None:
            bounds = np.array([0, len(q)], dtype=np.int64)
        # (no straight pieces known: each configuration its own)
        lines = np.arange(len(q), dtype=np.int64) if lines is None else np.ascontiguousarray(lines, dtype=np.int64)
        self._pack()
        return _certify(q, bounds, lines, stop, self.ahead, *self._kernel_args)

    def _pack(self) -> None:
        if self._kernel_args is None:  # the scene's arrays, once (a call cost ~10 us of Python before)
            e = self.env
            self._kernel_args = (*self.kinematics, self.sph_body, self.sph_center, self.sph_radius, self.body_center,
                                 self.body_radius, self.body_first, self.body_count, e.kind, e.rotation, e.translation,
                                 e.params, e.face_start, e.faces, self.env_pad, self.env_active, self.env_reach,
                                 self.pair_a, self.pair_b, self.pair_pad, self.pair_reach, self.pair_only,
                                 *self._hulls())

    def _hulls(self) -> tuple:
        c = self.cores
        return (c.body_first, c.body_count, c.first, c.count, c.radius, c.vertices, self.env_vert_start,
                self.env_vertices)

    def certified(self, q) -> np.ndarray:
        """``(B, dof)`` joint positions -> ``(B,)`` bool: proved free (False: not proved, ask Drake)."""
        q = np.atleast_2d(np.asarray(q, float))
        if len(q) == 0:
            return np.zeros(0, dtype=bool)
        return self._run(q, False)

    def proves_free(self, q, collinear: bool = False) -> bool:
        """Whether every configuration of ``(B, dof)`` is certified (stops at the first that is not);
        ``collinear``: they are the samples of one straight segment, in order."""
        q = np.atleast_2d(np.asarray(q, float))
        return bool(self._run(q, True, lines=np.zeros(len(q), dtype=np.int64) if collinear else None).all())

    def walk(self, samples: list[np.ndarray], lines: list[np.ndarray] | None = None) -> np.ndarray:
        """Each path's samples ``(M_i, dof)`` certified in order up to the first that is not:
        ``(len(samples),)`` int, the index of that sample (``M_i`` where the whole path is proved).
        ``lines``: per path, each sample's straight piece: consecutive samples with one id must lie on
        one straight segment, in order along it (``PathChecks.densify``'s segment indices), since the
        walk then proves the samples between two it covers without testing them; None: no two taken
        as collinear."""
        if not samples:
            return np.zeros(0, dtype=np.int64)
        lengths = np.array([len(x) for x in samples], dtype=np.int64)
        if lines is not None and (len(lines) != len(samples) or any(len(a) != n for a, n in zip(lines, lengths))):
            raise ValueError("walk: lines must give one id per sample of each path")
        bounds = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        ok = self._run(np.ascontiguousarray(np.concatenate(samples), dtype=float), True, bounds,
                       None if lines is None else np.concatenate(lines))
        out = lengths.copy()
        bad = np.nonzero(~ok)[0]  # (a path's samples after its first unproved one stay False too)
        if len(bad):
            owner = np.searchsorted(bounds, bad, side="right") - 1
            np.minimum.at(out, owner, bad - bounds[owner])
        return out

    def anchor(self, q) -> dict | None:
        """The certificate at one configuration ``(dof,)`` (None where it proves nothing): per sphere its
        ``margin`` and lever arms ``arm (spheres, dof)``, per tested body pair ``pair_margin`` and
        ``pair_arm`` (``_anchor``); for tests and for a look inside."""
        q = np.asarray(q, float)
        nb, ns, npair, dof = len(self.body_count), self.num_spheres, len(self.pair_a), len(q)
        poses, axis_point, axis_dir = np.empty((nb, 4, 4)), np.empty((nb, 3)), np.empty((nb, 3))
        _fk_frames(q, *self.kinematics, poses, axis_point, axis_dir)
        out = {"margin": np.empty(ns), "arm": np.empty((ns, dof)), "pair_margin": np.empty(npair),
               "pair_arm": np.empty((npair, dof)), "body_margin": np.empty(nb), "body_arm": np.empty((nb, dof)),
               "hull_margin": np.empty(nb), "hull_arm": np.empty((nb, dof)), "pair_hull": np.zeros(npair, dtype=bool)}
        e = self.env
        ok = _anchor(poses, axis_point, axis_dir, *self.kinematics[:3], self.sph_body, self.sph_center, self.sph_radius,
                     self.body_center, self.body_radius, self.body_first, self.body_count, e.kind, e.rotation,
                     e.translation, e.params, e.face_start, e.faces, self.env_pad, self.env_active, self.env_reach,
                     self.pair_a, self.pair_b, self.pair_pad, self.pair_reach, self.pair_only, *self._hulls(),
                     np.empty((ns, 3)), np.empty((nb, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                     np.empty((nb * len(e.kind) + npair, 3), dtype=np.int64), np.empty(nb * len(e.kind) + npair),
                     out["margin"], out["arm"], out["pair_margin"],
                     out["pair_arm"], out["body_margin"], out["body_arm"], out["hull_margin"], out["hull_arm"],
                     out["pair_hull"])
        return out if ok else None


def _downstream_dofs(kinds, parents, q_index, dof: int) -> np.ndarray:
    """``(bodies, dof)`` bool: the joint coordinates that move each body (its joints to the root)."""
    out = np.zeros((len(kinds), dof), dtype=bool)
    for b in range(len(kinds)):
        i = b
        while i >= 0:
            if kinds[i] in (0, 1):
                out[b, q_index[i]] = True
            i = parents[i]
    return out


def _has_proximity(scene: Scene, body) -> bool:
    from pydrake.geometry import Role

    frame = scene.plant.GetBodyFrameIdIfExists(body.index())
    inspector = scene.diagram.scene_graph().model_inspector()
    return frame is not None and len(inspector.GetGeometries(frame, Role.kProximity)) > 0
