#!/usr/bin/env python3
"""Issue 14 probe: a pooled teacher that is not an SVM. The pooled SVM (astroconv pool train) is
limited to ~100,000 of the ~10 million pooled rows a 30,000-run dataset holds (libsvm's training
grows with the square of the rows); a small multilayer perceptron fitted by minibatch Adam sees all
of them. Rows from `astroconv pool export` (float32 .npy: run, robot, converged, the pooled row);
the last --val-runs runs of TRAIN are held back to pick the epoch. Writes the held-out runs'
logits as a `pool decisions` CSV (run,robot,decision,converged) for scripts/probes/pooled_teacher.py.
Usage: scripts/probes/mlp_teacher.py TRAIN.npy HELDOUT.npy OUT.csv [--hidden 128,128,64]
  [--epochs 8] [--batch 1024] [--lr 2e-3] [--val-runs 1000] [--seed 1] [--max-runs N]
(numpy with an optimized BLAS: the reference BLAS is ~20x slower)."""
import argparse
import time

import numpy as np

from freepaths import auc

ap = argparse.ArgumentParser()
ap.add_argument("train")
ap.add_argument("heldout")
ap.add_argument("out")
ap.add_argument("--hidden", default="128,128,64")
ap.add_argument("--epochs", type=int, default=8)
ap.add_argument("--batch", type=int, default=1024)
ap.add_argument("--lr", type=float, default=2e-3)
ap.add_argument("--val-runs", type=int, default=1000)
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--max-runs", type=int, default=0)
args = ap.parse_args()

A = np.load(args.train, mmap_mode="r")
runs = A[:, 0]
last = runs.max()
cut = last - args.val_runs
keep = runs <= cut
if args.max_runs:
    keep &= runs < args.max_runs
Xt = np.ascontiguousarray(A[keep, 3:])
yt = np.ascontiguousarray(A[keep, 2])
val = runs > cut
Xv = np.ascontiguousarray(A[val, 3:])
yv = np.ascontiguousarray(A[val, 2])
H = np.load(args.heldout)
Xh, yh = H[:, 3:], H[:, 2]
print("train rows %d, validation rows %d, held-out rows %d, features %d" %
      (len(yt), len(yv), len(yh), Xt.shape[1]), flush=True)

rng = np.random.default_rng(args.seed)
sizes = [Xt.shape[1]] + [int(h) for h in args.hidden.split(",")] + [1]
W = [(rng.standard_normal((a, b)) * np.sqrt(2.0 / a)).astype(np.float32)
     for a, b in zip(sizes[:-1], sizes[1:])]
B = [np.zeros(b, np.float32) for b in sizes[1:]]
params = W + B
m1 = [np.zeros_like(p) for p in params]
m2 = [np.zeros_like(p) for p in params]


def forward(X):
    acts = [X]
    h = X
    for k in range(len(W)):
        z = h @ W[k] + B[k]
        h = np.maximum(z, 0) if k < len(W) - 1 else z
        acts.append(h)
    return acts


def logits(X, chunk=65536):
    return np.concatenate([forward(X[i:i + chunk])[-1][:, 0] for i in range(0, len(X), chunk)])


def logloss(z, y):
    return float(np.mean(np.logaddexp(0, z) - y * z))


steps_per_epoch = len(yt) // args.batch
total = steps_per_epoch * args.epochs
step = 0
best = (np.inf, None)
b1, b2, eps = 0.9, 0.999, 1e-8
for epoch in range(args.epochs):
    t0 = time.time()
    perm = rng.permutation(len(yt))
    for s in range(steps_per_epoch):
        idx = perm[s * args.batch:(s + 1) * args.batch]
        acts = forward(Xt[idx])
        z = acts[-1][:, 0]
        g = ((1.0 / (1.0 + np.exp(-z))) - yt[idx])[:, None].astype(np.float32) / len(idx)
        gW, gB = [None] * len(W), [None] * len(W)
        for k in range(len(W) - 1, -1, -1):
            gW[k] = acts[k].T @ g
            gB[k] = g.sum(axis=0)
            if k > 0:
                g = (g @ W[k].T) * (acts[k] > 0)
        grads = gW + gB
        step += 1
        lr = args.lr * 0.5 * (1 + np.cos(np.pi * step / total))  # cosine decay to zero
        for p, gr, a, v in zip(params, grads, m1, m2):
            a *= b1
            a += (1 - b1) * gr
            v *= b2
            v += (1 - b2) * gr * gr
            p -= lr * (a / (1 - b1 ** step)) / (np.sqrt(v / (1 - b2 ** step)) + eps)
    zv = logits(Xv)
    lv = logloss(zv, yv)
    print("epoch %d: %.0f s, validation log-loss %.4f, AUC %.4f" %
          (epoch + 1, time.time() - t0, lv, auc(zv, yv)), flush=True)
    if lv < best[0]:
        best = (lv, [p.copy() for p in params])

for p, q in zip(params, best[1]):
    p[...] = q
zh = logits(Xh)
print("held-out: log-loss %.4f, AUC %.4f" % (logloss(zh, yh), auc(zh, yh)), flush=True)
with open(args.out, "w") as f:
    f.write("run,robot,decision,converged\n")
    for r, robot, z, y in zip(H[:, 0].astype(int), H[:, 1].astype(int), zh, yh.astype(int)):
        f.write("%d,%d,%.9g,%d\n" % (r, robot, z, y))
