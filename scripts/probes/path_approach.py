#!/usr/bin/env python3
"""Issue 14 probe: does the closest approach of two neighbours' beta arms along their free paths (both joints at
one step a tick toward the target, from folded) carry information beyond the served model's
probability? Logistic regression of the outcome on logit(p) and path/clearance features,
fitted on half the held-out runs, AUC / log-loss on the other half.
Usage: scripts/probes/path_approach.py dec.csv HELDOUT.h5 layout.csv (dec.csv from astroconv bundle
score --decisions; layout.csv from astroconv layout --csv). Constrained (clockwise) datasets."""
import csv, sys
import h5py
import numpy as np
L1, L2, BUF = 7.4, 15.0, 2.0
dec = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
with h5py.File(sys.argv[2], "r") as f:
    T = f["runs/targets_mm"][...]; Y = f["runs/converged"][...].astype(float)
runs, n = Y.shape
p = dec[:, 3].reshape(runs, n)
rows = list(csv.DictReader(open(sys.argv[3])))
base = np.array([[float(r["x_mm"]), float(r["y_mm"])] for r in rows])
nb = [list(map(int, r["neighbours"].split(";"))) if r["neighbours"] else [] for r in rows]
# IK, clockwise parity (beta in [0,180])
d = T - base[None]
r = np.hypot(d[..., 0], d[..., 1])
c = np.clip((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2), -1, 1)
beta = np.degrees(np.arccos(c))
tb = np.radians(beta)
alpha = (np.degrees(np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(L2 * np.sin(tb), L1 + L2 * np.cos(tb)))) % 360
# free path: alpha moves the short way at 0.1 deg/tick, beta from 180 at 0.1 deg/tick
da = ((alpha + 180) % 360) - 180  # signed short way from 0
db = beta - 180.0
def arm(k, t):  # t in degrees travelled
    a = np.sign(da[:, k]) * np.minimum(t, np.abs(da[:, k]))
    b = 180 + np.sign(db[:, k]) * np.minimum(t, np.abs(db[:, k]))
    ar, abr = np.radians(a), np.radians(a + b)
    j = base[k] + np.stack([L1 * np.cos(ar), L1 * np.sin(ar)], -1)
    tip = j + np.stack([L2 * np.cos(abr), L2 * np.sin(abr)], -1)
    return j, tip
def segdist(a0, a1, b0, b1):
    # exact-ish: min over endpoints-to-segment distances (no crossing for non-colliding arms)
    def ps(pt, s0, s1):
        v = s1 - s0; w = pt - s0
        t = np.clip((w * v).sum(-1) / (v * v).sum(-1), 0, 1)
        q = s0 + t[..., None] * v
        return np.hypot(*(pt - q).T) if pt.ndim == 1 else np.linalg.norm(pt - q, axis=-1)
    return np.minimum.reduce([ps(a0, b0, b1), ps(a1, b0, b1), ps(b0, a0, a1), ps(b1, a0, a1)])
ts = np.arange(0, 361, 3.0)
pairs = [(i, j) for i in range(n) for j in nb[i] if j > i]
approach = {}
final = {}
for (i, j) in pairs:
    m = np.full(runs, np.inf)
    for t in ts:
        ja, ta = arm(i, t); jb, tbb = arm(j, t)
        m = np.minimum(m, segdist(ja, ta, jb, tbb))
    approach[(i, j)] = m - 2 * BUF
    ja, ta = arm(i, 1e9); jb, tbb = arm(j, 1e9)
    final[(i, j)] = segdist(ja, ta, jb, tbb) - 2 * BUF
# per robot features: min approach over neighbours, count of neighbours with approach < 1mm, min final clearance
F = np.zeros((runs, n, 3))
for i in range(n):
    ap = [approach[(min(i, j), max(i, j))] for j in nb[i]]
    fi = [final[(min(i, j), max(i, j))] for j in nb[i]]
    if ap:
        A = np.stack(ap, 1); Fi = np.stack(fi, 1)
        F[:, i, 0] = np.clip(A.min(1), -1, 3)
        F[:, i, 1] = (A < 1.0).sum(1)
        F[:, i, 2] = np.clip(Fi.min(1), -1, 3)
lp = np.log(np.clip(p, 1e-6, 1 - 1e-6) / (1 - np.clip(p, 1e-6, 1 - 1e-6)))
def fit(X, y, iters=30):
    w = np.zeros(X.shape[1])
    for _ in range(iters):
        z = X @ w; q = 1 / (1 + np.exp(-z))
        g = X.T @ (q - y); H = (X * (q * (1 - q))[:, None]).T @ X + 1e-6 * np.eye(X.shape[1])
        w -= np.linalg.solve(H, g)
    return w
def auc(s, y):
    o = np.argsort(s); ranks = np.empty(len(s)); ranks[o] = np.arange(1, len(s) + 1)
    pos = y == 1; npos = pos.sum(); nneg = len(y) - npos
    return (ranks[pos].sum() - npos * (npos + 1) / 2) / (npos * nneg)
half = runs // 2
for name, cols in [("logit p", []), ("+ path approach", [0, 1]), ("+ final clearance", [2]), ("+ both", [0, 1, 2])]:
    def X(sl):
        parts = [np.ones(lp[sl].size), lp[sl].ravel()] + [F[sl][..., k].ravel() for k in cols]
        # interactions with nothing; plain
        return np.stack(parts, 1)
    w = fit(X(slice(0, half)), Y[:half].ravel())
    s = X(slice(half, runs)) @ w
    q = 1 / (1 + np.exp(-s))
    yv = Y[half:].ravel()
    ll = -np.mean(yv * np.log(q) + (1 - yv) * np.log(1 - q))
    # swarm rate r on the test half
    rate_pred = q.reshape(runs - half, n).mean(1); rate_sim = Y[half:].mean(1)
    print("%-18s AUC %.4f  logloss %.4f  rate r %.3f" % (name, auc(s, yv), ll, np.corrcoef(rate_pred, rate_sim)[0, 1]))
