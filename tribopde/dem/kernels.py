"""Numba kernels of the hard-sphere DEM: Verlet lists, exact in-step event resolution, tribocharging.

The scheme is the time-driven one of the paper's Appendix B (Eqs. B1-B7) made exact
(dem-reference.md): within a step of length dt every particle p carries the time tl[p] of its last
velocity change and its position pos[p] at that time.  Each candidate pair is tested from
t0 = max(tl[p], tl[m]) with the current velocities; the first contact time is the smaller root of
|r + v t| = d.  Contacts are resolved in time order from a binary heap; a particle whose velocity
changed is re-tested against its whole near list and the walls ("re-sweep"), and queued events of a
particle that has changed since are discarded (per-particle change counters: "re-validation").
So several collisions of one particle in one step are resolved exactly, as in an event-driven code.

Near lists are Verlet lists with skin s: a pair is listed if its distance is below d + s when the list
is built, and the list is rebuilt before any particle can have moved s/2 since then.

Collision rule (B2, B3) with k the unit vector from particle 1 to particle 2 and v_n = (c1 - c2).k > 0:
    c1 -= (1 + e)/2 v_n k,   c2 += (1 + e)/2 v_n k.
Charge passed from 1 to 2 (closures.md section 1, the paper's Eq. 2.30/B5 with the corrected sign):
    linear:       dq = A beta,                              beta = eps0 E.k + (q1 - q2)/(pi d^2)
    exponential:  dq = (beta/a_q) (1 - exp(-a_q A)),        a_q = 2/(pi d^2)
(the exponential form solves d(dq)/dA = beta - a_q dq, the equalisation acting during the contact).
Wall impact (k = wall normal into the flow, v_n = -c.k, image charge -q):
    beta_w = 2 (q_eq - q)/(pi d^2) + eps0 E_w.k,  dq = A_w beta_w  or  (beta_w/a_q)(1 - exp(-a_q A_w)),
which relaxes q to q_eq as q+ - q_eq = (1 - 2A_w/(pi d^2))(q - q_eq) (linear) or exp(-2A_w/(pi d^2)) (q - q_eq).
A = a0 v_n^(4/5) with a0 from :mod:`tribopde.closures.hertz` (r* = d/4, m* = m/2 for pairs; r* = d/2,
m* = m for the wall).  E is the imposed uniform field plus, with Poisson feedback, the mesh field
interpolated at the contact point minus the mesh field of the colliding particles' own charges.
"""
import math
import os

import numpy as np
from numba import njit, prange

from ..materials import EPS0

# float accumulators (acc[...]); time integrals are in C m (currents times volume and time)
A_SUM_VN, A_SUM_VN2, A_SUM_AREA, A_SUM_VN_W, A_SUM_AREA_W = 0, 1, 2, 3, 4
A_JCOLL = 5       # 5, 6, 7: sum over collisions of dq_(1->2) (x2 - x1)
A_JKIN = 8        # 8, 9, 10: time integral of sum_i q_i c_i
A_DQ_WALL = 11    # 11, 12: charge given to particles by the wall at x = 0 and at x = Lx
A_MAX_OVERLAP = 13  # largest (d - r)/d met when a pair is tested
N_ACC = 14
# integer counters (cnt[...])
C_NCOLL, C_NWALL0, C_NWALL1, C_REBUILDS, C_SKIN_VIOLATIONS, C_STALE = 0, 1, 2, 3, 4, 5
N_CNT = 6

INF = np.inf
_PARALLEL = os.environ.get("TRIBOPDE_DEM_PARALLEL", "1") == "1"


# ----------------------------------------------------------------------------------------------------
# geometry


@njit(cache=True, inline="always")
def _min_image(dx, L, periodic):
    """Nearest periodic image of a separation with |dx| < 3L/2 (positions are wrapped every step)."""
    if periodic:
        if dx > 0.5 * L:
            dx -= L
        elif dx < -0.5 * L:
            dx += L
    return dx


