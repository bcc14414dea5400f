#!/usr/bin/env python3
"""Issue 14 probe: would pooling the training data of equivalent robots help? The planner's rules
do not change under translation, so the interior robots (six neighbours, each with six
neighbours) share one problem once their features are relative: the robot's target offset from
its base, the neighbours' offsets from theirs in direction order, and the pairs' closest
approaches along the free paths. A k-NN predictor (no SVM: numpy only) trained per robot on N runs
against one trained on the same N runs of every interior robot pooled (N x ~300 samples), scored
by AUC on held-out runs; the served bundle's AUC on the same robots and runs beside them.
With --svm K, also libsvm's RBF SVMs (the system's libsvm through ctypes, the approach
hyperparameters of six-neighbour robots) for K central interior robots: each trained on its own N
runs, and on its own runs plus --pooled-rows rows drawn from every interior robot's.
Usage: scripts/probes/pooled_neighbourhoods.py TRAIN.h5 N dec.csv HELDOUT.h5 layout.csv
  [--test-runs R] [--svm K] [--pooled-rows M] [--no-knn]
(dec.csv from astroconv bundle score --decisions on HELDOUT)."""
import argparse
import ctypes
import sys

import numpy as np

from freepaths import BUF, Runs, auc, segdist

ap = argparse.ArgumentParser()
for name in ("train", "n", "dec", "heldout", "layout"):
    ap.add_argument(name)
ap.add_argument("--test-runs", type=int, default=200)
ap.add_argument("--svm", type=int, default=0)
ap.add_argument("--pooled-rows", type=int, default=20000)
ap.add_argument("--no-knn", action="store_true")
args = ap.parse_args()
train_h5, n_train, test_runs = args.train, int(args.n), args.test_runs
H = Runs(args.dec, args.heldout, args.layout)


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
if args.no_knn:
    interior_knn = False
else:
    interior_knn = True
print("%-44s %7.4f %8.3f" % ("served bundle", auc(served, ys), rate_r(served)))
if interior_knn:
    for k in (30,):
        per = np.concatenate([knn_prob(Xte[i], Xtr[i], T.converged[:, i], k) for i in interior])
        print("%-44s %7.4f %8.3f" % ("per robot k-NN (k %d, %d samples each)" % (k, n_train),
                                     auc(per, ys), rate_r(per)))
pool_X = np.concatenate([Xtr[i] for i in interior])
pool_y = np.concatenate([T.converged[:, i] for i in interior])
rng = np.random.default_rng(1)
if interior_knn:
    size = min(len(pool_y), 100000)
    sel = rng.choice(len(pool_y), size, replace=False)
    Xq = np.concatenate([Xte[i] for i in interior])
    for k in (30, 100):
        pooled = knn_prob(Xq, pool_X[sel], pool_y[sel], k)
        print("%-44s %7.4f %8.3f" % ("pooled k-NN (k %d, %d samples)" % (k, size), auc(pooled, ys),
                                     rate_r(pooled)))

