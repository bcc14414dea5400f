#!/usr/bin/env python3
"""Issue 14 probe: where the swarm rate's unexplained variance sits. For the held-out runs, the
variance of the run's sum of residuals (converged - probability) splits into the robots' own
variances (the diagonal: independent per-robot noise; for a calibrated model close to the sum of
p(1 - p)) and the covariances of pairs of robots: neighbours, the second ring and beyond. The
same split for the simulated outcomes themselves.
Usage: scripts/probes/residual_structure.py dec.csv HELDOUT.h5 layout.csv (dec.csv from astroconv
bundle score --decisions; layout.csv from astroconv layout --csv)."""
import sys

import numpy as np

from freepaths import Runs

R = Runs(sys.argv[1], sys.argv[2], sys.argv[3])
runs, n, Y, p, nb = R.runs, R.n, R.converged, R.p, R.nb
ring1 = np.zeros((n, n), bool)
for i in range(n):
    ring1[i, nb[i]] = True
off = ~np.eye(n, dtype=bool)
ring2 = ((ring1.astype(int) @ ring1.astype(int)) > 0) & ~ring1 & off
beyond = off & ~ring1 & ~ring2


def split(M):
    Mc = M - M.mean(0)
    C = Mc.T @ Mc / runs
    return C.sum(), np.trace(C), C[ring1].sum(), C[ring2].sum(), C[beyond].sum()


r = np.corrcoef(p.mean(1), Y.mean(1))[0, 1]
print("runs %d, robots %d: rate r %.3f (r^2 %.3f)" % (runs, n, r, r * r))
print("sum of p(1 - p), mean over runs: %.1f" % (p * (1 - p)).sum(1).mean())
print("%-22s %8s %8s %8s %8s %8s" % ("variance of the sum", "total", "own", "ring 1", "ring 2", "beyond"))
for name, M in [("simulated outcomes", Y), ("residuals", Y - p)]:
    t, d, a, b, c = split(M)
    print("%-22s %8.1f %8.1f %8.1f %8.1f %8.1f" % (name, t, d, a, b, c))
t_y = split(Y)[0]
t_r = split(Y - p)[0]
for goal in (0.75,):
    need = (1 - goal * goal) * t_y
    print("r %.2f needs the residuals' variance <= %.1f (now %.1f: -%.0f %%)" % (goal, need, t_r, 100 * (1 - need / t_r)))
