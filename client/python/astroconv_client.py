"""Python client for astroconv-server (astroconv.v1.ConvergencePredictor).

For survey-planning software: ask which robots of a proposed target-to-fibre assignment will
reach their targets, or rank candidate assignments, without running the coordination planner.

The gRPC stubs are generated at build time by protoc and grpc_python_plugin into build/python
(cmake target astroconv_python_stubs); put that directory and this one on PYTHONPATH. Uses
Debian's python3-grpcio, so run it with /usr/bin/python3.

    import astroconv_client as ac
    with ac.Client("localhost:50051") as c:
        info = c.info()
        targets = {0: (16.5, -4.6), 1: (43.3, 6.2), ...}           # robot id -> (x_mm, y_mm)
        result = c.predict(targets, min_rate=0.75)
        print(result.predicted_convergence_rate, result.meets_threshold)
        # the planner loop: a field [(target_id, x_mm, y_mm, priority), ...] -> a better assignment
        best = c.optimize(field, budget_ms=150)
        print(best.objective_before, best.objective_after, ac.planned(best)[0])
"""

import math
import random

import grpc

from astroconv.v1 import convergence_pb2 as pb
from astroconv.v1 import convergence_pb2_grpc as rpc

CLOCKWISE = pb.PARITY_CLOCKWISE
COUNTER_CLOCKWISE = pb.PARITY_COUNTER_CLOCKWISE


class Client:
    """A connection to one server. `root_certificates` (PEM bytes) switches on TLS; add
    `private_key` and `certificate_chain` for mTLS. `timeout` is each call's deadline (s)."""

    def __init__(self, target="localhost:50051", timeout=5.0, root_certificates=None,
                 private_key=None, certificate_chain=None):
        options = [("grpc.max_receive_message_length", 32 << 20),
                   ("grpc.max_send_message_length", 32 << 20)]
        if root_certificates is None and private_key is None:
            self._channel = grpc.insecure_channel(target, options=options)
        else:
            creds = grpc.ssl_channel_credentials(root_certificates, private_key, certificate_chain)
            self._channel = grpc.secure_channel(target, creds, options=options)
        self._stub = rpc.ConvergencePredictorStub(self._channel)
        self.timeout = timeout

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._channel.close()

    def info(self):
        """The served bundle: layout, scenario, robots (with `bases`), provenance."""
        return self._stub.GetModelInfo(pb.ModelInfoRequest(), timeout=self.timeout)

    @staticmethod
    def assignment(targets, label=""):
        """An Assignment message from {robot_id: (x_mm, y_mm) or (x_mm, y_mm, parity)}."""
        a = pb.Assignment(label=label)
        for robot_id, t in sorted(targets.items()):
            rt = a.targets.add(robot_id=robot_id, x_mm=float(t[0]), y_mm=float(t[1]))
            if len(t) > 2:
                rt.parity = t[2]
        return a

    def predict(self, targets, min_rate=None, label="", omit_robots=False):
        """Predicts one assignment ({robot_id: (x, y[, parity])} or an Assignment).
        Raises grpc.RpcError (code INVALID_ARGUMENT naming the robot and field) for bad input."""
        a = targets if isinstance(targets, pb.Assignment) else self.assignment(targets, label)
        req = pb.PredictRequest(assignment=a, omit_robots=omit_robots)
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return self._stub.Predict(req, timeout=self.timeout)

    def rank(self, candidates, min_rate=None, top_k=0):
        """Scores several assignments in one call; returns RankResponse.ranked, best first."""
        req = pb.RankRequest(top_k=top_k)
        for c in candidates:
            req.candidates.append(c if isinstance(c, pb.Assignment) else self.assignment(c))
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return self._stub.RankAssignments(req, timeout=self.timeout)


    def optimize(self, field, initial=None, mode="keep-counts", budget_ms=150, max_moves=0,
                 seed=1, deadlocked=None, changes=1):
        """The planner loop (OptimizeAssignment): from a field of targets, the assignment of
        highest expected converged science (sum of priority weight x P(converge)).

        `field`: [(target_id, x_mm, y_mm, priority), ...]. `initial`: None (the server's
        baseline planner) or {robot_id: (x_mm, y_mm, parity, target_id or None)}. `mode`:
        "keep-counts", "trade" or "repair" (with `deadlocked`, the robots that did not arrive,
        and `changes`). Returns the OptimizeResponse; `planned(response)` turns its assignment
        into the same dict form. Raises grpc.RpcError (INVALID_ARGUMENT, RESOURCE_EXHAUSTED)."""
        modes = {"keep-counts": pb.OPTIMIZE_MODE_KEEP_COUNTS, "trade": pb.OPTIMIZE_MODE_TRADE,
                 "repair": pb.OPTIMIZE_MODE_REPAIR}
        if mode not in modes:
            raise ValueError("mode must be one of %s, not %r" % (sorted(modes), mode))
        req = pb.OptimizeRequest(mode=modes[mode], budget_ms=budget_ms, max_moves=max_moves,
                                 seed=seed, repair_changes=changes)
        for target_id, x, y, priority in field:
            req.field.add(target_id=int(target_id), x_mm=float(x), y_mm=float(y),
                          priority=int(priority))
        if initial is not None:
            for robot_id, (x, y, parity, target_id) in sorted(initial.items()):
                r = req.initial.robots.add(robot_id=robot_id, x_mm=float(x), y_mm=float(y),
                                           parity=parity)
                if target_id is not None:
                    r.target_id = int(target_id)
        for r in deadlocked or []:
            req.deadlocked_robots.append(int(r))
        # The baseline planner (no initial assignment) takes seconds: its own deadline.
        timeout = max(self.timeout, budget_ms / 1000.0 + (30.0 if initial is None else 5.0))
        return self._stub.OptimizeAssignment(req, timeout=timeout)


def planned(response):
    """{robot_id: (x_mm, y_mm, parity, target_id or None)} of an OptimizeResponse."""
    return {r.robot_id: (r.x_mm, r.y_mm, r.parity, r.target_id if r.HasField("target_id") else None)
            for r in response.assignment.robots}


def random_targets(info, rng, parity=None):
    """A random target in each robot's reach annulus (area-uniform), as a planner's stand-in.
    Not collision-checked: a real planner proposes its own assignment."""
    out = {}
    r_min, r_max = info.min_reach_mm, info.max_reach_mm
    generalized = info.scenario == "generalized"
    for b in info.bases:
        r = math.sqrt(rng.uniform(r_min * r_min + 1e-6, r_max * r_max - 1e-6))
        phi = rng.uniform(0.0, 2.0 * math.pi)
        t = (b.x_mm + r * math.cos(phi), b.y_mm + r * math.sin(phi))
        if generalized:
            t = t + (parity if parity is not None else rng.choice([CLOCKWISE, COUNTER_CLOCKWISE]),)
        out[b.robot_id] = t
    return out
