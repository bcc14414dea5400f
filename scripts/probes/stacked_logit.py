#!/usr/bin/env python3
"""Issue 14 probe: per-robot RBF SVMs (libsvm's own `svm-train`) that see the pooled MLP's logit
of their robot as a feature (stacking), scored on held-out outcomes. Distillation (ridge_student.py,
`train --teacher`) asks a served-size RBF expansion to reproduce the MLP's function and loses most
of its swarm signal; stacking lets each robot's SVM read that function's value instead, so the
SVM's job shrinks to calibrating and correcting it in a few dimensions.

Per robot i and a feature choice (--inputs, comma-separated):
  logit   the MLP's logit of robot i (clipped to [-8, 8])
  hood    the logits of its neighbours (the pooled row's six slots; a missing one reads 0)
  own     its target offset from its base (the pooled row's dx, dy)
  row     the whole pooled row (the MLP's inputs: offsets, approaches, slot columns)
each column min-max scaled to [-1, 1] over the training runs (as bundles do), then libsvm's
C-SVC (RBF, -c C -g 1/(2 sigma^2), class weight -w1 W) on the first N student runs, its decision
values computed here from the model file, Platt's sigmoid a f + b fitted (smoothed targets) on
the next K student runs, which the SVM did not see (what a bundle's calibration does,
core/model/calibration.h), and the held-out runs: per robot its AUC (ties at their mean rank) and
BA at p 0.5, their means over the robots (as `bundle score` gives them), the swarm rate's r, MAE
against a constant's, the selection gain, and the support vectors (the evaluator's work is their
number x the dimension). The MLP's logit alone gets its sigmoid on the same K runs.
Usage: scripts/probes/stacked_logit.py POOL STUDENT.npy HELDOUT.npy [--inputs logit,own]
  [--runs N] [--calibration-runs K] [--sigma S] [--c C] [--w1 W] [--robots R] [--jobs J]
(POOL an all-robot MLP pool, `astroconv pool train --model mlp --robots all`, trained on runs
other than the student's and the held-out ones; the .npy files from `astroconv pool export
--robots all` with the pool's features and clip.)"""
import argparse
import concurrent.futures
import os
import subprocess
import tempfile
import time

import numpy as np

from freepaths import auc, fit_logistic, load_pool_mlp

ap = argparse.ArgumentParser()
for name in ("pool", "student", "heldout"):
    ap.add_argument(name)
ap.add_argument("--inputs", default="logit")
ap.add_argument("--runs", type=int, default=2000)
ap.add_argument("--calibration-runs", type=int, default=500)
ap.add_argument("--sigma", type=float, default=1.0)
ap.add_argument("--c", type=float, default=1.0)
ap.add_argument("--w1", type=float, default=1.0)
ap.add_argument("--robots", type=int, default=0, help="only the first R robots (0: all)")
ap.add_argument("--jobs", type=int, default=2)
args = ap.parse_args()
inputs = args.inputs.split(",")
assert set(inputs) <= {"logit", "hood", "own", "row"}, "unknown input in --inputs"

nz, logit_and_gradient = load_pool_mlp(args.pool)


def per_robot(path, runs=None):
    a = np.load(path, mmap_mode="r")
    assert a.shape[0] % nz == 0
    n = a.shape[0] // nz if runs is None else min(runs, a.shape[0] // nz)
    return np.asarray(a[:n * nz]).reshape(n, nz, a.shape[1])


S = per_robot(args.student, args.runs + args.calibration_runs)
assert S.shape[0] == args.runs + args.calibration_runs, "fewer student runs than N + K"
C = S[args.runs:]  # the calibration runs
S = S[:args.runs]
H = per_robot(args.heldout)
robots = list(range(nz if args.robots == 0 else args.robots))
# Every robot's logits, run x robot (all of them: a robot's neighbours' are inputs too).
LS = np.clip(np.stack([logit_and_gradient(S[:, i, 3:].astype(np.float64))[0]
                       for i in range(nz)], 1), -8, 8)
