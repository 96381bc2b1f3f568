"""A 2-D pose graph and its least-squares optimisation (sparse Gauss-Newton, scipy's sparse solver).

Nodes are robot poses (x, y, theta); an edge (i, j, z, information) says node j seen from
node i is z. The error of an edge is inv(z) * inv(x_i) * x_j as (dx, dy, dtheta); the solver
minimises the sum of e^T W e, with a Cauchy kernel on the edges marked robust (loop
closures), by iteratively reweighted Gauss-Newton, the first node held fixed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Edge:
    i: int
    j: int
    z: tuple[float, float, float]
    information: tuple[float, float, float]  # diagonal (1/sigma^2 for x, y, theta)
    robust: bool = False


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


class PoseGraph:
    def __init__(self, cauchy_scale: float = 1.0):
        self.poses = np.zeros((0, 3))
        self.edges: list[Edge] = []
        self.cauchy_scale = cauchy_scale
        self.iterations_run = 0

    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def add_node(self, pose) -> int:
        self.poses = np.vstack((self.poses, np.asarray(pose, dtype=np.float64).reshape(1, 3)))
        return len(self) - 1

    def add_edge(self, edge: Edge) -> None:
        self.edges.append(edge)

    def _arrays(self):
        e = self.edges
        i = np.fromiter((x.i for x in e), np.int64, len(e))
        j = np.fromiter((x.j for x in e), np.int64, len(e))
        z = np.array([x.z for x in e], dtype=np.float64).reshape(-1, 3)
        w = np.array([x.information for x in e], dtype=np.float64).reshape(-1, 3)
        robust = np.fromiter((x.robust for x in e), bool, len(e))
        return i, j, z, w, robust

    def errors(self, poses=None):
        """Per edge (dx, dy, dtheta) of inv(z) inv(x_i) x_j."""
        i, j, z, _, _ = self._arrays()
        return _edge_errors(self.poses if poses is None else poses, i, j, z)

    def chi2(self) -> np.ndarray:
        """Per edge e^T W e."""
        _, _, _, w, _ = self._arrays()
        e = self.errors()
        return np.sum(e * e * w, axis=1)

    def optimize(self, iterations: int = 10, tolerance: float = 1e-6) -> int:
        """Gauss-Newton with the first node fixed; returns the iterations run."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        n = len(self)
        if n < 2 or not self.edges:
            return 0
        i, j, z, w, robust = self._arrays()
        m = i.size
        for it in range(iterations):
            x = self.poses
            ci, si = np.cos(x[i, 2]), np.sin(x[i, 2])
            cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
            dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
            # local = inv(x_i) x_j
            lx = ci * dx + si * dy
            ly = -si * dx + ci * dy
            e = np.column_stack((cz * (lx - z[:, 0]) + sz * (ly - z[:, 1]),
                                 -sz * (lx - z[:, 0]) + cz * (ly - z[:, 1]),
                                 _wrap(x[j, 2] - x[i, 2] - z[:, 2])))
            weight = w.copy()
            if robust.any():
                chi = np.sum(e * e * w, axis=1)
                k = self.cauchy_scale ** 2
                scale = np.where(robust, 1.0 / (1.0 + chi / k), 1.0)
                weight *= scale[:, None]
            # Jacobians of e wrt x_i (3x3) and x_j (3x3); e_xy = Rz^T (Ri^T (tj - ti) - tz)
            # d lx/d xi = -ci, d lx/d yi = -si, d lx/d thi = ly ; d ly/d xi = si, d ly/d yi = -ci, d ly/d thi = -lx
            A = np.zeros((m, 3, 3))
            B = np.zeros((m, 3, 3))
            dl_i = np.zeros((m, 2, 3))
            dl_i[:, 0, 0], dl_i[:, 0, 1], dl_i[:, 0, 2] = -ci, -si, ly
            dl_i[:, 1, 0], dl_i[:, 1, 1], dl_i[:, 1, 2] = si, -ci, -lx
            dl_j = np.zeros((m, 2, 3))
            dl_j[:, 0, 0], dl_j[:, 0, 1] = ci, si
            dl_j[:, 1, 0], dl_j[:, 1, 1] = -si, ci
            rz = np.zeros((m, 2, 2))
            rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1] = cz, sz, -sz, cz
            A[:, :2, :] = np.einsum("mab,mbc->mac", rz, dl_i)
            B[:, :2, :] = np.einsum("mab,mbc->mac", rz, dl_j)
            A[:, 2, 2] = -1.0
            B[:, 2, 2] = 1.0
            rows = np.repeat(np.arange(3 * m), 6)
            cols = np.concatenate((3 * i[:, None] + np.arange(3)[None, :], 3 * j[:, None] + np.arange(3)[None, :]), axis=1)
            cols = np.repeat(cols[:, None, :], 3, axis=1).reshape(-1)
            vals = np.concatenate((A, B), axis=2).reshape(-1)
            J = sp.csr_matrix((vals, (rows, cols)), shape=(3 * m, 3 * n))
            W = sp.diags(weight.reshape(-1))
            H = (J.T @ W @ J).tocsc()
            g = J.T @ (weight.reshape(-1) * e.reshape(-1))
            keep = np.arange(3, 3 * n)  # node 0 fixed
            Hk = H[keep][:, keep]
            Hk = Hk + sp.identity(Hk.shape[0], format="csc") * 1e-9
            step = spla.spsolve(Hk.tocsc(), -g[keep])
            delta = np.zeros(3 * n)
            delta[keep] = step
            self.poses = self.poses + delta.reshape(n, 3)
            self.poses[:, 2] = _wrap(self.poses[:, 2])
            self.iterations_run += 1
            if np.max(np.abs(step)) < tolerance:
                return it + 1
        return iterations


def _edge_errors(x, i, j, z):
    ci, si = np.cos(x[i, 2]), np.sin(x[i, 2])
    cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
    dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
    lx = ci * dx + si * dy - z[:, 0]
    ly = -si * dx + ci * dy - z[:, 1]
    return np.column_stack((cz * lx + sz * ly, -sz * lx + cz * ly, _wrap(x[j, 2] - x[i, 2] - z[:, 2])))
