"""Linear-elastic stiffness, mass and stress recovery on P1 (4-node) and P2 (10-node) straight tetrahedra.

The node numbering is `cosim_common/fe_numbering.py`'s (scikit-fem's); DOF c of node n is 3n + c. The element kernels
work on the constant barycentric gradients of each affine tet and integrate exactly, and the CSR pattern is
built once on the node graph (3x3 blocks) with every element entry's position in `data` precomputed, so an
assembly is a plain scatter-add: ~0.1 s at 50k DOF where scikit-fem's generic `asm` takes ~13 s.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from cosim_common.fe_numbering import TET_EDGES, element_nodes, node_coordinates


def lame_parameters(E, nu):
    """(lambda, mu) exactly as skfem.models.elasticity.lame_parameters."""
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


# ----------------------------------------------------------------------------
# numba kernels (pure, arrays in / arrays out)
# ----------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _node_graph(enodes, n_nodes):
    """Node adjacency CSR (sorted columns) and per-element entry positions.

    enodes: (nloc, nelem) int64.  Returns indptr (n+1), indices (nnzb),
    pos (nelem, nloc, nloc) index into indices for (row=a, col=b).
    """
    nloc, nel = enodes.shape
    # node -> element CSR
    cnt = np.zeros(n_nodes + 1, np.int64)
    for e in range(nel):
        for i in range(nloc):
            cnt[enodes[i, e] + 1] += 1
    for n in range(n_nodes):
        cnt[n + 1] += cnt[n]
    n2e = np.empty(cnt[n_nodes], np.int64)
    fill = cnt[:-1].copy()
    for e in range(nel):
        for i in range(nloc):
            n = enodes[i, e]
            n2e[fill[n]] = e
            fill[n] += 1
    # row lengths
    marker = np.full(n_nodes, -1, np.int64)
    indptr = np.zeros(n_nodes + 1, np.int64)
    for a in range(n_nodes):
        c = 0
        for k in range(cnt[a], cnt[a + 1]):
            e = n2e[k]
            for j in range(nloc):
                b = enodes[j, e]
                if marker[b] != a:
                    marker[b] = a
                    c += 1
        indptr[a + 1] = indptr[a] + c
    indices = np.empty(indptr[n_nodes], np.int64)
    marker[:] = -1
    for a in range(n_nodes):
        c = indptr[a]
        for k in range(cnt[a], cnt[a + 1]):
            e = n2e[k]
            for j in range(nloc):
                b = enodes[j, e]
                if marker[b] != a:
                    marker[b] = a
                    indices[c] = b
                    c += 1
        indices[indptr[a]:indptr[a + 1]] = np.sort(indices[indptr[a]:indptr[a + 1]])
    # positions: marker now maps column -> position within current row
    pos = np.empty((nel, nloc, nloc), np.int64)
    where = np.empty(n_nodes, np.int64)
    for a in range(n_nodes):
        for k in range(indptr[a], indptr[a + 1]):
            where[indices[k]] = k
        for k in range(cnt[a], cnt[a + 1]):
            e = n2e[k]
            for i in range(nloc):
                if enodes[i, e] == a:
                    for j in range(nloc):
                        pos[e, i, j] = where[enodes[j, e]]
    return indptr, indices, pos


@njit(cache=True, nogil=True)
def _dof_pattern(indptr, indices):
    """Expand node CSR (3x3 blocks) into DOF CSR pattern (dof = 3*node + c)."""
    nn = indptr.shape[0] - 1
    dptr = np.empty(3 * nn + 1, np.int64)
    dind = np.empty(9 * indptr[nn], np.int32)
    dptr[0] = 0
    for a in range(nn):
        deg = indptr[a + 1] - indptr[a]
        for c in range(3):
            r = 3 * a + c
            start = 9 * indptr[a] + 3 * c * deg
            dptr[r + 1] = start + 3 * deg
            for k in range(deg):
                b = indices[indptr[a] + k]
                for d in range(3):
                    dind[start + 3 * k + d] = 3 * b + d
    return dptr, dind


@njit(cache=True, nogil=True)
def _entry_positions(indptr, pos, enodes):
    """Offsets of element entries into the DOF-level CSR data array.

    Entry (3A+c, 3B+d) of element e's matrix goes to
    data[base[e, A, B] + c*stride[e, A] + d], stride = 3*deg(node of A).
    """
    nel, nloc, _ = pos.shape
    base = np.empty((nel, nloc, nloc), np.int64)
    stride = np.empty((nel, nloc), np.int64)
    for e in range(nel):
        for i in range(nloc):
            a = enodes[i, e]
            stride[e, i] = 3 * (indptr[a + 1] - indptr[a])
            for j in range(nloc):
                base[e, i, j] = 9 * indptr[a] + 3 * (pos[e, i, j] - indptr[a])
    return base, stride


@njit(cache=True, nogil=True)
def _bary_gradients(p, tv):
    """Barycentric gradients g (nel, 4, 3) and volumes (nel,) of affine tets."""
    nel = tv.shape[1]
    g = np.empty((nel, 4, 3))
    vol = np.empty(nel)
    for e in range(nel):
        x0 = p[0, tv[0, e]]
        y0 = p[1, tv[0, e]]
        z0 = p[2, tv[0, e]]
        # J columns = x_i - x_0
        J = np.empty((3, 3))
        for i in range(3):
            J[0, i] = p[0, tv[i + 1, e]] - x0
            J[1, i] = p[1, tv[i + 1, e]] - y0
            J[2, i] = p[2, tv[i + 1, e]] - z0
        # cofactors
        c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
        c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
        c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
        c10 = J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]
        c11 = J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
        c12 = J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]
        c20 = J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]
        c21 = J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]
        c22 = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        det = J[0, 0] * c00 + J[0, 1] * c01 + J[0, 2] * c02
        inv = 1.0 / det
        # grad of reference coord xi_k = row k of J^{-1} = (cofactor col k)/det
        # J^{-1}[k, m] = C[m, k] / det
        g[e, 1, 0] = c00 * inv
        g[e, 1, 1] = c10 * inv
        g[e, 1, 2] = c20 * inv
        g[e, 2, 0] = c01 * inv
        g[e, 2, 1] = c11 * inv
        g[e, 2, 2] = c21 * inv
        g[e, 3, 0] = c02 * inv
        g[e, 3, 1] = c12 * inv
        g[e, 3, 2] = c22 * inv
        for m in range(3):
            g[e, 0, m] = -(g[e, 1, m] + g[e, 2, m] + g[e, 3, m])
        vol[e] = abs(det) / 6.0
    return g, vol


@njit(cache=True, nogil=True)
def _assemble_data(g, vol, lam, mu, C, w, base, stride, nnz):
    """Element stiffness + scatter into CSR data (length nnz).

    g (nel,4,3) barycentric gradients, vol (nel,), lam/mu (nel,),
    C (nq, nloc, 4): grad phi_A(x_q) = sum_k C[q, A, k] g_k,
    w (nq,) quadrature weights summing to 1.
    """
    nel = g.shape[0]
    nq, nloc, _ = C.shape
    data = np.zeros(nnz)
    dphi = np.empty((nq, nloc, 3))
    S = np.empty((nloc, nloc, 3, 3))
    for e in range(nel):
        for q in range(nq):
            for A in range(nloc):
                for m in range(3):
                    s = 0.0
                    for k in range(4):
                        s += C[q, A, k] * g[e, k, m]
                    dphi[q, A, m] = s
        v = vol[e]
        for A in range(nloc):
            for B in range(nloc):
                for m in range(3):
                    for n in range(3):
                        s = 0.0
                        for q in range(nq):
                            s += w[q] * dphi[q, A, m] * dphi[q, B, n]
                        S[A, B, m, n] = s * v
        le = lam[e]
        me = mu[e]
        for A in range(nloc):
            st = stride[e, A]
            for B in range(nloc):
                b0 = base[e, A, B]
                tr = S[A, B, 0, 0] + S[A, B, 1, 1] + S[A, B, 2, 2]
                for i in range(3):
                    row = b0 + i * st
                    for j in range(3):
                        val = le * S[A, B, i, j] + me * S[A, B, j, i]
                        if i == j:
                            val += me * tr
                        data[row + j] += val
    return data


@njit(cache=True, nogil=True)
def _scatter_blocks_diagonal(values, base, stride, nnz):
    """CSR data of a matrix with the scalar element matrices `values` (nel, nloc, nloc) on each 3x3 diagonal."""
    nel, nloc, _ = values.shape
    data = np.zeros(nnz)
    for e in range(nel):
        for A in range(nloc):
            for B in range(nloc):
                for c in range(3):
                    data[base[e, A, B] + c * stride[e, A] + c] += values[e, A, B]
    return data


@njit(cache=True, nogil=True)
def _vertex_stress(g, enodes, u, lam, mu, Cv):
    """Stress (nel, 4, 6: xx yy zz yz xz xy) of the FE solution at each element's 4 vertices.

    Cv[k, A, m]: grad phi_A at vertex k = sum_m Cv[k, A, m] grad L_m. The P2 stress is linear in an element,
    so these 4 values define it exactly.
    """
    nel = g.shape[0]
    nv, nloc, _ = Cv.shape
    out = np.empty((nel, nv, 6))
    H = np.empty((3, 3))
    for e in range(nel):
        for k in range(nv):
            H[:, :] = 0.0
            for A in range(nloc):
                node = enodes[A, e]
                for m in range(3):
                    d = 0.0
                    for r in range(4):
                        d += Cv[k, A, r] * g[e, r, m]
                    for i in range(3):
                        H[i, m] += u[3 * node + i] * d
            tr = H[0, 0] + H[1, 1] + H[2, 2]
            out[e, k, 0] = 2 * mu * H[0, 0] + lam * tr
            out[e, k, 1] = 2 * mu * H[1, 1] + lam * tr
            out[e, k, 2] = 2 * mu * H[2, 2] + lam * tr
            out[e, k, 3] = mu * (H[1, 2] + H[2, 1])
            out[e, k, 4] = mu * (H[0, 2] + H[2, 0])
            out[e, k, 5] = mu * (H[0, 1] + H[1, 0])
    return out


# ----------------------------------------------------------------------------
# reference data
# ----------------------------------------------------------------------------
def _quadrature(order):
    """Barycentric quadrature points (nq, 4) and weights (sum 1)."""
    if order == 1:
        return np.full((1, 4), 0.25), np.ones(1)
    a = 0.5854101966249685  # (5 + 3 sqrt5)/20
    b = 0.1381966011250105  # (5 - sqrt5)/20
    L = np.full((4, 4), b)
    np.fill_diagonal(L, a)
    return L, np.full(4, 0.25)


def _grad_coeffs(order):
    """C[q, A, k]: grad phi_A = sum_k C[q, A, k] grad L_k at quadrature pt q."""
    L, w = _quadrature(order)
    nq = L.shape[0]
    if order == 1:
        C = np.zeros((nq, 4, 4))
        for A in range(4):
            C[:, A, A] = 1.0
        return C, w
    C = np.zeros((nq, 10, 4))
    for A in range(4):  # L_A (2 L_A - 1) -> (4 L_A - 1) grad L_A
        C[:, A, A] = 4.0 * L[:, A] - 1.0
    for E_, (i, j) in enumerate(TET_EDGES):  # 4 L_i L_j
        C[:, 4 + E_, i] = 4.0 * L[:, j]
        C[:, 4 + E_, j] = 4.0 * L[:, i]
    return C, w


def shape_functions(L, order):
    """Values (n, nloc) of the tet shape functions at barycentric points L (n, 4)."""
    if order == 1:
        return L.copy()
    corner = L * (2.0 * L - 1.0)
    edge = 4.0 * L[:, TET_EDGES[:, 0]] * L[:, TET_EDGES[:, 1]]
    return np.hstack([corner, edge])


def _polynomials(order):
    """Shape functions as {exponents of (L0..L3): coefficient} polynomials, for exact integrals."""
    def mono(*pairs):
        e = [0, 0, 0, 0]
        for k, n in pairs:
            e[k] += n
        return tuple(e)
    if order == 1:
        return [{mono((k, 1)): 1.0} for k in range(4)]
    corners = [{mono((k, 2)): 2.0, mono((k, 1)): -1.0} for k in range(4)]
    return corners + [{mono((i, 1), (j, 1)): 4.0} for i, j in TET_EDGES]


def _integral_over_volume(poly_a, poly_b):
    """(1/V) * integral over a tet of the product: sum of 6 a!b!c!d!/(a+b+c+d+3)! terms."""
    from math import factorial
    total = 0.0
    for ea, ca in poly_a.items():
        for eb, cb in poly_b.items():
            e = [x + y for x, y in zip(ea, eb)]
            num = 1
            for x in e:
                num *= factorial(x)
            total += ca * cb * 6.0 * num / factorial(sum(e) + 3)
    return total


def reference_mass(order):
    """(1/V) * integral of phi_A phi_B over a tet: (nloc, nloc)."""
    phis = _polynomials(order)
    return np.array([[_integral_over_volume(a, b) for b in phis] for a in phis])


def _vertex_grad_coeffs(order):
    """Cv[k, A, m]: grad phi_A at vertex k in terms of grad L_m."""
    L = np.eye(4)
    if order == 1:
        C = np.zeros((4, 4, 4))
        for A in range(4):
            C[:, A, A] = 1.0
        return C
    C = np.zeros((4, 10, 4))
    for A in range(4):
        C[:, A, A] = 4.0 * L[:, A] - 1.0
    for E_, (i, j) in enumerate(TET_EDGES):
        C[:, 4 + E_, i] = 4.0 * L[:, j]
        C[:, 4 + E_, j] = 4.0 * L[:, i]
    return C


# ----------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------
class ElasticityAssembler:
    """Precomputes topology + CSR pattern; ``assemble(E, nu)`` (and ``mass``) is then cheap.

    Attributes: ``enodes`` (nloc, nelem), ``n_nodes``, ``ndofs`` (= 3*n_nodes),
    ``node_coords`` (3, n_nodes), ``element_dofs`` (3*nloc, nelem) in skfem's
    ElementVector local order (3*A + c).
    """

    def __init__(self, p, t, order=2):
        self.p = np.ascontiguousarray(p, dtype=np.float64)
        self.t = np.ascontiguousarray(t, dtype=np.int64)
        self.order = int(order)
        self.enodes, self.n_nodes = element_nodes(self.p, self.t, self.order)
        self.ndofs = 3 * self.n_nodes
        indptr, indices, pos = _node_graph(self.enodes, self.n_nodes)
        self.indptr, self.indices = _dof_pattern(indptr, indices)
        self.base, self.stride = _entry_positions(indptr, pos, self.enodes)
        self.nnz = int(self.indptr[-1])
        self.g, self.vol = _bary_gradients(self.p, self.t)
        self.C, self.w = _grad_coeffs(self.order)

    @property
    def node_coords(self):
        return node_coordinates(self.p, self.t, self.order)

    @property
    def element_dofs(self):
        en = self.enodes
        return (3 * en[:, None, :] + np.arange(3)[None, :, None]).reshape(-1, en.shape[1])

    def assemble(self, E, nu):
        """Stiffness matrix (csr, canonical: sorted indices, no duplicates).

        E, nu: scalars or per-element arrays (nelem,).
        """
        nel = self.t.shape[1]
        lam, mu = lame_parameters(np.asarray(E, dtype=float), np.asarray(nu, dtype=float))
        lam = np.ascontiguousarray(np.broadcast_to(lam, (nel,)), dtype=np.float64)
        mu = np.ascontiguousarray(np.broadcast_to(mu, (nel,)), dtype=np.float64)
        data = _assemble_data(self.g, self.vol, lam, mu, self.C, self.w,
                              self.base, self.stride, self.nnz)
        return self._matrix(data)

    def mass(self, rho):
        """Consistent mass matrix of the vector field (csr, same pattern as the stiffness)."""
        values = (rho * self.vol)[:, None, None] * reference_mass(self.order)[None]
        return self._matrix(_scatter_blocks_diagonal(values, self.base, self.stride, self.nnz))

    def vertex_stress(self, u, E, nu):
        """Stress at each element's vertices (nel, 4, 6), exact for the FE displacement u (ndofs,)."""
        lam, mu = lame_parameters(float(E), float(nu))
        return _vertex_stress(self.g, self.enodes, np.ascontiguousarray(u, dtype=float), lam, mu,
                              _vertex_grad_coeffs(self.order))

    def locate(self, points, tol=1e-9):
        """Element (n,) and barycentric coordinates (n, 4) of each point; element -1 if outside the mesh."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        elements = np.full(len(points), -1, dtype=np.int64)
        bary = np.zeros((len(points), 4))
        x0 = self.p[:, self.t[0]].T                                          # (nel, 3)
        for i, x in enumerate(points):
            L = np.einsum("ekm,em->ek", self.g[:, 1:], x - x0)
            L = np.column_stack([1.0 - L.sum(axis=1), L])
            worst = L.min(axis=1)
            e = int(np.argmax(worst))
            if worst[e] >= -tol:
                elements[i], bary[i] = e, L[e]
        return elements, bary

    def _matrix(self, data):
        indptr = self.indptr.astype(np.int32) if self.nnz < 2**31 else self.indptr
        indices = self.indices if self.nnz < 2**31 else self.indices.astype(np.int64)
        K = sp.csr_matrix((data, indices, indptr), shape=(self.ndofs, self.ndofs))
        K.has_sorted_indices = True
        K.has_canonical_format = True
        return K


def assemble_elasticity(p, t, order, E, nu):
    """Linear-elastic stiffness matrix, identical to skfem's asm(...).

    p: (3, nv) vertices; t: (4, ntet) connectivity; order: 1 or 2;
    E, nu: Young's modulus and Poisson ratio (scalars or per-element arrays).
    """
    return ElasticityAssembler(p, t, order).assemble(E, nu)


def warm_up() -> None:
    """Compiles (or loads from numba's cache) every kernel on a one-tet mesh, so that none compiles in the middle of
    a run (the kernels take the element order as data: one compiled set serves P1 and P2)."""
    p = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    t = np.arange(4, dtype=np.int64)[:, None]
    a = ElasticityAssembler(p, t, 2)
    a.assemble(1.0, 0.3)
    a.mass(1.0)
    a.vertex_stress(np.zeros(a.ndofs), 1.0, 0.3)
