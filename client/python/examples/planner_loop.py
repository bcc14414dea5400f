#!/usr/bin/python3
"""A survey planner's loop: propose assignments until one is predicted to meet the threshold.

Each round proposes a few candidate assignments (here: random targets, where a real planner
would permute its target-to-fibre choices), asks the server to rank them in one call, and keeps
the best. It stops at the first candidate whose predicted swarm convergence rate meets
--threshold, or after --rounds rounds. Prints one line per round and a JSON summary.

    python client/python/examples/planner_loop.py --target localhost:50051 --threshold 0.78

(with the astroconv_client package installed: README.md, "Python").
"""

import argparse
import json
import random
import sys

import astroconv_client as ac


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--target", default="localhost:50051")
    p.add_argument("--threshold", type=float, default=0.78)
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--candidates", type=int, default=8, help="assignments proposed per round")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    rng = random.Random(args.seed)
    try:
        with ac.Client(args.target) as client:
            info = client.info()
            print(f"server: bundle {info.bundle.bundle_id}, {info.layout}, {info.scenario}, {info.robots} robots")
            best = None
            for rnd in range(1, args.rounds + 1):
                candidates = [ac.random_targets(info, rng) for _ in range(args.candidates)]
                ranked = client.rank([{"x_mm": x, "y_mm": y, "parity": par, "label": f"round{rnd}-cand{k}"}
                                      for k, (x, y, par) in enumerate(candidates)],
                                     min_rate=args.threshold, top_k=1)[0]
                if best is None or ranked.rate > best["rate"]:
                    # Confirm the winner with a full Predict (per-robot outcomes).
                    result = client.predict(*candidates[ranked.index], min_rate=args.threshold)
                    best = {"round": rnd, "label": ranked.label, "rate": result.rate,
                            "converging": result.converging, "robots": result.robots_total,
                            "meets_threshold": result.meets_threshold, "bundle": result.bundle_id}
                print(f"round {rnd}: best candidate {ranked.label} rate {ranked.rate:.4f}"
                      f" ({'meets' if ranked.meets_threshold else 'below'} {args.threshold})")
                if best["meets_threshold"]:
                    break
            print(json.dumps({"threshold": args.threshold, "found": bool(best["meets_threshold"]), "best": best}))
            return 0 if best["meets_threshold"] else 1
    except ac.AstroconvError as e:
        print(f"planner_loop: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