@njit(cache=True)
def pair_contact_time(p, m, pos, vel, tl, box, periodic, d2):
    """Earliest t >= max(tl_p, tl_m) with |x_m(t) - x_p(t)| = d while approaching, else inf."""
    t0 = max(tl[p], tl[m])
    rx = _min_image(pos[m, 0] + vel[m, 0] * (t0 - tl[m]) - pos[p, 0] - vel[p, 0] * (t0 - tl[p]), box[0], periodic[0])
    ry = _min_image(pos[m, 1] + vel[m, 1] * (t0 - tl[m]) - pos[p, 1] - vel[p, 1] * (t0 - tl[p]), box[1], periodic[1])
    rz = _min_image(pos[m, 2] + vel[m, 2] * (t0 - tl[m]) - pos[p, 2] - vel[p, 2] * (t0 - tl[p]), box[2], periodic[2])
    vx = vel[m, 0] - vel[p, 0]
    vy = vel[m, 1] - vel[p, 1]
    vz = vel[m, 2] - vel[p, 2]
    b = rx * vx + ry * vy + rz * vz
    if b >= 0.0:
        return INF
    v2 = vx * vx + vy * vy + vz * vz
    c = rx * rx + ry * ry + rz * rz - d2
    disc = b * b - v2 * c
    if disc <= 0.0:
        return INF
    tc = c / (-b + math.sqrt(disc))  # smaller root, without cancellation
    if tc < 0.0:  # touching to round-off and approaching: collide now
        tc = 0.0
    return t0 + tc


@njit(cache=True)
def wall_contact_time(p, pos, vel, tl, x_lo, x_hi):
    """(time, side) of the next wall contact of p (centre reaching x_lo = d/2 or x_hi = Lx - d/2)."""
    vx = vel[p, 0]
    if vx < 0.0:
        return tl[p] + max(pos[p, 0] - x_lo, 0.0) / (-vx), 0
    if vx > 0.0:
        return tl[p] + max(x_hi - pos[p, 0], 0.0) / vx, 1
    return INF, 0


# ----------------------------------------------------------------------------------------------------
# mesh field (cloud-in-cell) and the field of one particle's own deposited charge


@njit(cache=True, inline="always")
def _cic(x, h, n, periodic):
    """Lower node, upper node and upper weight of coordinate x on a mesh of spacing h.
    Periodic: nodes 0..n-1 wrapping; bounded: nodes 0..n (node n at the far wall)."""
    s = x / h
    i0 = math.floor(s)
    f = s - i0
    if periodic:
        i0 = i0 % n
        return i0, (i0 + 1) % n, f
    if i0 < 0:
        i0, f = 0, 0.0
    elif i0 > n - 1:
        i0, f = n - 1, 1.0
    return i0, i0 + 1, f


@njit(cache=True)
def mesh_field_along(xc, yc, zc, kx, ky, kz, E, h, ncell, periodic):
    """k.E(x) with E (3, nodes...) interpolated by cloud-in-cell at (xc, yc, zc)."""
    ix0, ix1, fx = _cic(xc, h[0], ncell[0], periodic[0])
    iy0, iy1, fy = _cic(yc, h[1], ncell[1], True)
    iz0, iz1, fz = _cic(zc, h[2], ncell[2], True)
    s = 0.0
    for a in range(2):
        ix = ix0 if a == 0 else ix1
        wx = 1.0 - fx if a == 0 else fx
        for b in range(2):
            iy = iy0 if b == 0 else iy1
            wy = 1.0 - fy if b == 0 else fy
            for c in range(2):
                iz = iz0 if c == 0 else iz1
                w = wx * wy * ((1.0 - fz) if c == 0 else fz)
                s += w * (kx * E[0, ix, iy, iz] + ky * E[1, ix, iy, iz] + kz * E[2, ix, iy, iz])
    return s


