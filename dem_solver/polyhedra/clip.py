"""Half-space clipping of a convex polytope, and its volume, centroid and face area vectors.

The polytope lives in a caller-owned workspace with two buffers (source and destination of a clip): shared
vertex coordinates and faces as CSR lists of vertex indices, counter-clockwise seen from outside. Each face
carries a tag that says which surface it lies on, so that a contact can tell the overlap's faces on one
body from those on the other:
    FACE_OF_A (-1)        a face of the clipped body A
    k >= 0                the cap cut by clipping plane k (a face of body B)
    -2 - k                a face of A lying in clipping plane k (on both surfaces: coplanar faces)

Robustness: a vertex within `tol` of a plane counts as lying on it, so touching faces, coplanar faces and a
vertex exactly on a face give a clean topology (the cut never creates slivers thinner than tol); a cut point
is only computed on an edge whose ends are more than tol on either side, so the division is always safe.
"""
from collections import namedtuple

import numpy as np
from numba import njit

# Buffer 0 as a typed integer: a literal 0 in a call compiles the callee a second time, for Literal[int](0)
# (load, copy_polytope, volume_centroid and face_area_vector each twice in the press before).
FIRST = np.int64(0)

FACE_OF_A = -1
UNCHANGED, CLIPPED, EMPTY, OVERFLOW = 0, 1, 2, 3

Workspace = namedtuple("Workspace", "vx fstart fidx ftag dist cls vmap cut_a cut_b cut_new cap key order rank")


@njit(cache=True, nogil=True)
def make_workspace(max_vertices=512, max_faces=256):
    """Scratch arrays for one thread; a clip needing more reports OVERFLOW instead of writing past them.

    A clipped polytope has at most n_A + n_B faces (the two bodies' face counts) and, from Euler's formula, at
    most 2 (n_A + n_B) vertices besides A's own, so max_vertices = v_A + 2 (n_A + n_B) and max_faces =
    n_A + n_B + 1 always suffice (the defaults cover Voronoi grains of up to ~60 faces). Callable from numba,
    so a parallel kernel gives each of its threads its own.
    """
    max_index = 4 * (max_vertices + max_faces)
    return Workspace(np.zeros((2, max_vertices, 3)), np.zeros((2, max_faces + 1), dtype=np.int64),
                     np.zeros((2, max_index), dtype=np.int64), np.zeros((2, max_faces), dtype=np.int64),
                     np.zeros(max_vertices), np.zeros(max_vertices, dtype=np.int64),
                     np.zeros(max_vertices, dtype=np.int64), np.zeros(max_vertices, dtype=np.int64),
                     np.zeros(max_vertices, dtype=np.int64), np.zeros(max_vertices, dtype=np.int64),
                     np.zeros(max_vertices, dtype=np.int64), np.zeros(max_vertices),
                     np.zeros(max_faces, dtype=np.int64), np.zeros(max_faces))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def workspace_bank(lanes, ws):
    """`lanes` workspaces of ws's size in one allocation, for a parallel region's lanes (lane_workspace)."""
    return Workspace(np.zeros((lanes,) + ws.vx.shape), np.zeros((lanes,) + ws.fstart.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.fidx.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.ftag.shape, dtype=np.int64), np.zeros((lanes,) + ws.dist.shape),
                     np.zeros((lanes,) + ws.cls.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.vmap.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.cut_a.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.cut_b.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.cut_new.shape, dtype=np.int64),
                     np.zeros((lanes,) + ws.cap.shape, dtype=np.int64), np.zeros((lanes,) + ws.key.shape),
                     np.zeros((lanes,) + ws.order.shape, dtype=np.int64), np.zeros((lanes,) + ws.rank.shape))


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def lane_workspace(bank, lane):
    """Lane `lane`'s workspace of a workspace_bank: views, of the same types as a workspace's own arrays."""
    return Workspace(bank.vx[lane], bank.fstart[lane], bank.fidx[lane], bank.ftag[lane], bank.dist[lane],
                     bank.cls[lane], bank.vmap[lane], bank.cut_a[lane], bank.cut_b[lane], bank.cut_new[lane],
                     bank.cap[lane], bank.key[lane], bank.order[lane], bank.rank[lane])


