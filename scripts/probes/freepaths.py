"""Shared by the issue 14 probes: the held-out runs, the served decisions, the layout, and the
free paths (both joints one step a tick from folded toward the target, alpha the short way) of
constrained (clockwise) runs, in numpy."""
import csv

import h5py
import numpy as np

L1, L2, BUF = 7.4, 15.0, 2.0


class Runs:
    """Held-out runs with the served decisions (dec.csv) and the layout (layout.csv)."""

    def __init__(self, dec_csv, heldout_h5, layout_csv):
        dec = np.loadtxt(dec_csv, delimiter=",", skiprows=1)
        with h5py.File(heldout_h5, "r") as f:
            self.targets = f["runs/targets_mm"][...]
            self.converged = f["runs/converged"][...].astype(float)
        self.runs, self.n = self.converged.shape
        self.p = dec[:, 3].reshape(self.runs, self.n)
        rows = list(csv.DictReader(open(layout_csv)))
        self.base = np.array([[float(r["x_mm"]), float(r["y_mm"])] for r in rows])
        self.nb = [list(map(int, r["neighbours"].split(";"))) if r["neighbours"] else [] for r in rows]
        self.kinematics()

    @classmethod
    def without_decisions(cls, h5, count, like):
        """The first `count` runs of a dataset, on the layout of `like`."""
        self = cls.__new__(cls)
        with h5py.File(h5, "r") as f:
            self.targets = f["runs/targets_mm"][:count]
            self.converged = f["runs/converged"][:count].astype(float)
        self.runs, self.n = self.converged.shape
        self.p = None
        self.base, self.nb = like.base, like.nb
        self.kinematics()
        return self

    def kinematics(self):
        # Inverse kinematics, clockwise parity (beta in [0, 180]).
        d = self.targets - self.base[None]
        r = np.hypot(d[..., 0], d[..., 1])
        c = np.clip((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1, 1)
        beta = np.degrees(np.arccos(c))
        tb = np.radians(beta)
        alpha = (np.degrees(np.arctan2(d[..., 1], d[..., 0]) -
                            np.arctan2(L2 * np.sin(tb), L1 + L2 * np.cos(tb)))) % 360
        self.da = ((alpha + 180) % 360) - 180  # signed, the short way from 0
        self.db = beta - 180.0
        self.span = np.maximum(np.abs(self.da), np.abs(self.db))  # degrees until the path ends

    def arm(self, k, t):
        """Robot k's beta arm (joint, tip) in every run after t degrees of its free path."""
        a = np.sign(self.da[:, k]) * np.minimum(t, np.abs(self.da[:, k]))
        b = 180 + np.sign(self.db[:, k]) * np.minimum(t, np.abs(self.db[:, k]))
        ar, abr = np.radians(a), np.radians(a + b)
        j = self.base[k] + np.stack([L1 * np.cos(ar), L1 * np.sin(ar)], -1)
        tip = j + np.stack([L2 * np.cos(abr), L2 * np.sin(abr)], -1)
        return j, tip


def segdist(a0, a1, b0, b1):
    """Distance of segments a0-a1 and b0-b1, row by row (no crossing for non-colliding arms)."""
    def ps(pt, s0, s1):
        v = s1 - s0
        w = pt - s0
        t = np.clip((w * v).sum(-1) / (v * v).sum(-1), 0, 1)
        return np.linalg.norm(pt - (s0 + t[..., None] * v), axis=-1)
    return np.minimum.reduce([ps(a0, b0, b1), ps(a1, b0, b1), ps(b0, a0, a1), ps(b1, a0, a1)])


def logit(p):
    q = np.clip(p, 1e-6, 1 - 1e-6)
    return np.log(q / (1 - q))


def fit_logistic(X, y, iters=30):
    """Newton's method for the logistic regression of y on the columns of X."""
    w = np.zeros(X.shape[1])
    for _ in range(iters):
        q = 1 / (1 + np.exp(-(X @ w)))
        g = X.T @ (q - y)
        H = (X * (q * (1 - q))[:, None]).T @ X + 1e-6 * np.eye(X.shape[1])
        w -= np.linalg.solve(H, g)
    return w


def auc(s, y):
    """The ROC AUC of scores s for 0/1 labels y, tied scores given their mean rank (as
    `bundle score`'s RocAuc counts a tie as half)."""
    _, inverse, counts = np.unique(s, return_inverse=True, return_counts=True)
    ranks = (np.cumsum(counts) - (counts - 1) / 2.0)[inverse]
    pos = y == 1
    npos = pos.sum()
    return (ranks[pos].sum() - npos * (npos + 1) / 2) / (npos * (len(y) - npos))


def load_pool_mlp(path):
    """The MLP of an all-robot pool file (format version 2: header, data, bases, robots,
    ordered, params): (layout robots, logit_and_gradient), the latter giving the logits of rows X
    and their gradients with respect to X."""
    s = open(path, "rb").read()
    at = s.index(b"\ndata\n")
    kv = dict(line.split(" ", 1) for line in s[:at].decode().split("\n")[1:])
    assert kv["model"] == "mlp" and kv["scope"] == "all", "an all-robot MLP pool"
    sizes = [int(v) for v in kv["layers"].split(",")]
    nz, m, npar = int(kv["layout_robots"]), int(kv["pooled_robots"]), int(kv["parameters"])
    off = at + 6 + nz * 16 + m * 8 * 4
    P = np.frombuffer(s[off:off + npar * 4], dtype="<f4").astype(np.float64)
    W, B = [], []
    k = 0
    for a, b in zip(sizes[:-1], sizes[1:]):
        W.append(P[k:k + a * b].reshape(a, b))
        k += a * b
        B.append(P[k:k + b])
        k += b

    def logit_and_gradient(X):
        h, masks = X, []
        for j in range(len(W)):
            z = h @ W[j] + B[j]
            if j < len(W) - 1:
                masks.append(z > 0)
                h = np.maximum(z, 0)
            else:
                h = z
        g = np.ones((len(X), 1))
        for j in range(len(W) - 1, -1, -1):
            g = g @ W[j].T
            if j > 0:
                g = g * masks[j - 1]
        return h[:, 0], g

    return nz, logit_and_gradient


def rbf_kernel(A, C, gamma):
    """exp(-gamma |a - c|^2) for every row a of A and c of C."""
    d = (A * A).sum(1)[:, None] + (C * C).sum(1)[None, :] - 2 * A @ C.T
    return np.exp(-gamma * np.maximum(d, 0))