@njit(cache=True)
def self_field_along(p, xc, yc, zc, kx, ky, kz, xdep, qdep, G, h, ncell, periodic):
    """k.E at (xc, yc, zc) of the mesh field of particle p's own charge qdep[p], deposited at xdep[p].

    G is the mesh response to a unit charge on one node: periodic, G[c, dx, dy, dz] with node offsets
    taken modulo the mesh; bounded in x, G[c, sx, ox, dy, dz] for a source on x-node sx and a target on
    x-node sx + ox - R (R = (G.shape[2] - 1)/2)."""
    q = qdep[p]
    if q == 0.0:
        return 0.0
    sx0, sx1, gx = _cic(xdep[p, 0], h[0], ncell[0], periodic[0])
    sy0, sy1, gy = _cic(xdep[p, 1], h[1], ncell[1], True)
    sz0, sz1, gz = _cic(xdep[p, 2], h[2], ncell[2], True)
    tx0, tx1, fx = _cic(xc, h[0], ncell[0], periodic[0])
    ty0, ty1, fy = _cic(yc, h[1], ncell[1], True)
    tz0, tz1, fz = _cic(zc, h[2], ncell[2], True)
    ny, nz = ncell[1], ncell[2]
    R = (G.shape[2] - 1) // 2
    s = 0.0
    for a in range(2):
        sx = sx0 if a == 0 else sx1
        wsx = 1.0 - gx if a == 0 else gx
        for b in range(2):
            sy = sy0 if b == 0 else sy1
            wsy = 1.0 - gy if b == 0 else gy
            for c in range(2):
                sz = sz0 if c == 0 else sz1
                ws = wsx * wsy * ((1.0 - gz) if c == 0 else gz)
                for a2 in range(2):
                    tx = tx0 if a2 == 0 else tx1
                    wtx = 1.0 - fx if a2 == 0 else fx
                    for b2 in range(2):
                        ty = ty0 if b2 == 0 else ty1
                        wty = 1.0 - fy if b2 == 0 else fy
                        dy = (ty - sy) % ny
                        for c2 in range(2):
                            tz = tz0 if c2 == 0 else tz1
                            w = ws * wtx * wty * ((1.0 - fz) if c2 == 0 else fz)
                            dz = (tz - sz) % nz
                            if periodic[0]:
                                dx = (tx - sx) % ncell[0]
                                s += w * (kx * G[0, dx, dy, dz, 0] + ky * G[1, dx, dy, dz, 0]
                                          + kz * G[2, dx, dy, dz, 0])
                            else:
                                ox = tx - sx + R
                                if 0 <= ox <= 2 * R:
                                    s += w * (kx * G[0, sx, ox, dy, dz] + ky * G[1, sx, ox, dy, dz]
                                              + kz * G[2, sx, ox, dy, dz])
    return q * s


# ----------------------------------------------------------------------------------------------------
# the two collision operators


@njit(cache=True)
def _advance_to(p, t, pos, vel, q, tl, acc):
    dt = t - tl[p]
    for c in range(3):
        acc[A_JKIN + c] += q[p] * vel[p, c] * dt
        pos[p, c] += vel[p, c] * dt
    tl[p] = t