@njit(cache=True, nogil=True)
def workspace_for(vbeg, fbeg, other_faces):
    """A workspace for clipping any body of a set (vertex and face offsets) by up to `other_faces` planes."""
    most_v = 0
    most_f = 0
    for b in range(vbeg.shape[0] - 1):
        most_v = max(most_v, vbeg[b + 1] - vbeg[b])
        most_f = max(most_f, fbeg[b + 1] - fbeg[b])
    return make_workspace(most_v + 2 * (most_f + other_faces) + 16, most_f + other_faces + 8)


@njit(cache=True, nogil=True)
def load(ws, buf, verts, face_start, face_index):
    """Copies a polytope into buffer `buf`; returns (n_vertices, n_faces), or (-1, -1) if it does not fit."""
    nv = verts.shape[0]
    nf = face_start.shape[0] - 1
    ni = face_start[nf]
    if nv > ws.vx.shape[1] or nf >= ws.fstart.shape[1] or ni > ws.fidx.shape[1]:
        return -1, -1
    for i in range(nv):
        ws.vx[buf, i, 0] = verts[i, 0]
        ws.vx[buf, i, 1] = verts[i, 1]
        ws.vx[buf, i, 2] = verts[i, 2]
    for f in range(nf + 1):
        ws.fstart[buf, f] = face_start[f]
    for p in range(ni):
        ws.fidx[buf, p] = face_index[p]
    for f in range(nf):
        ws.ftag[buf, f] = FACE_OF_A
    return nv, nf


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _pseudo_angle(x, y):
    """Monotone in the polar angle of (x, y), in [0, 4): orders points around a centre without atan2."""
    s = abs(x) + abs(y)
    if s == 0.0:
        return 0.0
    p = x / s
    return 1.0 - p if y >= 0.0 else 3.0 + p


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def clip(ws, src, nv, nf, nx, ny, nz, d, tag, tol):
    """Keeps the part of the polytope in buffer `src` where n.x <= d.

    Returns (status, n_vertices, n_faces): UNCHANGED (result still in src: nothing lies outside), CLIPPED
    (result in 1 - src, the cap face tagged `tag`), EMPTY (nothing strictly inside: the parts only touch), or
    OVERFLOW (the workspace is too small).
    """
    dst = 1 - src
    # Views of the two buffers: 2-D indexing in the loops below is markedly faster than 3-D.
    vx_s = ws.vx[src]
    vx_d = ws.vx[dst]
    fstart_s = ws.fstart[src]
    fstart_d = ws.fstart[dst]
    fidx_s = ws.fidx[src]
    fidx_d = ws.fidx[dst]
    ftag_s = ws.ftag[src]
    ftag_d = ws.ftag[dst]
    dist = ws.dist
    cls = ws.cls
    vmap = ws.vmap
    cut_a = ws.cut_a
    cut_b = ws.cut_b
    cut_new = ws.cut_new
    cap = ws.cap
    key = ws.key

    any_in = False
    any_out = False
    for i in range(nv):
        s = vx_s[i, 0] * nx + vx_s[i, 1] * ny + vx_s[i, 2] * nz - d
        if s < -tol:
            cls[i] = -1
            any_in = True
        elif s > tol:
            cls[i] = 1
            any_out = True
        else:
            cls[i] = 0
            s = 0.0
        dist[i] = s
    if not any_in:
        return EMPTY, 0, 0
    if not any_out:
        for f in range(nf):
            if ftag_s[f] != FACE_OF_A:
                continue
            on_plane = True
            for p in range(fstart_s[f], fstart_s[f + 1]):
                if cls[fidx_s[p]] != 0:
                    on_plane = False
                    break
            if on_plane:
                ftag_s[f] = -2 - tag
        return UNCHANGED, nv, nf

    max_v = ws.vx.shape[1]
    max_f = ws.fstart.shape[1] - 1
    max_i = ws.fidx.shape[1]
    k = 0
    for i in range(nv):
        if cls[i] <= 0:
            vx_d[k, 0] = vx_s[i, 0]
            vx_d[k, 1] = vx_s[i, 1]
            vx_d[k, 2] = vx_s[i, 2]
            vmap[i] = k
            k += 1
        else:
            vmap[i] = -1
    ncut = 0
    nfo = 0
    nio = 0
    fstart_d[0] = 0
    for f in range(nf):
        a0 = fstart_s[f]
        a1 = fstart_s[f + 1]
        has_in = False
        has_out = False
        for p in range(a0, a1):
            c = cls[fidx_s[p]]
            if c < 0:
                has_in = True
            elif c > 0:
                has_out = True
        if not has_in:
            continue
        if nfo >= max_f - 1 or nio + 2 * (a1 - a0) > max_i:
            return OVERFLOW, 0, 0
        first = nio
        for p in range(a0, a1):
            i = fidx_s[p]
            ci = cls[i]
            if ci <= 0:
                fidx_d[nio] = vmap[i]
                nio += 1
            if not has_out:
                continue
            j = fidx_s[p + 1] if p + 1 < a1 else fidx_s[a0]
            cj = cls[j]
            if ci * cj != -1:
                continue
            a, b = (i, j) if ci < 0 else (j, i)
            new = -1
            for c in range(ncut):
                if cut_a[c] == a and cut_b[c] == b:
                    new = cut_new[c]
                    break
            if new < 0:
                if k >= max_v or ncut >= cut_a.shape[0]:
                    return OVERFLOW, 0, 0
                t = dist[a] / (dist[a] - dist[b])
                for q in range(3):
                    vx_d[k, q] = vx_s[a, q] + t * (vx_s[b, q] - vx_s[a, q])
                cut_a[ncut] = a
                cut_b[ncut] = b
                cut_new[ncut] = k
                ncut += 1
                new = k
                k += 1
            fidx_d[nio] = new
            nio += 1
        if nio - first >= 3:
            ftag_d[nfo] = ftag_s[f]
            nfo += 1
            fstart_d[nfo] = nio
        else:
            nio = first

    # The cap is the convex polygon of every vertex now lying in the plane, ordered by angle around their mean.
    m = 0
    for i in range(nv):
        if cls[i] == 0:
            cap[m] = vmap[i]
            m += 1
    for c in range(ncut):
        cap[m] = cut_new[c]
        m += 1
    if m >= 3:
        if nfo >= max_f or nio + m > max_i:
            return OVERFLOW, 0, 0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for q in range(m):
            cx += vx_d[cap[q], 0]
            cy += vx_d[cap[q], 1]
            cz += vx_d[cap[q], 2]
        cx /= m
        cy /= m
        cz /= m
        # u, w span the plane with u x w = n, so increasing angle is counter-clockwise seen from outside.
        if abs(nx) < 0.6:
            ux, uy, uz = 0.0, nz, -ny
        else:
            ux, uy, uz = -nz, 0.0, nx
        ulen = (ux * ux + uy * uy + uz * uz) ** 0.5
        ux /= ulen
        uy /= ulen
        uz /= ulen
        wx = ny * uz - nz * uy
        wy = nz * ux - nx * uz
        wz = nx * uy - ny * ux
        for q in range(m):
            v = cap[q]
            rx = vx_d[v, 0] - cx
            ry = vx_d[v, 1] - cy
            rz = vx_d[v, 2] - cz
            key[q] = _pseudo_angle(rx * ux + ry * uy + rz * uz, rx * wx + ry * wy + rz * wz)
        for q in range(1, m):
            kq = key[q]
            vq = cap[q]
            r = q - 1
            while r >= 0 and key[r] > kq:
                key[r + 1] = key[r]
                cap[r + 1] = cap[r]
                r -= 1
            key[r + 1] = kq
            cap[r + 1] = vq
        for q in range(m):
            fidx_d[nio] = cap[q]
            nio += 1
        ftag_d[nfo] = tag
        nfo += 1
        fstart_d[nfo] = nio
    return CLIPPED, k, nfo


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def copy_polytope(src_ws, src, nv, nf, ws):
    """Copies the polytope in buffer `src` of another workspace into buffer 0 of `ws`, face tags included (a
    part clipped once, to be clipped further in several ways); returns (n_vertices, n_faces), or (-1, -1) if
    it does not fit."""
    ni = src_ws.fstart[src, nf]
    if nv > ws.vx.shape[1] or nf >= ws.fstart.shape[1] or ni > ws.fidx.shape[1]:
        return -1, -1
    vx_s = src_ws.vx[src]
    vx_d = ws.vx[0]
    for i in range(nv):
        vx_d[i, 0] = vx_s[i, 0]
        vx_d[i, 1] = vx_s[i, 1]
        vx_d[i, 2] = vx_s[i, 2]
    for f in range(nf + 1):
        ws.fstart[0, f] = src_ws.fstart[src, f]
    for p in range(ni):
        ws.fidx[0, p] = src_ws.fidx[src, p]
    for f in range(nf):
        ws.ftag[0, f] = src_ws.ftag[src, f]
    return nv, nf