if args.svm > 0:
    lib = ctypes.CDLL("libsvm.so.3")

    class Node(ctypes.Structure):
        _fields_ = [("index", ctypes.c_int), ("value", ctypes.c_double)]

    class Problem(ctypes.Structure):
        _fields_ = [("l", ctypes.c_int), ("y", ctypes.POINTER(ctypes.c_double)),
                    ("x", ctypes.POINTER(ctypes.POINTER(Node)))]

    class Param(ctypes.Structure):
        _fields_ = [("svm_type", ctypes.c_int), ("kernel_type", ctypes.c_int),
                    ("degree", ctypes.c_int), ("gamma", ctypes.c_double),
                    ("coef0", ctypes.c_double), ("cache_size", ctypes.c_double),
                    ("eps", ctypes.c_double), ("C", ctypes.c_double),
                    ("nr_weight", ctypes.c_int), ("weight_label", ctypes.POINTER(ctypes.c_int)),
                    ("weight", ctypes.POINTER(ctypes.c_double)), ("nu", ctypes.c_double),
                    ("p", ctypes.c_double), ("shrinking", ctypes.c_int),
                    ("probability", ctypes.c_int)]

    lib.svm_train.restype = ctypes.c_void_p
    lib.svm_train.argtypes = [ctypes.POINTER(Problem), ctypes.POINTER(Param)]
    lib.svm_predict_values.restype = ctypes.c_double
    lib.svm_predict_values.argtypes = [ctypes.c_void_p, ctypes.POINTER(Node),
                                       ctypes.POINTER(ctypes.c_double)]
    lib.svm_get_nr_sv.argtypes = [ctypes.c_void_p]
    lib.svm_get_labels.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    lib.svm_set_print_string_function.argtypes = [ctypes.c_void_p]
    quiet = ctypes.CFUNCTYPE(None, ctypes.c_char_p)(lambda s: None)
    lib.svm_set_print_string_function(ctypes.cast(quiet, ctypes.c_void_p))

    def rows(X):
        d = X.shape[1]
        nodes = (Node * (len(X) * (d + 1)))()
        ptrs = (ctypes.POINTER(Node) * len(X))()
        for r in range(len(X)):
            for k in range(d):
                nodes[r * (d + 1) + k] = Node(k + 1, float(X[r, k]))
            nodes[r * (d + 1) + d] = Node(-1, 0.0)
            ptrs[r] = ctypes.cast(ctypes.byref(nodes, r * (d + 1) * ctypes.sizeof(Node)),
                                  ctypes.POINTER(Node))
        return nodes, ptrs

    def train_and_score(X, y, Xq):
        nodes, ptrs = rows(X)
        yy = (ctypes.c_double * len(y))(*[1.0 if v > 0.5 else -1.0 for v in y])
        prob = Problem(len(y), yy, ptrs)
        wl = (ctypes.c_int * 1)(1)
        w = (ctypes.c_double * 1)(0.8)  # constrained-approach.csv, six neighbours
        par = Param(0, 2, 3, 1.0 / (2 * 1.6 ** 2), 0.0, 500.0, 1e-3, 1.0, 1, wl, w, 0.5, 0.1, 1, 0)
        model = lib.svm_train(ctypes.byref(prob), ctypes.byref(par))
        labels = (ctypes.c_int * 2)()
        lib.svm_get_labels(model, labels)
        sign = 1.0 if labels[0] == 1 else -1.0
        qn, qp = rows(Xq)
        dv = ctypes.c_double()
        out = np.empty(len(Xq))
        for r in range(len(Xq)):
            lib.svm_predict_values(model, qp[r], ctypes.byref(dv))
            out[r] = sign * dv.value
        return out, lib.svm_get_nr_sv(model)

    centre = H.base[interior].mean(0)
    chosen = sorted(interior, key=lambda i: np.hypot(*(H.base[i] - centre)))[:args.svm]
    yq = np.concatenate([H.converged[:test_runs, i] for i in chosen])
    served_q = np.concatenate([H.p[:test_runs, i] for i in chosen])
    own, pooled = [], []
    for i in chosen:
        v, nsv = train_and_score(Xtr[i], T.converged[:, i], Xte[i])
        own.append(v)
        sel = rng.choice(len(pool_y), args.pooled_rows, replace=False)
        Xp = np.concatenate([Xtr[i], pool_X[sel]])
        yp = np.concatenate([T.converged[:, i], pool_y[sel]])
        v2, nsv2 = train_and_score(Xp, yp, Xte[i])
        pooled.append(v2)
        yi = H.converged[:test_runs, i]
        print("robot %d: own %d rows %d SVs AUC %.4f; pooled %d rows %d SVs AUC %.4f; served %.4f"
              % (i, len(Xtr[i]), nsv, auc(v, yi), len(yp), nsv2, auc(v2, yi), auc(H.p[:test_runs, i], yi)),
              file=sys.stderr, flush=True)
    print("%-44s %7.4f" % ("served bundle, %d central robots" % len(chosen), auc(served_q, yq)))
    print("%-44s %7.4f" % ("SVM per robot (%d rows each)" % n_train, auc(np.concatenate(own), yq)))
    print("%-44s %7.4f" % ("SVM own + %d pooled rows" % args.pooled_rows,
                           auc(np.concatenate(pooled), yq)))
