#!/usr/bin/env python3
"""Issue 14 probe: do swarm-level statistics of the served per-robot predictions explain the
swarm rate better than their mean? Usage (Debian python3 + numpy):
  astroconv layout --csv layout.csv
  astroconv bundle score B --data HELDOUT --decisions dec.csv
  scripts/probes/swarm_statistics.py dec.csv layout.csv
Prints each statistic's r with the simulated rate and a least-squares combination's r fitted on
half the runs and tested on the other half (20 random halvings)."""
import csv, sys
import numpy as np
dec = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
runs = int(dec[:, 0].max()) + 1
n = int(dec[:, 1].max()) + 1
f = dec[:, 2].reshape(runs, n); p = dec[:, 3].reshape(runs, n); y = dec[:, 4].reshape(runs, n)
nb = [list(map(int, r["neighbours"].split(";"))) if r["neighbours"] else [] for r in csv.DictReader(open(sys.argv[2]))]
sim = y.mean(1)
def feats(f, p):
    hard = (f > 0).astype(float)
    pairs = [(i, j) for i in range(n) for j in nb[i] if j > i]
    I = np.array([a for a, b in pairs]); J = np.array([b for a, b in pairs])
    both_stuck = ((1 - p[:, I]) * (1 - p[:, J])).mean(1)
    minp = np.minimum(p[:, I], p[:, J]).mean(1)
    # neighbour-averaged probability per robot
    nbmean = np.stack([p[:, nb[i]].mean(1) if nb[i] else p[:, i] for i in range(n)], 1)
    prod = (p * nbmean).mean(1)
    lowcount = (p < 0.5).mean(1)
    return np.stack([p.mean(1), hard.mean(1), both_stuck, minp, prod, lowcount, (np.tanh(f)).mean(1), np.clip(f, -2, 2).mean(1)], 1)
X = feats(f, p)
names = ["mean_p", "hard", "both_stuck", "min_p_pairs", "p_x_nbmean", "frac_p<.5", "mean_tanh_f", "mean_clip_f"]
for k, nm in enumerate(names):
    print("%-12s r %.3f" % (nm, np.corrcoef(X[:, k], sim)[0, 1]))
rng = np.random.default_rng(0)
rs = []
for rep in range(20):
    idx = rng.permutation(runs); a, b = idx[: runs // 2], idx[runs // 2:]
    A = np.c_[np.ones(len(a)), X[a]]; B = np.c_[np.ones(len(b)), X[b]]
    w, *_ = np.linalg.lstsq(A, sim[a], rcond=None)
    rs.append(np.corrcoef(B @ w, sim[b])[0, 1])
print("linear combination, half/half: r %.3f (sd %.3f)" % (np.mean(rs), np.std(rs)))
