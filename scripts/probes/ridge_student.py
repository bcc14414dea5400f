#!/usr/bin/env python3
"""Issue 14 probe: the swarm rate's r of a served-size RBF student of the pooled MLP, for every
robot, scored on held-out outcomes (student_capacity.py stops at the correlation with the
teacher for a few robots). Per robot: an RBF expansion on the first M student runs' rows (what a
bundle would store), fitted by least squares (a ridge of LAMBDA x the mean diagonal, an
unpenalized intercept) to the teacher's logits (clipped to [-8, 8]) on the first T fit runs
(teacher-labelled: no outcomes needed), then a sigmoid a f + b fitted on the student runs'
simulated outcomes (what a bundle's calibration does), then the held-out runs: per-robot AUC
(pooled), the swarm rate's r, MAE against a constant's. --ard scales each feature by the RMS of
the teacher's gradient along it over the fit rows (mean 1); --pow2 rounds one weight a source (a
robot's dx, dy; a pair's approach) to a power of two (what the fast evaluator's exact fixed-point
sums allow); --classes 3 uses three weights shared by every robot (own offsets, neighbours'
offsets, approaches: the evaluator would need each robot's coordinates twice), --classes 2 two
(coordinates, approaches: a bundle's feature scaling can carry them as they are).
Usage: scripts/probes/ridge_student.py POOL FIT.npy STUDENT.npy HELDOUT.npy [--fit-runs T]
  [--centres M] [--sigma S] [--lam L] [--ard [--pow2 | --classes 2|3]]
(POOL an all-robot MLP pool, `astroconv pool train --model mlp --robots all`; the .npy files from
`astroconv pool export --robots all` with the pool's features and clip: FIT the teacher's
runs, STUDENT the student's runs, HELDOUT the held-out runs.)"""
import argparse
import time

import numpy as np

from freepaths import auc, fit_logistic, load_pool_mlp, rbf_kernel

ap = argparse.ArgumentParser()
for name in ("pool", "fit", "student", "heldout"):
    ap.add_argument(name)
ap.add_argument("--fit-runs", type=int, default=10000)
ap.add_argument("--centres", type=int, default=1100)
ap.add_argument("--sigma", type=float, default=2.4)
ap.add_argument("--lam", type=float, default=1e-5)
ap.add_argument("--ard", action="store_true")
ap.add_argument("--pow2", action="store_true")
ap.add_argument("--classes", type=int, default=0, choices=(0, 2, 3))
ap.add_argument("--robots", type=int, default=0, help="only the first N robots (0: all)")
args = ap.parse_args()

nz, logit_and_gradient = load_pool_mlp(args.pool)
kernel = rbf_kernel


def per_robot(path, runs=None):
    a = np.load(path, mmap_mode="r")
    assert a.shape[0] % nz == 0
    n = a.shape[0] // nz if runs is None else min(runs, a.shape[0] // nz)
    return np.asarray(a[:n * nz]).reshape(n, nz, a.shape[1])


T, M, gamma = args.fit_runs, args.centres, 1 / (2 * args.sigma ** 2)
F = per_robot(args.fit, T)
S = per_robot(args.student)
H = per_robot(args.heldout)
T = F.shape[0]
assert M <= S.shape[0], "more centres than student runs"
d = F.shape[2] - 3
robots = range(nz if args.robots == 0 else args.robots)
ph = np.zeros((H.shape[0], len(robots)))   # the student's held-out probabilities
pt = np.zeros_like(ph)                      # the teacher's, calibrated alike
yh = H[:, :len(robots), 2].astype(np.float64)
corr = []
t0 = time.time()