LC = np.clip(np.stack([logit_and_gradient(C[:, i, 3:].astype(np.float64))[0]
                       for i in range(nz)], 1), -8, 8)
LH = np.clip(np.stack([logit_and_gradient(H[:, i, 3:].astype(np.float64))[0]
                       for i in range(nz)], 1), -8, 8)
# Neighbours in the pooled row's direction order: recovered from the rows' offsets is not
# possible, so from the layout the export was made of (the pool's bases and ordered ids).
blob = open(args.pool, "rb").read()
at = blob.index(b"\ndata\n")
kv = dict(line.split(" ", 1) for line in blob[:at].decode().split("\n")[1:])
m = int(kv["pooled_robots"])
ordered = np.frombuffer(blob[at + 6 + nz * 16 + m * 4:at + 6 + nz * 16 + m * 4 + m * 7 * 4],
                        dtype="<i4").reshape(m, 7)
pooled = np.frombuffer(blob[at + 6 + nz * 16:at + 6 + nz * 16 + m * 4], dtype="<i4")
assert m == nz and (pooled == np.arange(nz)).all(), "an all-robot pool of the layout's robots"


def columns(R, L, i):
    out = []
    for name in inputs:
        if name == "logit":
            out.append(L[:, i:i + 1])
        elif name == "hood":
            ids = ordered[i, 1:]
            out.append(np.where(ids >= 0, L[:, np.maximum(ids, 0)], 0.0))
        elif name == "own":
            out.append(R[:, i, 3:5].astype(np.float64))
        else:
            out.append(R[:, i, 3:].astype(np.float64))
    return np.hstack(out)


def write_libsvm(path, X, y):
    with open(path, "w") as f:
        for row, label in zip(X, y):
            f.write("%d %s\n" % (1 if label else -1,
                                 " ".join("%d:%.9g" % (k + 1, v) for k, v in enumerate(row))))


def read_model(path):
    """(gamma, rho, coefficients, support vectors, label order) of a libsvm model file."""
    lines = open(path).read().split("\n")
    kv, k = {}, 0
    while lines[k] != "SV":
        key, *vals = lines[k].split()
        kv[key] = vals
        k += 1
    sv_lines = [ln for ln in lines[k + 1:] if ln.strip()]
    d = X_dim
    coef = np.array([float(ln.split()[0]) for ln in sv_lines])
    sv = np.zeros((len(sv_lines), d))
    for j, ln in enumerate(sv_lines):
        for tok in ln.split()[1:]:
            a, b = tok.split(":")
            sv[j, int(a) - 1] = float(b)
    return float(kv["gamma"][0]), float(kv["rho"][0]), coef, sv, [int(v) for v in kv["label"]]


def decision(X, model):
    gamma, rho, coef, sv, labels = model
    d = (X * X).sum(1)[:, None] + (sv * sv).sum(1)[None, :] - 2 * X @ sv.T
    f = np.exp(-gamma * np.maximum(d, 0)) @ coef - rho
    return f if labels[0] == 1 else -f


tmp = tempfile.mkdtemp(prefix="stacked-")
X_dim = columns(S[:2], LS[:2], 0).shape[1]
gamma = 1.0 / (2.0 * args.sigma ** 2)


def platt(f, y):
    """Platt's sigmoid of decision values f for outcomes y (his smoothed targets): (a, b) with
    p = 1 / (1 + exp(-(a f + b)))."""
    npos, nneg = y.sum(), len(y) - y.sum()
    t = np.where(y == 1, (npos + 1) / (npos + 2), 1 / (nneg + 2))
    return fit_logistic(np.column_stack([f, np.ones(len(f))]), t)


