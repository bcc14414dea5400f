#!/usr/bin/env python3
"""Issue 14 probe: would pooling the training data of equivalent robots help? The planner's rules
do not change under translation, so the interior robots (six neighbours, each with six
neighbours) share one problem once their features are relative: the robot's target offset from
its base, the neighbours' offsets from theirs in direction order, and the pairs' closest
approaches along the free paths. A k-NN predictor (no SVM: numpy only) trained per robot on N runs
against one trained on the same N runs of every interior robot pooled (N x ~300 samples), scored
by AUC on held-out runs; the served bundle's AUC on the same robots and runs beside them.
Usage: scripts/probes/pooled_neighbourhoods.py TRAIN.h5 N dec.csv HELDOUT.h5 layout.csv [TEST_RUNS]
(dec.csv from astroconv bundle score --decisions on HELDOUT)."""
import sys

import numpy as np

from freepaths import BUF, Runs, auc, segdist

train_h5, n_train = sys.argv[1], int(sys.argv[2])
test_runs = int(sys.argv[6]) if len(sys.argv) > 6 else 200
H = Runs(sys.argv[3], sys.argv[4], sys.argv[5])


T = Runs.without_decisions(train_h5, n_train, H)
n = H.n
nb = H.nb
interior = [i for i in range(n) if len(nb[i]) == 6 and all(len(nb[j]) == 6 for j in nb[i])]


def direction_order(i):
    d = H.base[nb[i]] - H.base[i]
    ang = np.round(np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360 / 60.0) % 6
    return [nb[i][k] for k in np.argsort(ang)]


def approach(R, i, j):
    m = np.full(R.runs, np.inf)
    for t in np.arange(0, 181, 3.0):
        a0, a1 = R.arm(i, t)
        b0, b1 = R.arm(j, t)
        m = np.minimum(m, segdist(a0, a1, b0, b1))
    return np.clip(m - 2 * BUF, -4, 2)


def features(R, runs):
    cache = {}
    X = {}
    for i in interior:
        hood = [i] + direction_order(i)
        cols = [(R.targets[:runs, k] - H.base[k]) / 22.4 for k in hood]
        for j in hood[1:]:
            key = (min(i, j), max(i, j))
            if key not in cache:
                cache[key] = approach(R, *key)[:runs]
            cols.append(cache[key][:, None] / 3.0)
        X[i] = np.concatenate(cols, 1)
    return X


print("interior robots: %d; training runs %d; test runs %d" % (len(interior), n_train, test_runs), file=sys.stderr)
Xtr = features(T, n_train)
print("training features done", file=sys.stderr)
Xte = features(H, test_runs)
print("test features done", file=sys.stderr)


def knn_prob(Xq, Xt, yt, k, chunk=500):
    out = np.empty(len(Xq))
    tt = (Xt * Xt).sum(1)
    for s in range(0, len(Xq), chunk):
        q = Xq[s:s + chunk]
        d = (q * q).sum(1)[:, None] + tt[None] - 2 * q @ Xt.T
        idx = np.argpartition(d, k, axis=1)[:, :k]
        out[s:s + chunk] = yt[idx].mean(1)
    return out


ys = np.concatenate([H.converged[:test_runs, i] for i in interior])
served = np.concatenate([H.p[:test_runs, i] for i in interior])
m = len(interior)


def rate_r(prob):
    # The interior robots' rate per test run (predictions are robot-major).
    pred = prob.reshape(m, test_runs).mean(0)
    sim = ys.reshape(m, test_runs).mean(0)
    return np.corrcoef(pred, sim)[0, 1]


print("%-44s %7s %8s" % ("predictor", "AUC", "rate r"))
print("%-44s %7.4f %8.3f" % ("served bundle", auc(served, ys), rate_r(served)))
for k in (30,):
    per = np.concatenate([knn_prob(Xte[i], Xtr[i], T.converged[:, i], k) for i in interior])
    print("%-44s %7.4f %8.3f" % ("per robot k-NN (k %d, %d samples each)" % (k, n_train), auc(per, ys), rate_r(per)))
pool_X = np.concatenate([Xtr[i] for i in interior])
pool_y = np.concatenate([T.converged[:, i] for i in interior])
rng = np.random.default_rng(1)
size = min(len(pool_y), 100000)
sel = rng.choice(len(pool_y), size, replace=False)
Xq = np.concatenate([Xte[i] for i in interior])
for k in (30, 100):
    pooled = knn_prob(Xq, pool_X[sel], pool_y[sel], k)
    print("%-44s %7.4f %8.3f" % ("pooled k-NN (k %d, %d samples)" % (k, size), auc(pooled, ys), rate_r(pooled)))