@njit(cache=True)
def collide_pair(p, m, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h, ncell, xdep, qdep,
                 acc, hist):
    """Resolve the contact of p ("1") and m ("2") at time t; returns False if they do not approach.

    prm = (d, e, e_w, a0_pp, a0_pw, q_eq, exponential, equalise, hist_bin)."""
    d, e, a0 = prm[0], prm[1], prm[3]
    _advance_to(p, t, pos, vel, q, tl, acc)
    _advance_to(m, t, pos, vel, q, tl, acc)
    rx = _min_image(pos[m, 0] - pos[p, 0], box[0], periodic[0])
    ry = _min_image(pos[m, 1] - pos[p, 1], box[1], periodic[1])
    rz = _min_image(pos[m, 2] - pos[p, 2], box[2], periodic[2])
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    kx, ky, kz = rx / r, ry / r, rz / r
    vn = (vel[p, 0] - vel[m, 0]) * kx + (vel[p, 1] - vel[m, 1]) * ky + (vel[p, 2] - vel[m, 2]) * kz
    if vn <= 0.0:
        return False
    jn = 0.5 * (1.0 + e) * vn
    vel[p, 0] -= jn * kx
    vel[p, 1] -= jn * ky
    vel[p, 2] -= jn * kz
    vel[m, 0] += jn * kx
    vel[m, 1] += jn * ky
    vel[m, 2] += jn * kz
    area = a0 * vn ** 0.8
    Ek = E_ext[0] * kx + E_ext[1] * ky + E_ext[2] * kz
    if use_mesh:
        xc = pos[p, 0] + 0.5 * d * kx
        yc = pos[p, 1] + 0.5 * d * ky
        zc = pos[p, 2] + 0.5 * d * kz
        if periodic[0]:
            xc -= box[0] * math.floor(xc / box[0])
        yc -= box[1] * math.floor(yc / box[1])
        zc -= box[2] * math.floor(zc / box[2])
        Ek += (mesh_field_along(xc, yc, zc, kx, ky, kz, E, h, ncell, periodic)
               - self_field_along(p, xc, yc, zc, kx, ky, kz, xdep, qdep, G, h, ncell, periodic)
               - self_field_along(m, xc, yc, zc, kx, ky, kz, xdep, qdep, G, h, ncell, periodic))
    beta = EPS0 * Ek
    inv_pd2 = 1.0 / (math.pi * d * d)
    if prm[7] != 0.0:
        beta += (q[p] - q[m]) * inv_pd2
        if prm[6] != 0.0:
            aq = 2.0 * inv_pd2
            dq = beta / aq * (1.0 - math.exp(-aq * area))
        else:
            dq = beta * area
    else:
        dq = beta * area
    q[p] -= dq
    q[m] += dq
    acc[A_JCOLL] += dq * rx
    acc[A_JCOLL + 1] += dq * ry
    acc[A_JCOLL + 2] += dq * rz
    acc[A_SUM_VN] += vn
    acc[A_SUM_VN2] += vn * vn
    acc[A_SUM_AREA] += area
    b = int(vn / prm[8])
    if b < hist.shape[0]:
        hist[b] += 1
    overlap = (d - r) / d
    if overlap > acc[A_MAX_OVERLAP]:
        acc[A_MAX_OVERLAP] = overlap
    return True


@njit(cache=True)
def collide_wall(p, side, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h, ncell, xdep, qdep,
                 acc):
    """Resolve the impact of p on the wall at x = 0 (side 0, k = +x) or x = Lx (side 1, k = -x) at time t."""
    d, e_w, a0w, q_eq = prm[0], prm[2], prm[4], prm[5]
    _advance_to(p, t, pos, vel, q, tl, acc)
    kx = 1.0 if side == 0 else -1.0
    vn = -vel[p, 0] * kx
    if vn <= 0.0:
        return False
    vel[p, 0] = -e_w * vel[p, 0]
    area = a0w * vn ** 0.8
    Ek = E_ext[0] * kx
    if use_mesh:
        xc = 0.0 if side == 0 else box[0]
        Ek += (mesh_field_along(xc, pos[p, 1], pos[p, 2], kx, 0.0, 0.0, E, h, ncell, periodic)
               - self_field_along(p, xc, pos[p, 1], pos[p, 2], kx, 0.0, 0.0, xdep, qdep, G, h, ncell, periodic))
    inv_pd2 = 1.0 / (math.pi * d * d)
    beta = 2.0 * (q_eq - q[p]) * inv_pd2 + EPS0 * Ek
    if prm[6] != 0.0:
        aq = 2.0 * inv_pd2
        dq = beta / aq * (1.0 - math.exp(-aq * area))
    else:
        dq = beta * area
    q[p] += dq
    acc[A_DQ_WALL + side] += dq
    acc[A_SUM_VN_W] += vn
    acc[A_SUM_AREA_W] += area
    return True


