#!/usr/bin/env python3
"""Issue 14 probe: does the closest approach of two neighbours' beta arms along their free paths (both joints at
one step a tick toward the target, from folded) carry information beyond the served model's
probability? Logistic regression of the outcome on logit(p) and path/clearance features,
fitted on half the held-out runs, AUC / log-loss on the other half.
Usage: scripts/probes/path_approach.py dec.csv HELDOUT.h5 layout.csv (dec.csv from astroconv bundle
score --decisions; layout.csv from astroconv layout --csv). Constrained (clockwise) datasets."""
import sys

import numpy as np

from freepaths import BUF, Runs, auc, fit_logistic, logit, segdist

R = Runs(sys.argv[1], sys.argv[2], sys.argv[3])
runs, n, Y, p, nb = R.runs, R.n, R.converged, R.p, R.nb
arm = R.arm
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
lp = logit(p)
half = runs // 2
for name, cols in [("logit p", []), ("+ path approach", [0, 1]), ("+ final clearance", [2]), ("+ both", [0, 1, 2])]:
    def X(sl):
        parts = [np.ones(lp[sl].size), lp[sl].ravel()] + [F[sl][..., k].ravel() for k in cols]
        # interactions with nothing; plain
        return np.stack(parts, 1)
    w = fit_logistic(X(slice(0, half)), Y[:half].ravel())
    s = X(slice(half, runs)) @ w
    q = 1 / (1 + np.exp(-s))
    yv = Y[half:].ravel()
    ll = -np.mean(yv * np.log(q) + (1 - yv) * np.log(1 - q))
    # swarm rate r on the test half
    rate_pred = q.reshape(runs - half, n).mean(1); rate_sim = Y[half:].mean(1)
    print("%-18s AUC %.4f  logloss %.4f  rate r %.3f" % (name, auc(s, yv), ll, np.corrcoef(rate_pred, rate_sim)[0, 1]))
