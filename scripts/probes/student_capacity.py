#!/usr/bin/env python3
"""Issue 14 probe: can a served-size RBF model follow the pooled MLP teacher? For a few robots,
an RBF expansion on M centres (the first M fit runs; least squares with a ridge of LAMBDA x the
mean diagonal, an unpenalized intercept) is fitted to the teacher's logits (clipped to [-8, 8])
on T fit runs, and its correlation with the teacher's logits on held-out runs is reported: the
best a per-robot model of that many support vectors can do with the teacher's own features
(the pooled rows), far more fit runs than a student's and no outcomes needed. --ard scales each
feature by the RMS of the teacher's gradient along it (its importance) over the fit rows;
--pow2 makes that one weight per source rounded to a power of two. Constrained rows only.
--noise instead: the swarm rate's r on the held-out runs of a student whose logits were the
teacher's plus independent Gaussian noise, at correlations 0.85, 0.90 and 0.95 with the teacher
(each robot's sigmoid refitted on the outcomes): what correlation r 0.75 asks for.
Usage: scripts/probes/student_capacity.py POOL FIT.npy HELDOUT.npy HELDOUT_DEC.csv
  [--fit-runs T] [--centres M] [--sigma S] [--lam L] [--ard] [--robots 0,5,...]
(POOL an all-robot MLP pool, astroconv pool train --model mlp --robots all; FIT.npy and
HELDOUT.npy from astroconv pool export --robots all; HELDOUT_DEC.csv from astroconv pool
decisions POOL on the held-out runs.)"""
import argparse

import numpy as np

from freepaths import fit_logistic, load_pool_mlp, rbf_kernel

ap = argparse.ArgumentParser()
for name in ("pool", "fit", "heldout", "heldout_dec"):
    ap.add_argument(name)
ap.add_argument("--fit-runs", type=int, default=4500)
ap.add_argument("--centres", type=int, default=1100)
ap.add_argument("--sigma", type=float, default=2.4)
ap.add_argument("--lam", type=float, default=1e-5)
ap.add_argument("--ard", action="store_true")
ap.add_argument("--pow2", action="store_true",
                help="with --ard: one weight a source (a robot's dx, dy together; a pair's "
                "approach), rounded to a power of two (what the evaluator's exact sums allow)")
ap.add_argument("--robots", default="0,5,40,100,200,300,400,450,480,486")
ap.add_argument("--noise", action="store_true")
args = ap.parse_args()

if args.noise:
    dec = np.genfromtxt(args.heldout_dec, delimiter=",", skip_header=1)
    runs, nz = int(dec[:, 0].max()) + 1, int(dec[:, 1].max()) + 1
    t, y = dec[:, 2].reshape(runs, nz), dec[:, 3].reshape(runs, nz)

    def rate_r(s):
        p = np.zeros_like(s)
        for i in range(nz):  # a sigmoid of a s + b per robot (logistic regression)
            X = np.column_stack([s[:, i], np.ones(len(s))])
            p[:, i] = 1 / (1 + np.exp(-np.clip(X @ fit_logistic(X, y[:, i]), -30, 30)))
        return np.corrcoef(p.mean(1), y.mean(1))[0, 1]

    rng = np.random.default_rng(1)
    print("the teacher: r %.3f" % rate_r(t))
    for c in (0.85, 0.90, 0.95):
        noisy = t + rng.standard_normal(t.shape) * t.std(0) * np.sqrt(1 / c ** 2 - 1)
        print("correlation %.2f with the teacher: r %.3f" % (c, rate_r(noisy)))
    raise SystemExit(0)

nz, logit_and_gradient = load_pool_mlp(args.pool)
kernel = rbf_kernel


F = np.load(args.fit, mmap_mode="r")
H = np.load(args.heldout)
d = F.shape[1] - 3
Xh = H[:, 3:].reshape(-1, nz, d).astype(np.float64)
dec = np.genfromtxt(args.heldout_dec, delimiter=",", skip_header=1)
th = np.full((len(Xh), nz), np.nan)
th[dec[:, 0].astype(int), dec[:, 1].astype(int)] = dec[:, 2]
T, M, gamma = args.fit_runs, args.centres, 1 / (2 * args.sigma ** 2)
corr = []
for i in [int(r) for r in args.robots.split(",")]:
    X = np.asarray(F[i:T * nz:nz, 3:], dtype=np.float64)  # robot i's rows of the first T runs
    y, g = logit_and_gradient(X)
    w = np.ones(d)
    if args.ard:
        w = np.sqrt((g ** 2).mean(0))
        if args.pow2:  # the seven robots' (dx, dy) and the six approaches; the rest is constant
            for j in range(7):
                w[2 * j:2 * j + 2] = np.sqrt((w[2 * j:2 * j + 2] ** 2).mean())
        w /= w.mean()
        if args.pow2:
            w = 2.0 ** np.round(np.log2(np.maximum(w, 1e-6)))
    y = np.clip(y, -8, 8)
    Xw = X * w
    C = Xw[:M]
    G, h = np.zeros((M + 1, M + 1)), np.zeros(M + 1)
    for a in range(0, T, 5000):
        A = np.hstack([kernel(Xw[a:a + 5000], C, gamma), np.ones((len(Xw[a:a + 5000]), 1))])
        G += A.T @ A
        h += A.T @ y[a:a + 5000]
    R = args.lam * np.trace(G) / M * np.eye(M + 1)
    R[M, M] = 0
    coef = np.linalg.solve(G + R, h)
    pred = np.hstack([kernel(Xh[:, i] * w, C, gamma), np.ones((len(Xh), 1))]) @ coef
    corr.append(np.corrcoef(pred, th[:, i])[0, 1])
how = (", ARD, powers of two" if args.pow2 else ", ARD") if args.ard else ""
print("fit runs %d, centres %d, sigma %g, lambda %g%s: correlation with the teacher %.3f "
      "(robots: %s)" % (T, M, args.sigma, args.lam, how, np.mean(corr),
                        " ".join("%.3f" % c for c in corr)))
