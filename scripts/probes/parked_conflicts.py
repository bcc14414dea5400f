#!/usr/bin/env python3
"""Issue 14 probe: beyond the served model (approach features), do the conflicts of a robot's free
path with a neighbour parked at its target, and the order in which the two arrive, carry
information? Per robot, from the targets alone:
  run_into     min over neighbours j of the clearance of i's free path to j's arm at j's target
  run_into_ord the same over the samples after j's free path has ended (j parked first)
  in_way       min over neighbours j of the clearance of j's free path to i's arm at i's target
  in_way_ord   the same over the samples after i's free path has ended (i parked first)
  hood_logit   the mean and the minimum of the neighbours' served logits
Logistic regression of the outcome on logit(p) and these, fitted on half the held-out runs,
AUC / log-loss / swarm-rate r on the other half (and the reverse, averaged).
Usage: scripts/probes/parked_conflicts.py dec.csv HELDOUT.h5 layout.csv (dec.csv from
astroconv bundle score --decisions; layout.csv from astroconv layout --csv). Constrained
(clockwise) datasets."""
import sys

import numpy as np

from freepaths import BUF, Runs, auc, fit_logistic, logit, segdist

STEP = 3.0
R = Runs(sys.argv[1], sys.argv[2], sys.argv[3])
runs, n, Y, p, nb, span = R.runs, R.n, R.converged, R.p, R.nb, R.span
arm = R.arm
ts = np.arange(0, 181, STEP)
INF = 1e9
# path_vs_parked[(i, j)]: clearance of i's path to j parked (any time, after j's path ended)
pvp, pvp_ord = {}, {}
for i in range(n):
    for j in nb[i]:
        pj0, pj1 = arm(j, 1e9)
        m = np.full(runs, INF)
        mo = np.full(runs, INF)
        for t in ts:
            a0, a1 = arm(i, t)
            dd = segdist(a0, a1, pj0, pj1) - 2 * BUF
            live = t <= span[:, i] + STEP  # i still moving at t (or just arrived)
            m = np.where(live, np.minimum(m, dd), m)
            mo = np.where(live & (t >= span[:, j]), np.minimum(mo, dd), mo)
        pvp[(i, j)] = m
        pvp_ord[(i, j)] = mo
    if i % 100 == 0:
        print("robot", i, file=sys.stderr)

CLIP = 3.0
lp = logit(p)
names = ["run_into", "run_into_ord", "in_way", "in_way_ord", "hood_logit_mean", "hood_logit_min"]
F = np.zeros((runs, n, len(names)))
for i in range(n):
    if not nb[i]:
        continue
    F[:, i, 0] = np.clip(np.min([pvp[(i, j)] for j in nb[i]], 0), -4, CLIP)
    F[:, i, 1] = np.clip(np.min([pvp_ord[(i, j)] for j in nb[i]], 0), -4, CLIP)
    F[:, i, 2] = np.clip(np.min([pvp[(j, i)] for j in nb[i]], 0), -4, CLIP)
    F[:, i, 3] = np.clip(np.min([pvp_ord[(j, i)] for j in nb[i]], 0), -4, CLIP)
    F[:, i, 4] = np.mean([lp[:, j] for j in nb[i]], 0)
    F[:, i, 5] = np.min([lp[:, j] for j in nb[i]], 0)


def design(sl, cols):
    parts = [np.ones(lp[sl].size), lp[sl].ravel()]
    for k in cols:
        x = F[sl][..., k].ravel()
        parts.append(x)
        if k < 4:  # the conflict's size, and whether there is one
            parts.append((x < 0.5).astype(float))
    return np.stack(parts, 1)


half = runs // 2
rate_sim = Y.mean(1)
print("r of the served mean probability: %.3f" % np.corrcoef(p.mean(1), rate_sim)[0, 1])
for name, cols in [("logit p", []), ("+ run_into", [0]), ("+ run_into_ord", [1]),
                   ("+ in_way", [2]), ("+ in_way_ord", [3]), ("+ all four", [0, 1, 2, 3]),
                   ("+ hood logits", [4, 5]), ("+ everything", [0, 1, 2, 3, 4, 5])]:
    res = []
    for fit_sl, test_sl in [(slice(0, half), slice(half, runs)), (slice(half, runs), slice(0, half))]:
        w = fit_logistic(design(fit_sl, cols), Y[fit_sl].ravel())
        s = design(test_sl, cols) @ w
        q = 1 / (1 + np.exp(-s))
        yv = Y[test_sl].ravel()
        ll = -np.mean(yv * np.log(q) + (1 - yv) * np.log(1 - q))
        rr = np.corrcoef(q.reshape(-1, n).mean(1), rate_sim[test_sl])[0, 1]
        res.append((auc(s, yv), ll, rr))
    a, l, rr = np.mean(res, 0)
    print("%-16s AUC %.4f  log-loss %.4f  rate r %.3f" % (name, a, l, rr))