@njit(cache=True, nogil=True)
def clip_by_planes(ws, nv, nf, normals, offsets, tol):
    """Clips buffer 0 (filled by `load`) by every plane n_k.x <= d_k; the k-th cap is tagged k.

    Planes that have the whole polytope more than tol inside are skipped (no clipped part of it can cross
    them), and the others are applied starting with the one that has most vertices outside, so that the first
    cut throws away most of the polytope and later passes work on a small one (measured faster than ordering by
    how deep the deepest vertex lies).
    Returns (status, buffer holding the result, n_vertices, n_faces); on EMPTY or OVERFLOW there is no overlap.
    """
    return clip_by_plane_range(ws, nv, nf, normals, offsets, 0, normals.shape[0], tol)


# numba's inliner copies and types the IR of `clip` anew for each inlined call: poly_facet.plane_rows, with two,
# compiled in 40 s. Its clip of a whole body, once per shared plane, is this call instead (its per-row clip
# stays inlined).
@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def clip_by_plane_range_called(ws, nv, nf, normals, offsets, first, stop, tol):
    """clip_by_plane_range as a call of its own, for a caller's infrequent clip."""
    return clip_by_plane_range(ws, nv, nf, normals, offsets, first, stop, tol)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def clip_by_plane_range(ws, nv, nf, normals, offsets, first, stop, tol):
    """clip_by_planes with the planes first..stop-1 only (the caps still tagged by their index in `normals`)."""
    vx = ws.vx[0]
    if stop - first > ws.order.shape[0]:
        return OVERFLOW, 0, 0, 0
    m = 0
    for p in range(first, stop):
        nx, ny, nz, d = normals[p, 0], normals[p, 1], normals[p, 2], offsets[p]
        reach = -np.inf
        deepest = np.inf
        outside = 0
        for i in range(nv):
            s = vx[i, 0] * nx + vx[i, 1] * ny + vx[i, 2] * nz - d
            reach = max(reach, s)
            deepest = min(deepest, s)
            if s > tol:
                outside += 1
        if reach < -tol:
            continue
        if deepest >= -tol:
            return EMPTY, 0, 0, 0
        q = m - 1
        key = float(outside)
        while q >= 0 and ws.rank[q] < key:
            ws.rank[q + 1] = ws.rank[q]
            ws.order[q + 1] = ws.order[q]
            q -= 1
        ws.rank[q + 1] = key
        ws.order[q + 1] = p
        m += 1
    src = FIRST
    for r in range(m):
        p = ws.order[r]
        status, nv2, nf2 = clip(ws, src, nv, nf, normals[p, 0], normals[p, 1], normals[p, 2], offsets[p], p, tol)
        if status == EMPTY or status == OVERFLOW:
            return status, src, 0, 0
        if status == CLIPPED:
            src = 1 - src
            nv = nv2
            nf = nf2
    return CLIPPED, src, nv, nf


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def volume_centroid(ws, buf, nv, nf):
    """Volume and centroid by a fan of tetrahedra from the vertex mean (divergence theorem, exact for planar faces).

    A degenerate (flat or empty) polytope gives volume 0 and the vertex mean, never a division by zero.
    """
    vx = ws.vx[buf]
    fstart = ws.fstart[buf]
    fidx = ws.fidx[buf]
    rx = 0.0
    ry = 0.0
    rz = 0.0
    for i in range(nv):
        rx += vx[i, 0]
        ry += vx[i, 1]
        rz += vx[i, 2]
    if nv > 0:
        rx /= nv
        ry /= nv
        rz /= nv
    six_v = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for f in range(nf):
        a0 = fstart[f]
        a1 = fstart[f + 1]
        v0 = fidx[a0]
        ax = vx[v0, 0] - rx
        ay = vx[v0, 1] - ry
        az = vx[v0, 2] - rz
        for p in range(a0 + 1, a1 - 1):
            v1 = fidx[p]
            v2 = fidx[p + 1]
            bx = vx[v1, 0] - rx
            by = vx[v1, 1] - ry
            bz = vx[v1, 2] - rz
            cx = vx[v2, 0] - rx
            cy = vx[v2, 1] - ry
            cz = vx[v2, 2] - rz
            det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
            six_v += det
            sx += det * (ax + bx + cx)
            sy += det * (ay + by + cy)
            sz += det * (az + bz + cz)
    if not six_v > 0.0:
        return 0.0, rx, ry, rz
    return six_v / 6.0, rx + sx / (4.0 * six_v), ry + sy / (4.0 * six_v), rz + sz / (4.0 * six_v)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def face_area_vector(ws, buf, f):
    """Outward area vector of face f (its normal times its area)."""
    vx = ws.vx[buf]
    fstart = ws.fstart[buf]
    fidx = ws.fidx[buf]
    a0 = fstart[f]
    a1 = fstart[f + 1]
    v0 = fidx[a0]
    x0 = vx[v0, 0]
    y0 = vx[v0, 1]
    z0 = vx[v0, 2]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for p in range(a0 + 1, a1 - 1):
        v1 = fidx[p]
        v2 = fidx[p + 1]
        bx = vx[v1, 0] - x0
        by = vx[v1, 1] - y0
        bz = vx[v1, 2] - z0
        cx = vx[v2, 0] - x0
        cy = vx[v2, 1] - y0
        cz = vx[v2, 2] - z0
        sx += by * cz - bz * cy
        sy += bz * cx - bx * cz
        sz += bx * cy - by * cx
    return 0.5 * sx, 0.5 * sy, 0.5 * sz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def surface_normal(ws, buf, nf):
    """Contact normal from the overlap's faces, pointing out of B into A, and the contact area.

    N = (sum of area vectors of faces on B only - sum over faces on A only) / 2. For a closed polytope both sums
    are equal, so N is the area-weighted normal of B's part of the overlap surface, i.e. minus the gradient of
    the overlap volume with respect to a translation of A: continuous wherever the volume is differentiable,
    exactly the plate normal on a flat plate. Faces on both surfaces (coplanar faces) drop out, which gives
    the mean of the two one-sided gradients there. Returns (nx, ny, nz, |N|); |N| = 0 for an empty overlap.
    """
    nx = 0.0
    ny = 0.0
    nz = 0.0
    for f in range(nf):
        tag = ws.ftag[buf, f]
        if tag < -1:
            continue
        ax, ay, az = face_area_vector(ws, buf, f)
        if tag >= 0:
            nx += 0.5 * ax
            ny += 0.5 * ay
            nz += 0.5 * az
        else:
            nx -= 0.5 * ax
            ny -= 0.5 * ay
            nz -= 0.5 * az
    area = (nx * nx + ny * ny + nz * nz) ** 0.5
    if area > 0.0:
        return nx / area, ny / area, nz / area, area
    return 0.0, 0.0, 0.0, 0.0
