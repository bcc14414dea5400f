#!/usr/bin/python3
"""Combines the reports of cv-array.sbatch's tasks (REPORTS/task-*/metrics.json) into the swarm
figures one `astroconv evaluate` over all those robots gives: from each robot's fold means
(`per_robot`), the mean over robots of every metric where it is defined (as evaluate takes it),
for the swarm and per NT. Prints one JSON object with evaluate's keys (svm, knn, per_nt,
robots_evaluated, ...). Usage: cv-combine.py REPORTS"""

import glob
import json
import math
import os
import sys

KEYS = ["tpr", "tnr", "ba", "precision", "f1", "auc"]


def finite_mean(robots, model):
    out = {}
    for k in KEYS:
        v = [r[model][k] for r in robots if r[model][k] is not None and math.isfinite(r[model][k])]
        out[k] = sum(v) / len(v) if v else None
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    tasks = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(sys.argv[1], "task-*", "metrics.json")))]
    if not tasks:
        sys.exit(f"cv-combine: no task-*/metrics.json under {sys.argv[1]}")
    for field in ("scenario", "folds", "runs", "features", "data"):
        if len({str(t.get(field)) for t in tasks}) != 1:
            sys.exit(f"cv-combine: the tasks differ in {field}: not one cross-validation")
    robots = [r for t in tasks for r in t["per_robot"]]
    ids = [r["robot"] for r in robots]
    if len(ids) != len(set(ids)):
        sys.exit("cv-combine: a robot is in two tasks")
    out = {k: tasks[0][k] for k in ("scenario", "folds", "runs", "features", "data")}
    out["tasks"] = len(tasks)
    out["robots_evaluated"] = len(robots)
    out["svm"] = finite_mean(robots, "svm")
    out["knn"] = finite_mean(robots, "knn")
    out["per_nt"] = {}
    for nt in sorted({r["nt"] for r in robots}):
        sub = [r for r in robots if r["nt"] == nt]
        out["per_nt"][str(nt)] = {"robots": len(sub), "svm": finite_mean(sub, "svm"), "knn": finite_mean(sub, "knn")}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
