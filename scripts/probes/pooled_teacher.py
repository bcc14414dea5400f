#!/usr/bin/env python3
"""Issue 14 probe: a pooled teacher (astroconv pool) against a bundle on the interior robots of
held-out runs, before distilling it. AUC of the bundle's, the pool's and the summed decision
values on the robots the pool covers; the swarm rate's r with the bundle's probabilities, and with
the interior robots' replaced by a sigmoid of the pool's (or the summed) decision values, fitted on
one half of the runs and applied to the other (both ways).
Usage: scripts/probes/pooled_teacher.py BUNDLE_DEC.csv POOL_DEC.csv
(BUNDLE_DEC.csv from astroconv bundle score --decisions, POOL_DEC.csv from astroconv pool
decisions, both on the same held-out dataset)."""
import sys

import numpy as np

bundle = np.genfromtxt(sys.argv[1], delimiter=",", skip_header=1)
pool = np.genfromtxt(sys.argv[2], delimiter=",", skip_header=1)
runs = int(bundle[:, 0].max()) + 1
n = int(bundle[:, 1].max()) + 1
if len(bundle) != runs * n:
    sys.exit("%s: not runs x robots rows" % sys.argv[1])
dv = bundle[:, 2].reshape(runs, n)
p = bundle[:, 3].reshape(runs, n)
y = bundle[:, 4].reshape(runs, n)
interior = np.unique(pool[:, 1]).astype(int)
pd = np.full((runs, n), np.nan)
pd[pool[:, 0].astype(int), pool[:, 1].astype(int)] = pool[:, 2]
if np.isnan(pd[:, interior]).any() or (pool[:, 3] != y[pool[:, 0].astype(int), pool[:, 1].astype(int)]).any():
    sys.exit("the two files are not of the same held-out runs")


def auc(s, labels):
    order = np.argsort(s, kind="mergesort")
    rank = np.empty(len(s))
    rank[order] = np.arange(1, len(s) + 1)
    pos = labels > 0.5
    npos = pos.sum()
    return (rank[pos].sum() - npos * (npos + 1) / 2) / (npos * (len(labels) - npos))


def platt(x, t, iters=100):
    """Sigmoid 1 / (1 + exp(a x + b)) by Newton's method on the log-loss."""
    a, b = -1.0, 0.0
    for _ in range(iters):
        q = 1 / (1 + np.exp(np.clip(a * x + b, -30, 30)))
        g = np.array([((t - q) * x).sum(), (t - q).sum()])
        w = q * (1 - q)
        h = np.array([[(w * x * x).sum(), (w * x).sum()], [(w * x).sum(), w.sum()]])
        a, b = np.array([a, b]) - np.linalg.solve(h + 1e-9 * np.eye(2), g)
    return a, b


yi = y[:, interior].ravel()
print("interior robots %d, runs %d" % (len(interior), runs))
print("AUC on them: bundle %.4f, pool %.4f, sum %.4f" % (
    auc(dv[:, interior].ravel(), yi), auc(pd[:, interior].ravel(), yi),
    auc((dv + pd)[:, interior].ravel(), yi)))
sim = y.mean(1)
print("swarm rate r, the bundle's probabilities: %.4f" % np.corrcoef(p.mean(1), sim)[0, 1])
half = np.arange(runs) < runs // 2
for name, score in (("the pool", pd), ("the sum", dv + pd)):
    q = p.copy()
    for fit in (half, ~half):
        a, b = platt(score[fit][:, interior].ravel(), y[fit][:, interior].ravel())
        rows = np.where(~fit)[0]
        q[np.ix_(rows, interior)] = 1 / (1 + np.exp(a * score[np.ix_(rows, interior)] + b))
    print("swarm rate r, interior robots from %s: %.4f" % (name, np.corrcoef(q.mean(1), sim)[0, 1]))
