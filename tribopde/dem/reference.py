"""Plain numpy/Python reference of :func:`tribopde.dem.kernels.run_steps` (slow; for small systems).

Same scheme, built independently: every step all pairs closer than d + 4 v_max dt are found by brute
force (numpy, O(N^2)), their first contact times are computed vectorised, and the contacts are resolved
in time order with :mod:`heapq`, re-testing every particle whose velocity changed against all its
candidates and the walls, and discarding queued events of particles that changed since.  The collision
operators themselves (:func:`~tribopde.dem.kernels.collide_pair`, :func:`~tribopde.dem.kernels.collide_wall`)
are the kernels' functions run as plain Python.  On the same start the two backends resolve the same
contacts in the same order, so they agree to round-off.
"""
import heapq

import numpy as np

from . import kernels as K

_collide_pair = K.collide_pair.py_func
_collide_wall = K.collide_wall.py_func


def _min_image(r, box, periodic):
    return np.where(periodic, r - box * np.floor(r / box + 0.5), r)


def contact_times(p, others, pos, vel, tl, box, periodic, d2):
    """First contact times of particle p with each particle in ``others`` (inf if none)."""
    t0 = np.maximum(tl[p], tl[others])
    rm = pos[others] + vel[others] * (t0 - tl[others])[:, None]
    rp = pos[p] + vel[p] * (t0 - tl[p])[:, None]
    r = _min_image(rm - rp, box, periodic)
    v = vel[others] - vel[p]
    b = r[:, 0] * v[:, 0] + r[:, 1] * v[:, 1] + r[:, 2] * v[:, 2]
    v2 = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2]
    c = r[:, 0] * r[:, 0] + r[:, 1] * r[:, 1] + r[:, 2] * r[:, 2] - d2
    disc = b * b - v2 * c
    ok = (b < 0) & (disc > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        tc = np.where(ok, c / (-b + np.sqrt(np.where(ok, disc, 0.0))), np.inf)
    return t0 + np.maximum(tc, 0.0)


def wall_time(p, pos, vel, tl, x_lo, x_hi):
    vx = vel[p, 0]
    if vx < 0:
        return tl[p] + max(pos[p, 0] - x_lo, 0.0) / (-vx), 0
    if vx > 0:
        return tl[p] + max(x_hi - pos[p, 0], 0.0) / vx, 1
    return np.inf, 0


def candidates(pos, vel, box, periodic, d, dt):
    """Neighbour lists (list of index arrays) of all pairs closer than d + 4 v_max dt."""
    vmax = np.sqrt((vel ** 2).sum(axis=1)).max()
    rc = d + 4 * vmax * dt
    r = _min_image(pos[None, :, :] - pos[:, None, :], box, periodic)
    close = (r ** 2).sum(axis=2) < rc * rc
    np.fill_diagonal(close, False)
    return [np.flatnonzero(row) for row in close]


def run_steps(nsteps, dt, pos, vel, q, unwrap, verlet, box, periodic, walls, prm, E_ext, use_mesh, E, G, h,
              ncell, xdep, qdep, acc, cnt, hist):
    """Same contract as :func:`tribopde.dem.kernels.run_steps` (the near-list tuple is passed through)."""
    n = len(pos)
    d = prm[0]
    d2 = d * d
    x_lo, x_hi = 0.5 * d, box[0] - 0.5 * d
    jkin = np.zeros((n, 3))
    for _ in range(nsteps):
        tl = np.zeros(n)
        ver = np.zeros(n, np.int64)
        near = candidates(pos, vel, box, periodic, d, dt)
        heap = []
        for p in range(n):
            up = near[p][near[p] > p]
            if len(up):
                tc = contact_times(p, up, pos, vel, tl, box, periodic, d2)
                for m, t in zip(up[tc < dt], tc[tc < dt]):
                    heap.append((float(t), p, int(m), 0, 0))
            if walls:
                tw, side = wall_time(p, pos, vel, tl, x_lo, x_hi)
                if tw < dt:
                    heap.append((float(tw), p, -1 - side, 0, 0))
        heapq.heapify(heap)
        while heap:
            t, p, m, cp, cm = heapq.heappop(heap)
            if ver[p] != cp or (m >= 0 and ver[m] != cm):
                cnt[K.C_STALE] += 1
                continue
            if m >= 0:
                if not _collide_pair(p, m, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h, ncell,
                                     xdep, qdep, acc, hist):
                    continue
                cnt[K.C_NCOLL] += 1
                ver[p] += 1
                ver[m] += 1
                changed = (p, m)
            else:
                side = -1 - m
                if not _collide_wall(p, side, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h,
                                     ncell, xdep, qdep, acc):
                    continue
                cnt[K.C_NWALL0 + side] += 1
                ver[p] += 1
                changed = (p,)
            for s in changed:
                others = near[s]
                if len(others):
                    tc = contact_times(s, others, pos, vel, tl, box, periodic, d2)
                    for o, to in zip(others[tc < dt], tc[tc < dt]):
                        heapq.heappush(heap, (float(to), s, int(o), int(ver[s]), int(ver[o])))
                if walls:
                    tw, side = wall_time(s, pos, vel, tl, x_lo, x_hi)
                    if tw < dt:
                        heapq.heappush(heap, (float(tw), s, -1 - side, int(ver[s]), 0))
        rest = dt - tl
        jkin += q[:, None] * vel * rest[:, None]
        x = pos + vel * rest[:, None]
        w = np.where(periodic, np.floor(x / box), 0.0)
        pos[:] = x - w * box
        unwrap += w.astype(np.int64)
    acc[K.A_JKIN:K.A_JKIN + 3] += jkin.sum(axis=0)
    return verlet
