"""One client process of scripts/soak.sh: calls astroconv-server until a deadline and checks every
answer. Exits 1 on the first wrong answer (printed), 0 at the deadline; prints one JSON line of
counts. Run with Debian's /usr/bin/python3 and PYTHONPATH=build/python:client/python.

Modes:
  valid  Predict and RankAssignments of fixed and random assignments. The same assignment must get
         bit-identical answers from the same bundle id (the server reloads between two bundles
         during the soak), every robot must be answered, and rates must be means of probabilities.
  bad    Bodies that are not messages, invalid assignments, over-long labels and over-size messages:
         each must get its documented code. Cancelled calls and calls whose deadline passes are
         made too: they must end CANCELLED / DEADLINE_EXCEEDED (or OK for a deadline that did not
         pass before the answer came), never anything else.
"""

import argparse
import json
import random
import sys
import time

import grpc

import astroconv_client as ac
from astroconv.v1 import convergence_pb2 as pb


def fail(message):
    print("soak_worker: wrong answer: " + message, file=sys.stderr, flush=True)
    sys.exit(1)


def expect_code(call, code, text, what):
    try:
        call()
    except grpc.RpcError as e:
        if e.code() != code or text not in (e.details() or ""):
            fail("%s: got %s %r, expected %s containing %r" % (what, e.code(), e.details(), code, text))
        return
    fail("%s: accepted, expected %s" % (what, code))


def run_valid(c, info, deadline, rng, bundle_ids):
    def assignment(seed):
        return ac.assignment_message(*ac.random_targets(info, random.Random(seed)))

    # Message level (the raw stub, gRPC's own errors): what the soak checks is the wire.
    def predict(a):
        return c.stub.Predict(pb.PredictRequest(assignment=a), timeout=c.timeout)

    fixed = assignment(1)
    seen = {}  # (bundle id, assignment seed) -> (rate, decision values)
    counts = {"predict": 0, "rank": 0}
    while time.time() < deadline:
        seed = rng.choice([1, 2, 3, rng.randrange(4, 1 << 30)])
        r = predict(fixed if seed == 1 else assignment(seed))
        counts["predict"] += 1
        if r.bundle.bundle_id not in bundle_ids:
            fail("answer from unknown bundle %s" % r.bundle.bundle_id)
        if len(r.robots) != info.robots or [p.robot_id for p in r.robots] != list(range(info.robots)):
            fail("predict answered %d robots, not each of %d once" % (len(r.robots), info.robots))
        mean = sum(p.probability for p in r.robots) / info.robots
        if abs(mean - r.predicted_convergence_rate) > 1e-9:
            fail("rate %r is not the mean probability %r" % (r.predicted_convergence_rate, mean))
        key = (r.bundle.bundle_id, seed)
        value = (r.predicted_convergence_rate, tuple(p.decision_value for p in r.robots))
        if seed <= 3:
            if key in seen and seen[key] != value:
                fail("assignment %d got a different answer from the same bundle %s" % (seed, key[0]))
            seen[key] = value
        if rng.random() < 0.25:
            cands = [assignment(rng.randrange(1 << 30)) for _ in range(8)]
            ranked = c.stub.RankAssignments(pb.RankRequest(candidates=cands), timeout=c.timeout)
            counts["rank"] += 1
            order = [x.index for x in ranked.ranked]
            if sorted(order) != list(range(8)):
                fail("rank returned indices %s" % order)
            rates = [x.predicted_convergence_rate for x in ranked.ranked]
            if rates != sorted(rates, reverse=True):
                fail("rank not best first: %s" % rates)
    return counts


def run_bad(c, info, deadline, rng, target):
    valid = ac.assignment_message(*ac.random_targets(info, random.Random(5)))

    def predict(a):
        return c.stub.Predict(pb.PredictRequest(assignment=a), timeout=c.timeout)

    channel = grpc.insecure_channel(target, options=[("grpc.max_send_message_length", 64 << 20)])
    raw_predict = channel.unary_unary("/astroconv.v1.ConvergencePredictor/Predict")
    raw_rank = channel.unary_unary("/astroconv.v1.ConvergencePredictor/RankAssignments")
    stub_predict = channel.unary_unary("/astroconv.v1.ConvergencePredictor/Predict",
                                       request_serializer=pb.PredictRequest.SerializeToString,
                                       response_deserializer=pb.PredictResponse.FromString)
    bodies = [bytes([0, 0xff, 0x13, 0x77]), bytes([0x0a, 0x7f, 1, 2]), bytes([0x18] + [0xff] * 10 + [1]),
              bytes([0x0a, 4, 0x12, 2, 0xff, 0xfe])]
    counts = {"bad_body": 0, "invalid": 0, "oversize": 0, "cancelled": 0, "expired": 0}
    IA, RE = grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.RESOURCE_EXHAUSTED
    last_oversize = 0.0
    while time.time() < deadline:
        kind = rng.randrange(5)
        if kind == 0:
            b = rng.choice(bodies)
            expect_code(lambda: raw_predict(b, timeout=5), IA, "astroconv.v1.PredictRequest", "Predict body %r" % b)
            expect_code(lambda: raw_rank(b, timeout=5), IA, "astroconv.v1.RankRequest", "Rank body %r" % b)
            counts["bad_body"] += 2
        elif kind == 1:
            a = pb.Assignment()
            a.CopyFrom(valid)
            robot = rng.randrange(info.robots)
            del a.targets[robot]
            expect_code(lambda: predict(a), IA, "robot %d missing" % robot, "missing robot")
            a.CopyFrom(valid)
            a.label = "x" * 300
            expect_code(lambda: predict(a), IA, "label: 300 bytes", "long label")
            counts["invalid"] += 2
        elif kind == 2 and time.time() - last_oversize > 1.0:
            a = pb.Assignment()
            a.CopyFrom(valid)
            a.label = "y" * (20 << 20)  # over the default limit (12.7 MB for 487 robots)
            expect_code(lambda: stub_predict(pb.PredictRequest(assignment=a), timeout=10), RE, "", "oversize")
            counts["oversize"] += 1
            last_oversize = time.time()
        elif kind == 3:
            fut = stub_predict.future(pb.PredictRequest(assignment=valid), timeout=5)
            time.sleep(rng.random() * 0.002)
            fut.cancel()
            try:
                fut.result()
            except grpc.FutureCancelledError:
                pass
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.CANCELLED:
                    fail("cancelled call ended %s %r" % (e.code(), e.details()))
            counts["cancelled"] += 1
        else:
            try:
                stub_predict(pb.PredictRequest(assignment=valid), timeout=rng.choice([1e-6, 1e-4, 1e-3]))
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.DEADLINE_EXCEEDED:
                    fail("expiring call ended %s %r" % (e.code(), e.details()))
            counts["expired"] += 1
    channel.close()
    return counts


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=["valid", "bad"])
    p.add_argument("--target", required=True)
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--bundle-ids", default="", help="comma-separated ids an answer may name")
    args = p.parse_args()
    deadline = time.time() + args.seconds
    rng = random.Random(args.seed)
    # A reload or a burst of work may make a call wait: a generous deadline for the valid calls.
    with ac.Client(args.target, timeout=30.0) as c:
        info = c.info()
        if args.mode == "valid":
            counts = run_valid(c, info, deadline, rng, set(args.bundle_ids.split(",")))
        else:
            counts = run_bad(c, info, deadline, rng, args.target)
    print(json.dumps({"mode": args.mode, "seed": args.seed, **counts}), flush=True)


if __name__ == "__main__":
    main()