# ----------------------------------------------------------------------------------------------------
# Verlet lists by linked cells


@njit(cache=True)
def _cells(pos, box, periodic, ncell):
    """Linked cells as a counting sort: members[start[c]:start[c+1]] are the particles of cell c."""
    n = pos.shape[0]
    nc = ncell[0] * ncell[1] * ncell[2]
    cell_of = np.empty(n, np.int64)
    start = np.zeros(nc + 1, np.int64)
    for p in range(n):
        c = 0
        for a in range(3):
            x = pos[p, a]
            if periodic[a]:
                x -= box[a] * math.floor(x / box[a])
            i = int(x / box[a] * ncell[a])
            c = c * ncell[a] + min(max(i, 0), ncell[a] - 1)
        cell_of[p] = c
        start[c + 1] += 1
    for c in range(nc):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, np.int64)
    for p in range(n):
        members[fill[cell_of[p]]] = p
        fill[cell_of[p]] += 1
    return cell_of, start, members


@njit(cache=True)
def _scan_half(p, pos, box, periodic, ncell, cell_of, start, members, rc2, out):
    """Write the neighbours of p closer than sqrt(rc2) found in p's own cell (those after p in it) and in
    the 13 forward neighbour cells, so that every close pair is found exactly once (>= 3 cells per periodic
    side).  Returns their number (which may exceed len(out))."""
    c = cell_of[p]
    cz = c % ncell[2]
    cy = (c // ncell[2]) % ncell[1]
    cx = c // (ncell[1] * ncell[2])
    cap = out.shape[0]
    k = 0
    for ox in range(0, 2):
        ix = cx + ox
        sx = 0.0
        if ix >= ncell[0]:
            if not periodic[0]:
                continue
            ix -= ncell[0]
            sx = box[0]
        for oy in range(-1 if ox > 0 else 0, 2):
            iy = cy + oy
            sy = 0.0
            if iy < 0:
                iy += ncell[1]
                sy = -box[1]
            elif iy >= ncell[1]:
                iy -= ncell[1]
                sy = box[1]
            for oz in range(-1 if (ox > 0 or oy > 0) else 0, 2):
                iz = cz + oz
                sz = 0.0
                if iz < 0:
                    iz += ncell[2]
                    sz = -box[2]
                elif iz >= ncell[2]:
                    iz -= ncell[2]
                    sz = box[2]
                own = ox == 0 and oy == 0 and oz == 0
                cc = (ix * ncell[1] + iy) * ncell[2] + iz
                for s in range(start[cc], start[cc + 1]):
                    m = members[s]
                    if own and m <= p:
                        continue
                    rx = pos[m, 0] + sx - pos[p, 0]
                    ry = pos[m, 1] + sy - pos[p, 1]
                    rz = pos[m, 2] + sz - pos[p, 2]
                    if rx * rx + ry * ry + rz * rz < rc2:
                        if k < cap:
                            out[k] = m
                        k += 1
    return k


@njit(cache=True, parallel=_PARALLEL)
def _scan_all(pos, box, periodic, ncell, cell_of, start, members, rc2, buf, counts):
    for p in prange(pos.shape[0]):
        counts[p] = _scan_half(p, pos, box, periodic, ncell, cell_of, start, members, rc2, buf[p])


@njit(cache=True)
def build_verlet(pos, box, periodic, rcut, ncell):
    """Near lists in CSR form: all neighbours of p are nb[first[p]:first[p+1]] (both directions, for the
    re-sweeps), the neighbours m > p are unb[ufirst[p]:ufirst[p+1]] (each pair once, for the sweep at
    the start of a step).  Positions must be wrapped into the box in the periodic directions."""
    n = pos.shape[0]
    cell_of, start, members = _cells(pos, box, periodic, ncell)
    counts = np.zeros(n, np.int64)
    cap = 16
    while True:
        buf = np.empty((n, cap), np.int64)
        _scan_all(pos, box, periodic, ncell, cell_of, start, members, rcut * rcut, buf, counts)
        most = counts.max() if n > 0 else 0
        if most <= cap:
            break
        cap = 2 * most
    first = np.zeros(n + 1, np.int64)
    ufirst = np.zeros(n + 1, np.int64)
    for p in range(n):
        for k in range(counts[p]):
            m = buf[p, k]
            first[p + 1] += 1
            first[m + 1] += 1
            ufirst[min(p, m) + 1] += 1
    for p in range(n):
        first[p + 1] += first[p]
        ufirst[p + 1] += ufirst[p]
    nb = np.empty(first[n], np.int64)
    unb = np.empty(ufirst[n], np.int64)
    fill = first[:-1].copy()
    ufill = ufirst[:-1].copy()
    for p in range(n):
        for k in range(counts[p]):
            m = buf[p, k]
            nb[fill[p]] = m
            fill[p] += 1
            nb[fill[m]] = p
            fill[m] += 1
            lo, hi = min(p, m), max(p, m)
            unb[ufill[lo]] = hi
            ufill[lo] += 1
    return first, nb, ufirst, unb


# ----------------------------------------------------------------------------------------------------
# event heap (earliest time on top)


@njit(cache=True)
def _heap_push(ht, hp, hm, hcp, hcm, n, t, p, m, cp, cm):
    i = n
    while i > 0:
        parent = (i - 1) >> 1
        if ht[parent] <= t:
            break
        ht[i], hp[i], hm[i], hcp[i], hcm[i] = ht[parent], hp[parent], hm[parent], hcp[parent], hcm[parent]
        i = parent
    ht[i], hp[i], hm[i], hcp[i], hcm[i] = t, p, m, cp, cm
    return n + 1


@njit(cache=True)
def _heap_pop(ht, hp, hm, hcp, hcm, n):
    """Remove the top entry (read it before calling); returns the new size."""
    n -= 1
    t, p, m, cp, cm = ht[n], hp[n], hm[n], hcp[n], hcm[n]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and ht[c + 1] < ht[c]:
            c += 1
        if t <= ht[c]:
            break
        ht[i], hp[i], hm[i], hcp[i], hcm[i] = ht[c], hp[c], hm[c], hcp[c], hcm[c]
        i = c
    if n > 0:
        ht[i], hp[i], hm[i], hcp[i], hcm[i] = t, p, m, cp, cm
    return n


@njit(cache=True)
def _grow(a, size):
    b = np.empty(size, a.dtype)
    b[:a.shape[0]] = a
    return b


@njit(cache=True, parallel=_PARALLEL)
def _initial_times(pos, vel, box, periodic, d2, ufirst, unb, tpair):
    """Contact times from the start of the step (every tl = 0) of the pairs p < m of the upper list:
    the same arithmetic as :func:`pair_contact_time` with t0 = 0 (bit for bit)."""
    for p in prange(pos.shape[0]):
        px, py, pz = pos[p, 0], pos[p, 1], pos[p, 2]
        ux, uy, uz = vel[p, 0], vel[p, 1], vel[p, 2]
        for k in range(ufirst[p], ufirst[p + 1]):
            m = unb[k]
            vx = vel[m, 0] - ux
            vy = vel[m, 1] - uy
            vz = vel[m, 2] - uz
            rx = _min_image(pos[m, 0] - px, box[0], periodic[0])
            ry = _min_image(pos[m, 1] - py, box[1], periodic[1])
            rz = _min_image(pos[m, 2] - pz, box[2], periodic[2])
            b = rx * vx + ry * vy + rz * vz
            tpair[k] = INF
            if b < 0.0:
                v2 = vx * vx + vy * vy + vz * vz
                c = rx * rx + ry * ry + rz * rz - d2
                disc = b * b - v2 * c
                if disc > 0.0:
                    tpair[k] = max(c / (-b + math.sqrt(disc)), 0.0)


@njit(cache=True, parallel=_PARALLEL)
def _finish_step(pos, vel, q, tl, dt, box, periodic, unwrap, jkin):
    """Fly every particle to the end of the step, accumulate int q c dt per particle, wrap positions."""
    n = pos.shape[0]
    for p in prange(n):
        rest = dt - tl[p]
        for c in range(3):
            jkin[p, c] += q[p] * vel[p, c] * rest
            x = pos[p, c] + vel[p, c] * rest
            if periodic[c]:
                w = math.floor(x / box[c])
                x -= w * box[c]
                unwrap[p, c] += w
            pos[p, c] = x
        tl[p] = 0.0


@njit(cache=True)
def _fill_heap(pos, vel, tl, ver, first, nb, tpair, dt, walls, x_lo, x_hi, ht, hp, hm, hcp, hcm):
    """Queue the contacts found at the start of the step (capacity is checked by the caller)."""
    nh = 0
    for p in range(pos.shape[0]):
        ver[p] = 0
        for k in range(first[p], first[p + 1]):
            if tpair[k] < dt:
                nh = _heap_push(ht, hp, hm, hcp, hcm, nh, tpair[k], p, nb[k], 0, 0)
        if walls:
            tw, side = wall_contact_time(p, pos, vel, tl, x_lo, x_hi)
            if tw < dt:
                nh = _heap_push(ht, hp, hm, hcp, hcm, nh, tw, p, -1 - side, 0, 0)
    return nh


@njit(cache=True)
def _resolve(nh, ht, hp, hm, hcp, hcm, dt, pos, vel, q, tl, ver, first, nb, box, periodic, walls, prm, E_ext,
             use_mesh, E, G, h, ncell, xdep, qdep, acc, cnt, hist):
    """Resolve queued contacts in time order, re-sweeping the particles that changed.  Returns the
    number of entries left: 0 when done, > 0 if the heap must grow before going on."""
    cap = ht.shape[0]
    d = prm[0]
    d2 = d * d
    x_lo, x_hi = 0.5 * d, box[0] - 0.5 * d
    while nh > 0:
        p, m = hp[0], hm[0]
        need = nh + first[p + 1] - first[p] + 1
        if m >= 0:
            need += first[m + 1] - first[m] + 1
        if need > cap:
            return nh
        t, cp, cm = ht[0], hcp[0], hcm[0]
        nh = _heap_pop(ht, hp, hm, hcp, hcm, nh)
        if ver[p] != cp or (m >= 0 and ver[m] != cm):
            cnt[C_STALE] += 1
            continue
        if m >= 0:
            if not collide_pair(p, m, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h, ncell,
                                xdep, qdep, acc, hist):
                continue
            cnt[C_NCOLL] += 1
            ver[p] += 1
            ver[m] += 1
        else:
            side = -1 - m
            if not collide_wall(p, side, t, pos, vel, q, tl, box, periodic, prm, E_ext, use_mesh, E, G, h,
                                ncell, xdep, qdep, acc):
                continue
            cnt[C_NWALL0 + side] += 1
            ver[p] += 1
        for a in range(2):  # re-sweep the particles that changed
            s = p if a == 0 else m
            if s < 0:
                continue
            for k in range(first[s], first[s + 1]):
                o = nb[k]
                tc = pair_contact_time(s, o, pos, vel, tl, box, periodic, d2)
                if tc < dt:
                    nh = _heap_push(ht, hp, hm, hcp, hcm, nh, tc, s, o, ver[s], ver[o])
            if walls:
                tw, side = wall_contact_time(s, pos, vel, tl, x_lo, x_hi)
                if tw < dt:
                    nh = _heap_push(ht, hp, hm, hcp, hcm, nh, tw, s, -1 - side, ver[s], 0)
    return 0


@njit(cache=True)
def _needs_rebuild(pos, vel, unwrap, xbuilt, box, skin, dt, cnt):
    """True if a particle may get closer than d to an unlisted one within this step (the list was built
    with distance d + skin, so no particle may move skin/2; the step's motion is bounded by 2 v_max dt)."""
    vmax2 = 0.0
    disp2 = 0.0
    for p in range(pos.shape[0]):
        vmax2 = max(vmax2, vel[p, 0] ** 2 + vel[p, 1] ** 2 + vel[p, 2] ** 2)
        s2 = 0.0
        for c in range(3):
            s2 += (pos[p, c] + unwrap[p, c] * box[c] - xbuilt[p, c]) ** 2
        disp2 = max(disp2, s2)
    if (0.5 * skin) ** 2 < disp2 < INF:  # (inf: no list built yet)
        cnt[C_SKIN_VIOLATIONS] += 1
    return math.sqrt(disp2) + 2.0 * math.sqrt(vmax2) * dt > 0.5 * skin


@njit(cache=True)
def _mark_built(pos, unwrap, box, xbuilt):
    for p in range(pos.shape[0]):
        for c in range(3):
            xbuilt[p, c] = pos[p, c] + unwrap[p, c] * box[c]


@njit(cache=True)
def run_steps(nsteps, dt, pos, vel, q, unwrap, verlet, box, periodic, walls, prm, E_ext, use_mesh, E, G, h,
              ncell, xdep, qdep, acc, cnt, hist):
    """Advance nsteps steps of length dt (see the module docstring).

    verlet = (first, nb, ufirst, unb (see build_verlet), x_built (N, 3) unwrapped positions at the build,
    skin, cell counts (3,));
    returns the (possibly rebuilt) verlet tuple.  acc, cnt, hist accumulate in place."""
    first, nb, ufirst, unb, xbuilt, skin, vcells = verlet
    n = pos.shape[0]
    d = prm[0]
    tl = np.zeros(n, np.float64)
    ver = np.zeros(n, np.int64)
    jkin = np.zeros((n, 3), np.float64)
    cap = 4 * n + 1024
    ht, hp, hm = np.empty(cap, np.float64), np.empty(cap, np.int64), np.empty(cap, np.int64)
    hcp, hcm = np.empty(cap, np.int64), np.empty(cap, np.int64)
    for step in range(nsteps):
        if _needs_rebuild(pos, vel, unwrap, xbuilt, box, skin, dt, cnt):
            first, nb, ufirst, unb = build_verlet(pos, box, periodic, d + skin, vcells)
            _mark_built(pos, unwrap, box, xbuilt)
            cnt[C_REBUILDS] += 1
        if unb.shape[0] + n + 64 > cap:
            cap = 2 * (unb.shape[0] + n + 64)
            ht, hp, hm = np.empty(cap, np.float64), np.empty(cap, np.int64), np.empty(cap, np.int64)
            hcp, hcm = np.empty(cap, np.int64), np.empty(cap, np.int64)
        tpair = np.empty(unb.shape[0], np.float64)
        _initial_times(pos, vel, box, periodic, d * d, ufirst, unb, tpair)
        nh = _fill_heap(pos, vel, tl, ver, ufirst, unb, tpair, dt, walls, 0.5 * d, box[0] - 0.5 * d,
                        ht, hp, hm, hcp, hcm)
        while True:
            nh = _resolve(nh, ht, hp, hm, hcp, hcm, dt, pos, vel, q, tl, ver, first, nb, box, periodic, walls, prm,
                          E_ext, use_mesh, E, G, h, ncell, xdep, qdep, acc, cnt, hist)
            if nh == 0:
                break
            cap *= 2
            ht, hp, hm = _grow(ht, cap), _grow(hp, cap), _grow(hm, cap)
            hcp, hcm = _grow(hcp, cap), _grow(hcm, cap)
        _finish_step(pos, vel, q, tl, dt, box, periodic, unwrap, jkin)
    for p in range(n):
        for c in range(3):
            acc[A_JKIN + c] += jkin[p, c]
    return first, nb, ufirst, unb, xbuilt, skin, vcells