def fit(i):
    Xs, Xc, Xh = columns(S, LS, i), columns(C, LC, i), columns(H, LH, i)
    lo, hi = Xs.min(0), Xs.max(0)
    span = np.where(hi > lo, hi - lo, 1.0)
    Xs, Xc, Xh = (np.where(hi > lo, 2 * (X - lo) / span - 1, 0.0) for X in (Xs, Xc, Xh))
    ys, yc = S[:, i, 2].astype(np.float64), C[:, i, 2].astype(np.float64)
    if ys.min() == ys.max():  # one class: a constant (its calibration runs' rate, smoothed)
        return i, np.full(len(Xh), (yc.sum() + 1) / (len(yc) + 2)), 0
    base = os.path.join(tmp, "r%d" % i)
    write_libsvm(base + ".train", Xs, ys)
    subprocess.run(["svm-train", "-q", "-s", "0", "-t", "2", "-c", str(args.c), "-g", str(gamma),
                    "-w1", str(args.w1), "-w-1", "1", base + ".train", base + ".model"],
                   check=True)
    model = read_model(base + ".model")
    ab = platt(decision(Xc, model), yc)
    p = 1 / (1 + np.exp(-np.clip(ab[0] * decision(Xh, model) + ab[1], -30, 30)))
    os.remove(base + ".train")
    os.remove(base + ".model")
    return i, p, len(model[2])


t0 = time.time()
ph = np.zeros((H.shape[0], len(robots)))
pt = np.zeros_like(ph)
svs = np.zeros(len(robots), dtype=int)
with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
    for i, p, n in pool.map(fit, robots):
        ph[:, i], svs[i] = p, n
os.rmdir(tmp)
for i in robots:  # the MLP alone, its sigmoid fitted on the same calibration runs
    ab = platt(LC[:, i], C[:, i, 2].astype(float))
    pt[:, i] = 1 / (1 + np.exp(-np.clip(ab[0] * LH[:, i] + ab[1], -30, 30)))
yh = H[:, robots, 2].astype(np.float64)


def report(name, p):
    rate, sim = p.mean(1), yh.mean(1)
    r = np.corrcoef(rate, sim)[0, 1]
    mae = np.abs(rate - sim).mean()
    const = np.abs(sim - yh.mean()).mean()  # the held-out mean: a constant's best case
    # Per robot, then the mean over the robots whose held-out runs have both classes (as
    # `bundle score` does: the population-weighted figures).
    bas, aucs = [], []
    for i in range(p.shape[1]):
        pos = yh[:, i] == 1
        if 0 < pos.sum() < len(pos):
            bas.append(0.5 * ((p[pos, i] >= 0.5).mean() + (p[~pos, i] < 0.5).mean()))
            aucs.append(auc(p[:, i], yh[:, i]))
    ba, mean_auc = np.mean(bas), np.mean(aucs)
    # Selection (issue 14 §1): groups of 16 consecutive runs, the run ranked first by the
    # prediction and by the simulation, each against the group's mean simulated rate.
    g = len(sim) // 16 * 16
    ps, ss = rate[:g].reshape(-1, 16), sim[:g].reshape(-1, 16)
    rows = np.arange(len(ss))
    pick = (ss[rows, ps.argmax(1)] - ss.mean(1)).mean()
    oracle = (ss.max(1) - ss.mean(1)).mean()
    print("%s: AUC %.4f, BA %.3f, swarm r %.3f (r2 %.3f), MAE %.2f pp = %.0f %% of a "
          "constant's, selection %.2f / oracle %.2f pp = %.0f %%" %
          (name, mean_auc, ba, r, r * r, 100 * mae, 100 * mae / const,
           100 * pick, 100 * oracle, 100 * pick / oracle))


print("inputs %s (dimension %d), %d student runs + %d calibrating, sigma %g, C %g, w1 %g; %d "
      "robots, %d held-out runs; %.0f s" % (args.inputs, X_dim, S.shape[0], C.shape[0], args.sigma,
                                             args.c, args.w1,
                        len(robots), H.shape[0], time.time() - t0))
print("support vectors: %d in all, %.0f a robot (%.0f %% of the runs); SV x dimension %d" %
      (svs.sum(), svs.mean(), 100 * svs.mean() / S.shape[0], svs.sum() * X_dim))
report("the MLP's logit alone (a sigmoid a robot)", pt)
report("the stacked SVMs", ph)