def ard_weights(g):
    """The features' weights from the teacher's gradients g at the fit rows: the RMS a feature
    (one a source with --pow2 and --classes), mean 1 over the 20 that vary (the 12 slot columns
    are constant for a robot)."""
    w = np.sqrt((g ** 2).mean(0))
    if args.pow2 or args.classes:
        for j in range(7):
            w[2 * j:2 * j + 2] = np.sqrt((w[2 * j:2 * j + 2] ** 2).mean())
    if args.classes:  # (own offsets,) the neighbours' offsets, the approaches
        lo = 2 if args.classes == 3 else 0
        w[lo:14] = np.sqrt((w[lo:14] ** 2).mean())
        w[14:20] = np.sqrt((w[14:20] ** 2).mean())
    w /= w[:20].mean()
    if args.pow2:
        w = 2.0 ** np.round(np.log2(np.maximum(w, 1e-6)))
    w[20:] = 1.0
    return w


shared = None
if args.ard and args.classes:  # the same weights for every robot: their geometric mean
    logs = [np.log(ard_weights(logit_and_gradient(F[:, i, 3:].astype(np.float64))[1]))
            for i in robots]
    shared = np.exp(np.mean(logs, axis=0))
    print("the classes' weights (own, neighbours, approaches): %.3f %.3f %.3f" %
          (shared[0], shared[2], shared[14]))
for i in robots:
    X = F[:, i, 3:].astype(np.float64)
    y, g = logit_and_gradient(X)
    w = np.ones(d)
    if args.ard:
        w = shared if shared is not None else ard_weights(g)
    y = np.clip(y, -8, 8)
    Xs = S[:, i, 3:].astype(np.float64)
    C = (Xs * w)[:M]
    G, h = np.zeros((M + 1, M + 1)), np.zeros(M + 1)
    for a in range(0, T, 4000):
        A = np.hstack([kernel(X[a:a + 4000] * w, C, gamma), np.ones((len(X[a:a + 4000]), 1))])
        G += A.T @ A
        h += A.T @ y[a:a + 4000]
    R = args.lam * np.trace(G) / M * np.eye(M + 1)
    R[M, M] = 0
    coef = np.linalg.solve(G + R, h)

    def student(Z):
        return np.hstack([kernel(Z * w, C, gamma), np.ones((len(Z), 1))]) @ coef

    ys = S[:, i, 2].astype(np.float64)
    Xh = H[:, i, 3:].astype(np.float64)
    for f_s, f_h, out in ((student(Xs), student(Xh), ph),
                          (logit_and_gradient(Xs)[0], logit_and_gradient(Xh)[0], pt)):
        ab = fit_logistic(np.column_stack([f_s, np.ones(len(f_s))]), ys)
        out[:, i] = 1 / (1 + np.exp(-np.clip(ab[0] * f_h + ab[1], -30, 30)))
    corr.append(np.corrcoef(student(Xh), logit_and_gradient(Xh)[0])[0, 1])
    if i % 50 == 0:
        print("robot %d: correlation with the teacher %.3f (%.0f s)" % (i, corr[-1],
                                                                       time.time() - t0),
              flush=True)


def report(name, p):
    rate, sim = p.mean(1), yh.mean(1)
    r = np.corrcoef(rate, sim)[0, 1]
    mae = np.abs(rate - sim).mean()
    const = np.abs(sim - yh.mean()).mean()  # the held-out mean: a constant's best case
    print("%s: AUC %.4f, swarm r %.3f (r2 %.3f), MAE %.2f pp = %.0f %% of a constant's" %
          (name, auc(p.ravel(), yh.ravel()), r, r * r, 100 * mae, 100 * mae / const))


how = ((", ARD, powers of two" if args.pow2 else ", ARD, %d classes" % args.classes
        if args.classes else ", ARD") if args.ard else "")
print("fit runs %d, centres %d, sigma %g, lambda %g%s; %d robots, %d held-out runs" %
      (T, M, args.sigma, args.lam, how, len(robots), H.shape[0]))
print("correlation with the teacher's logits on the held-out runs: mean %.3f" % np.mean(corr))
report("the teacher (calibrated on the student runs)", pt)
report("the student", ph)
