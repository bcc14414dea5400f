"""The synchronous and asyncio clients of astroconv.v1.ConvergencePredictor."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import grpc
import grpc.aio
import numpy as np

from astroconv.v1 import convergence_pb2 as pb
from astroconv.v1 import convergence_pb2_grpc as rpc

CLOCKWISE = pb.PARITY_CLOCKWISE
COUNTER_CLOCKWISE = pb.PARITY_COUNTER_CLOCKWISE
SERVICE = "astroconv.v1.ConvergencePredictor"
SKY = -1  # target_id of a robot on a sky position in OptimizeResult

ArrayLike = Union[Sequence[float], np.ndarray]


# ---- errors --------------------------------------------------------------------------------


class AstroconvError(Exception):
    """A failed call: `code` (grpc.StatusCode) and `details` (the server's message, which names
    the offending field or robot)."""

    def __init__(self, code: grpc.StatusCode, details: str):
        super().__init__("%s: %s" % (code.name, details))
        self.code = code
        self.details = details


class InvalidArgumentError(AstroconvError):
    """INVALID_ARGUMENT: the request was wrong (a robot missing, a target out of reach, ...)."""


class ResourceExhaustedError(AstroconvError):
    """RESOURCE_EXHAUSTED: the request is larger than the server accepts (candidates, field)."""


class UnavailableError(AstroconvError):
    """UNAVAILABLE: no server answered (after the channel's retries)."""


class DeadlineExceededError(AstroconvError):
    """DEADLINE_EXCEEDED: no answer within the call's timeout."""


_ERRORS = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgumentError,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhaustedError,
    grpc.StatusCode.UNAVAILABLE: UnavailableError,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceededError,
}


def _error(e: grpc.RpcError) -> AstroconvError:
    code = e.code()
    return _ERRORS.get(code, AstroconvError)(code, e.details() or "")


# ---- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Prediction:
    """One assignment's prediction, robots in robot-id order (numpy arrays of one length)."""

    robot_id: np.ndarray        # int32
    x_mm: np.ndarray            # float64, the targets predicted for (a configuration's fibres)
    y_mm: np.ndarray            # float64
    probability: np.ndarray     # float64, calibrated P(converge)
    decision_value: np.ndarray  # float64, the SVM's decision value
    converges: np.ndarray       # bool, decision_value > 0
    rate: float                 # predicted swarm convergence rate (mean over moving robots)
    converging: int             # moving robots with converges
    robots_total: int           # moving robots (offline ones left out)
    meets_threshold: Optional[bool]
    bundle_id: str
    label: str = ""
    parity: Optional[np.ndarray] = None         # int32, CLOCKWISE / COUNTER_CLOCKWISE
    offline: Optional[np.ndarray] = None        # bool, fixed obstacles (not in the rate)
    positioner_id: Optional[np.ndarray] = None  # int32, SDSS-V ids (0: the bundle has none)
    hole_id: Optional[np.ndarray] = None        # str, SDSS-V hole ids ("" without)


@dataclass(frozen=True)
class Ranked:
    """One candidate of rank(), best first."""

    index: int  # position in the candidates given
    label: str
    rate: float
    converging: int
    meets_threshold: Optional[bool]


@dataclass(frozen=True)
class RepairChange:
    robot_id: int
    give_up: bool             # True: to a sky position
    target_id: Optional[int]  # the new target when retargeted


@dataclass(frozen=True)
class OptimizeResult:
    """optimize()'s assignment (arrays in robot-id order; target_id SKY for sky) and search."""

    robot_id: np.ndarray   # int32
    x_mm: np.ndarray       # float64
    y_mm: np.ndarray       # float64
    parity: np.ndarray     # int32: CLOCKWISE or COUNTER_CLOCKWISE
    target_id: np.ndarray  # int64, SKY where the robot has no science target
    objective_before: float
    objective_after: float
    moves_tried: int
    moves_accepted: int
    elapsed_ms: float
    baseline_ms: float
    skipped_targets: int
    per_priority_before: tuple
    per_priority_after: tuple
    changes: tuple = field(default_factory=tuple)  # RepairChange, in the order made
    bundle_id: str = ""

    def initial(self) -> dict:
        """This assignment as optimize()'s `initial` argument."""
        return {int(r): (float(x), float(y), int(p), None if t == SKY else int(t))
                for r, x, y, p, t in zip(self.robot_id, self.x_mm, self.y_mm, self.parity,
                                         self.target_id)}


# ---- requests ------------------------------------------------------------------------------


def _vector(name: str, values: Any, dtype, n: Optional[int] = None) -> np.ndarray:
    a = np.asarray(values, dtype=dtype)
    if a.ndim != 1:
        raise ValueError("%s must be one-dimensional, got shape %s" % (name, a.shape))
    if n is not None and a.shape[0] != n:
        raise ValueError("%s has %d entries, x_mm has %d" % (name, a.shape[0], n))
    return a


def assignment_message(x_mm: ArrayLike, y_mm: ArrayLike, parity: Optional[ArrayLike] = None,
                       robot_ids: Optional[ArrayLike] = None, label: str = "", *,
                       positioner_ids: Optional[ArrayLike] = None,
                       offline: Optional[ArrayLike] = None) -> pb.Assignment:
    """The Assignment message of targets (x_mm[i], y_mm[i]) for robots robot_ids[i] (default
    0..n-1) or, on bundles of the real wok, SDSS-V positioners positioner_ids[i]; with parities
    (CLOCKWISE / COUNTER_CLOCKWISE, generalized bundles) when given; offline[i] True for a robot
    that stays where it is, a fixed obstacle (Predict only)."""
    x = _vector("x_mm", x_mm, np.float64)
    y = _vector("y_mm", y_mm, np.float64, x.shape[0])
    if robot_ids is not None and positioner_ids is not None:
        raise ValueError("give robot_ids or positioner_ids, not both")
    pos = (None if positioner_ids is None
           else _vector("positioner_ids", positioner_ids, np.int64, x.shape[0]))
    ids = (np.arange(x.shape[0], dtype=np.int32) if robot_ids is None
           else _vector("robot_ids", robot_ids, np.int64, x.shape[0]))
    par = None if parity is None else _vector("parity", parity, np.int64, x.shape[0])
    off = None if offline is None else _vector("offline", offline, bool, x.shape[0])
    a = pb.Assignment(label=label)
    for k in range(x.shape[0]):
        t = a.targets.add(x_mm=float(x[k]), y_mm=float(y[k]))
        if pos is not None:
            t.positioner_id = int(pos[k])
        else:
            t.robot_id = int(ids[k])
        if par is not None:
            t.parity = int(par[k])
        if off is not None and off[k]:
            t.offline = True
    return a


def configuration_message(configuration: Mapping, collision_buffer_mm: float, *,
                          by: str = "positioner_id", label: str = "") -> pb.Configuration:
    """A kaiju-style configuration {positioner_id: (alpha, beta, dest_alpha, dest_beta,
    is_offline)} (degrees; `by="robot_id"` when the keys are layout robot ids) and the collision
    buffer it was planned with, as the Configuration message."""
    if by not in ("positioner_id", "robot_id"):
        raise ValueError("by must be 'positioner_id' or 'robot_id', not %r" % (by,))
    c = pb.Configuration(collision_buffer_mm=float(collision_buffer_mm), label=label)
    for key, entry in sorted(configuration.items()):
        if len(entry) != 5:
            raise ValueError("configuration[%r]: want (alpha, beta, dest_alpha, dest_beta, "
                             "is_offline), got %d values" % (key, len(entry)))
        alpha, beta, dest_alpha, dest_beta, is_offline = entry
        r = c.robots.add(alpha_deg=float(alpha), beta_deg=float(beta),
                         dest_alpha_deg=float(dest_alpha), dest_beta_deg=float(dest_beta),
                         is_offline=bool(is_offline))
        setattr(r, by, int(key))
    return c


def _robot_index(info: pb.ModelInfo, by: str) -> dict:
    if by == "robot_id":
        return {b.robot_id: b for b in info.bases}
    if by != "positioner_id":
        raise ValueError("by must be 'positioner_id' or 'robot_id', not %r" % (by,))
    index = {b.positioner_id: b for b in info.bases if b.positioner_id}
    if not index:
        raise ValueError("bundle %s (layout %s) does not name its robots by positioner id; use "
                         "by='robot_id'" % (info.bundle.bundle_id, info.layout))
    return index


def configuration_targets(configuration: Mapping, info: pb.ModelInfo, *,
                          by: str = "positioner_id") -> dict:
    """The targets a kaiju-style configuration stands for, by the same kinematics and conventions
    as the server's (docs/SERVING.md): each robot's fibre at (alpha, beta), alpha from the
    focal-plane +x axis counter-clockwise, beta from the alpha arm (180 folded), the fibre at the
    beta arm's tip; parity CLOCKWISE for beta < 180, COUNTER_CLOCKWISE above (180: the
    constrained bundle's own, else CLOCKWISE). Returns numpy arrays "robot_id", "x_mm", "y_mm",
    "parity", "offline" in robot-id order."""
    index = _robot_index(info, by)
    rows = []
    for key, (alpha, beta, _da, _db, is_offline) in configuration.items():
        if int(key) not in index:
            raise ValueError("configuration: unknown %s %r" % (by, key))
        base = index[int(key)]
        # The beta arm points along alpha + beta (beta = 180: folded back over the alpha arm).
        a, b = math.radians(float(alpha)), math.radians(float(alpha) + float(beta))
        x = base.x_mm + info.alpha_arm_mm * math.cos(a) + info.beta_arm_mm * math.cos(b)
        y = base.y_mm + info.alpha_arm_mm * math.sin(a) + info.beta_arm_mm * math.sin(b)
        if float(beta) < 180.0:
            parity = CLOCKWISE
        elif float(beta) > 180.0:
            parity = COUNTER_CLOCKWISE
        else:
            parity = (info.constrained_parity if info.scenario == "constrained" else CLOCKWISE)
        rows.append((base.robot_id, x, y, parity, bool(is_offline)))
    rows.sort()
    return {"robot_id": np.array([r[0] for r in rows], dtype=np.int32),
            "x_mm": np.array([r[1] for r in rows], dtype=np.float64),
            "y_mm": np.array([r[2] for r in rows], dtype=np.float64),
            "parity": np.array([r[3] for r in rows], dtype=np.int32),
            "offline": np.array([r[4] for r in rows], dtype=bool)}


def poses(x_mm: ArrayLike, y_mm: ArrayLike, parity: ArrayLike, info: pb.ModelInfo,
          robot_ids: Optional[ArrayLike] = None) -> tuple:
    """The inverse of configuration_targets: the (alpha, beta) in degrees (alpha in [0, 360),
    beta in [0, 180] for CLOCKWISE, [180, 360] for COUNTER_CLOCKWISE) that put robot
    robot_ids[i]'s (default i) fibre on (x_mm[i], y_mm[i]). ValueError for a target out of
    reach."""
    x = _vector("x_mm", x_mm, np.float64)
    y = _vector("y_mm", y_mm, np.float64, x.shape[0])
    par = _vector("parity", parity, np.int64, x.shape[0])
    ids = (np.arange(x.shape[0]) if robot_ids is None
           else _vector("robot_ids", robot_ids, np.int64, x.shape[0]))
    bases = {b.robot_id: (b.x_mm, b.y_mm) for b in info.bases}
    la, lb = info.alpha_arm_mm, info.beta_arm_mm
    alpha = np.empty(x.shape[0])
    beta = np.empty(x.shape[0])
    for k in range(x.shape[0]):
        bx, by_ = bases[int(ids[k])]
        dx, dy = x[k] - bx, y[k] - by_
        r = math.hypot(dx, dy)
        if r < lb - la - 1e-9 or r > la + lb + 1e-9:
            raise ValueError("robot %d: target (%g, %g) is %g mm from its base, out of reach"
                             % (int(ids[k]), x[k], y[k], r))
        # |target - base|^2 = la^2 + lb^2 + 2 la lb cos(beta); beta in [0, 180] is CLOCKWISE.
        c = max(-1.0, min(1.0, (r * r - la * la - lb * lb) / (2.0 * la * lb)))
        b0 = math.degrees(math.acos(c))
        b = b0 if par[k] == CLOCKWISE else 360.0 - b0
        tb = math.radians(b)
        a = math.degrees(math.atan2(dy, dx) - math.atan2(lb * math.sin(tb),
                                                         la + lb * math.cos(tb))) % 360.0
        alpha[k], beta[k] = a, b
    return alpha, beta


def _candidate(c: Any, k: int) -> pb.Assignment:
    if isinstance(c, pb.Assignment):
        return c
    if isinstance(c, Mapping):
        return assignment_message(c["x_mm"], c["y_mm"], c.get("parity"), c.get("robot_ids"),
                                  c.get("label", "candidate-%d" % k))
    return assignment_message(*c, label="candidate-%d" % k)


def _field_rows(field_: Any) -> list:
    """(target_id, x_mm, y_mm, priority) rows of a field given as rows, an (n, 4) array or a
    mapping of four columns."""
    if isinstance(field_, Mapping):
        cols = [np.asarray(field_[k]) for k in ("target_id", "x_mm", "y_mm", "priority")]
        return list(zip(*cols))
    return [tuple(r) for r in field_]


def _optimize_request(field_: Any, initial: Optional[Mapping], mode: str, budget_ms: int,
                      max_moves: int, seed: int, deadlocked: Optional[Iterable[int]],
                      changes: int) -> pb.OptimizeRequest:
    modes = {"keep-counts": pb.OPTIMIZE_MODE_KEEP_COUNTS, "trade": pb.OPTIMIZE_MODE_TRADE,
             "repair": pb.OPTIMIZE_MODE_REPAIR}
    if mode not in modes:
        raise ValueError("mode must be one of %s, not %r" % (sorted(modes), mode))
    req = pb.OptimizeRequest(mode=modes[mode], budget_ms=int(budget_ms), max_moves=int(max_moves),
                             seed=int(seed), repair_changes=int(changes))
    for target_id, x, y, priority in _field_rows(field_):
        req.field.add(target_id=int(target_id), x_mm=float(x), y_mm=float(y),
                      priority=int(priority))
    if initial is not None:
        for robot_id, (x, y, parity, target_id) in sorted(initial.items()):
            r = req.initial.robots.add(robot_id=int(robot_id), x_mm=float(x), y_mm=float(y),
                                       parity=int(parity))
            if target_id is not None and target_id != SKY:
                r.target_id = int(target_id)
    req.deadlocked_robots.extend(int(r) for r in (deadlocked or []))
    return req


def _prediction(r: pb.PredictResponse) -> Prediction:
    ids = np.array([p.robot_id for p in r.robots], dtype=np.int32)
    return Prediction(
        robot_id=ids, x_mm=np.array([p.x_mm for p in r.robots], dtype=np.float64),
        y_mm=np.array([p.y_mm for p in r.robots], dtype=np.float64),
        parity=np.array([p.parity for p in r.robots], dtype=np.int32),
        offline=np.array([p.offline for p in r.robots], dtype=bool),
        positioner_id=np.array([p.positioner_id for p in r.robots], dtype=np.int32),
        hole_id=np.array([p.hole_id for p in r.robots], dtype=object),
        probability=np.array([p.probability for p in r.robots], dtype=np.float64),
        decision_value=np.array([p.decision_value for p in r.robots], dtype=np.float64),
        converges=np.array([p.converges for p in r.robots], dtype=bool),
        rate=r.predicted_convergence_rate, converging=r.predicted_converging,
        robots_total=r.robots_total,
        meets_threshold=r.meets_threshold if r.HasField("meets_threshold") else None,
        bundle_id=r.bundle.bundle_id, label=r.label)


def _ranked(r: pb.RankResponse) -> list:
    return [Ranked(index=x.index, label=x.label, rate=x.predicted_convergence_rate,
                   converging=x.predicted_converging,
                   meets_threshold=x.meets_threshold if x.HasField("meets_threshold") else None)
            for x in r.ranked]


def _optimized(r: pb.OptimizeResponse) -> OptimizeResult:
    robots = r.assignment.robots
    return OptimizeResult(
        robot_id=np.array([x.robot_id for x in robots], dtype=np.int32),
        x_mm=np.array([x.x_mm for x in robots], dtype=np.float64),
        y_mm=np.array([x.y_mm for x in robots], dtype=np.float64),
        parity=np.array([x.parity for x in robots], dtype=np.int32),
        target_id=np.array([x.target_id if x.HasField("target_id") else SKY for x in robots],
                           dtype=np.int64),
        objective_before=r.objective_before, objective_after=r.objective_after,
        moves_tried=r.moves_tried, moves_accepted=r.moves_accepted, elapsed_ms=r.elapsed_ms,
        baseline_ms=r.baseline_ms, skipped_targets=r.skipped_targets,
        per_priority_before=tuple(r.per_priority_before),
        per_priority_after=tuple(r.per_priority_after),
        changes=tuple(RepairChange(c.robot_id, c.give_up,
                                   c.target_id if c.HasField("target_id") else None)
                      for c in r.changes),
        bundle_id=r.bundle.bundle_id)


# ---- health (grpc.health.v1, encoded by hand: two one-field messages) ----------------------

_HEALTH_STATUS = {0: "UNKNOWN", 1: "SERVING", 2: "NOT_SERVING", 3: "SERVICE_UNKNOWN"}


def _health_request(service: str) -> bytes:
    data = service.encode()
    out = bytearray(b"\x0a" if data else b"")
    if data:
        n = len(data)
        while n >= 0x80:
            out.append((n & 0x7F) | 0x80)
            n >>= 7
        out.append(n)
        out += data
    return bytes(out)


def _health_status(data: bytes) -> str:
    # HealthCheckResponse: field 1 (status, varint); absent means 0.
    if len(data) >= 2 and data[0] == 0x08:
        return _HEALTH_STATUS.get(data[1], "UNKNOWN")
    return "UNKNOWN"


# ---- channels ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tls:
    """TLS for the channel: `root_certificates` (PEM; None: the system's), and for mTLS the
    client's `private_key` and `certificate_chain`."""

    root_certificates: Optional[bytes] = None
    private_key: Optional[bytes] = None
    certificate_chain: Optional[bytes] = None


def _channel_options(retries: int) -> list:
    # gRPC's own retry policy (the channel retries UNAVAILABLE with exponential backoff; the
    # call's deadline bounds the whole), not a loop of ours.
    config = {"methodConfig": [{
        "name": [{"service": SERVICE}],
        "retryPolicy": {"maxAttempts": max(2, min(5, retries + 1)), "initialBackoff": "0.1s",
                        "maxBackoff": "1s", "backoffMultiplier": 2,
                        "retryableStatusCodes": ["UNAVAILABLE"]}}]}
    options = [("grpc.max_receive_message_length", 32 << 20),
               ("grpc.max_send_message_length", 32 << 20)]
    if retries > 0:
        options += [("grpc.enable_retries", 1), ("grpc.service_config", json.dumps(config))]
    else:
        options += [("grpc.enable_retries", 0)]
    return options


def _credentials(tls: Union[None, bool, Tls, grpc.ChannelCredentials]):
    if tls is None or tls is False:
        return None
    if tls is True:
        return grpc.ssl_channel_credentials()
    if isinstance(tls, Tls):
        return grpc.ssl_channel_credentials(tls.root_certificates, tls.private_key,
                                            tls.certificate_chain)
    return tls


def _optimize_timeout(timeout: float, budget_ms: int, initial) -> float:
    # The baseline planner (no initial assignment) takes seconds: its own deadline.
    return max(timeout, budget_ms / 1000.0 + (60.0 if initial is None else 5.0))


class Client:
    """A connection to one astroconv-server, as a context manager.

        with Client("localhost:50051") as c:
            p = c.predict(x_mm, y_mm)          # numpy arrays, one target per robot
            print(p.rate, p.probability[p.converges == False])

    `tls`: None/False (plaintext), True (TLS, system roots), a Tls, or grpc credentials.
    `timeout`: each call's deadline in seconds. `retries`: attempts after an UNAVAILABLE answer
    (gRPC's retry policy, 0..4). Failed calls raise AstroconvError (or a subclass by code)."""

    def __init__(self, target: str = "localhost:50051", *,
                 tls: Union[None, bool, Tls, grpc.ChannelCredentials] = None,
                 timeout: float = 5.0, retries: int = 3):
        creds = _credentials(tls)
        options = _channel_options(retries)
        self._channel = (grpc.insecure_channel(target, options=options) if creds is None
                         else grpc.secure_channel(target, creds, options=options))
        self.stub = rpc.ConvergencePredictorStub(self._channel)  # the raw generated stub
        self._health = self._channel.unary_unary("/grpc.health.v1.Health/Check")
        self.timeout = timeout

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._channel.close()

    def _call(self, method, request, timeout=None):
        try:
            return method(request, timeout=self.timeout if timeout is None else timeout)
        except grpc.RpcError as e:
            raise _error(e) from None

    def info(self) -> pb.ModelInfo:
        """The served bundle (GetModelInfo): layout, scenario, robots, `bases`, provenance."""
        return self._call(self.stub.GetModelInfo, pb.ModelInfoRequest())

    def health(self, service: str = "") -> str:
        """grpc.health.v1 status: "SERVING", "NOT_SERVING" (e.g. while shutting down), ...;
        `service` "" is the server, SERVICE the predictor."""
        return _health_status(self._call(self._health, _health_request(service)))

    def predict(self, x_mm: ArrayLike, y_mm: ArrayLike, parity: Optional[ArrayLike] = None,
                robot_ids: Optional[ArrayLike] = None, *, positioner_ids: Optional[ArrayLike] = None,
                offline: Optional[ArrayLike] = None, min_rate: Optional[float] = None,
                label: str = "") -> Prediction:
        """Predicts which robots of one assignment converge: robot robot_ids[i] (default i), or
        SDSS-V positioner positioner_ids[i], goes to (x_mm[i], y_mm[i]), with parity[i] on
        generalized bundles; offline[i] True keeps it there as a fixed obstacle."""
        asked = assignment_message(x_mm, y_mm, parity, robot_ids, label,
                                   positioner_ids=positioner_ids, offline=offline)
        req = pb.PredictRequest(assignment=asked)
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _prediction(self._call(self.stub.Predict, req))

    def predict_configuration(self, configuration: Mapping, collision_buffer_mm: float, *,
                              by: str = "positioner_id", min_rate: Optional[float] = None,
                              label: str = "") -> Prediction:
        """Predicts a kaiju-style configuration {positioner_id: (alpha, beta, dest_alpha,
        dest_beta, is_offline)} planned with `collision_buffer_mm` (which must be the bundle's:
        info().collision_buffer_mm). The server converts it with its kinematics; the
        Prediction's x_mm, y_mm, parity are the targets it predicted for."""
        req = pb.PredictRequest(configuration=configuration_message(
            configuration, collision_buffer_mm, by=by, label=label))
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _prediction(self._call(self.stub.Predict, req))

    def rank(self, candidates: Iterable[Any], *, min_rate: Optional[float] = None,
             top_k: int = 0) -> list:
        """Scores several assignments in one call, best first. Each candidate: (x_mm, y_mm[,
        parity[, robot_ids]]), a mapping with those keys (and "label"), or an Assignment."""
        req = pb.RankRequest(top_k=top_k)
        req.candidates.extend(_candidate(c, k) for k, c in enumerate(candidates))
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _ranked(self._call(self.stub.RankAssignments, req))

    def optimize(self, field: Any, *, initial: Optional[Mapping] = None,
                 mode: str = "keep-counts", budget_ms: int = 150, max_moves: int = 0,
                 seed: int = 1, deadlocked: Optional[Iterable[int]] = None,
                 changes: int = 1) -> OptimizeResult:
        """The planner loop (OptimizeAssignment): the assignment of a field with the highest
        expected converged science. `field`: (target_id, x_mm, y_mm, priority) rows, an (n, 4)
        array or a mapping of those columns. `initial`: None (the server's baseline planner) or
        {robot_id: (x_mm, y_mm, parity, target_id or None)} (OptimizeResult.initial() gives
        one). `mode`: "keep-counts", "trade" or "repair" (with `deadlocked`, `changes`)."""
        req = _optimize_request(field, initial, mode, budget_ms, max_moves, seed, deadlocked,
                                changes)
        return _optimized(self._call(self.stub.OptimizeAssignment, req,
                                     _optimize_timeout(self.timeout, budget_ms, initial)))


class AsyncClient:
    """Client's API on grpc.aio: the same arguments, each method a coroutine.

        async with AsyncClient("localhost:50051") as c:
            p = await c.predict(x_mm, y_mm)
    """

    def __init__(self, target: str = "localhost:50051", *,
                 tls: Union[None, bool, Tls, grpc.ChannelCredentials] = None,
                 timeout: float = 5.0, retries: int = 3):
        creds = _credentials(tls)
        options = _channel_options(retries)
        self._channel = (grpc.aio.insecure_channel(target, options=options) if creds is None
                         else grpc.aio.secure_channel(target, creds, options=options))
        self.stub = rpc.ConvergencePredictorStub(self._channel)
        self._health = self._channel.unary_unary("/grpc.health.v1.Health/Check")
        self.timeout = timeout

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def close(self) -> None:
        await self._channel.close()

    async def _call(self, method, request, timeout=None):
        try:
            return await method(request, timeout=self.timeout if timeout is None else timeout)
        except grpc.RpcError as e:
            raise _error(e) from None

    async def info(self) -> pb.ModelInfo:
        return await self._call(self.stub.GetModelInfo, pb.ModelInfoRequest())

    async def health(self, service: str = "") -> str:
        return _health_status(await self._call(self._health, _health_request(service)))

    async def predict(self, x_mm: ArrayLike, y_mm: ArrayLike, parity: Optional[ArrayLike] = None,
                      robot_ids: Optional[ArrayLike] = None, *,
                      positioner_ids: Optional[ArrayLike] = None,
                      offline: Optional[ArrayLike] = None, min_rate: Optional[float] = None,
                      label: str = "") -> Prediction:
        asked = assignment_message(x_mm, y_mm, parity, robot_ids, label,
                                   positioner_ids=positioner_ids, offline=offline)
        req = pb.PredictRequest(assignment=asked)
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _prediction(await self._call(self.stub.Predict, req))

    async def predict_configuration(self, configuration: Mapping, collision_buffer_mm: float, *,
                                    by: str = "positioner_id", min_rate: Optional[float] = None,
                                    label: str = "") -> Prediction:
        req = pb.PredictRequest(configuration=configuration_message(
            configuration, collision_buffer_mm, by=by, label=label))
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _prediction(await self._call(self.stub.Predict, req))

    async def rank(self, candidates: Iterable[Any], *, min_rate: Optional[float] = None,
                   top_k: int = 0) -> list:
        req = pb.RankRequest(top_k=top_k)
        req.candidates.extend(_candidate(c, k) for k, c in enumerate(candidates))
        if min_rate is not None:
            req.min_convergence_rate = min_rate
        return _ranked(await self._call(self.stub.RankAssignments, req))

    async def optimize(self, field: Any, *, initial: Optional[Mapping] = None,
                       mode: str = "keep-counts", budget_ms: int = 150, max_moves: int = 0,
                       seed: int = 1, deadlocked: Optional[Iterable[int]] = None,
                       changes: int = 1) -> OptimizeResult:
        req = _optimize_request(field, initial, mode, budget_ms, max_moves, seed, deadlocked,
                                changes)
        return _optimized(await self._call(self.stub.OptimizeAssignment, req,
                                           _optimize_timeout(self.timeout, budget_ms, initial)))


def random_targets(info: pb.ModelInfo, rng, parity: Optional[int] = None):
    """(x_mm, y_mm, parity or None) arrays: a random target in each robot's reach annulus
    (area-uniform), as a planner's stand-in; not collision-checked. `rng`: random.Random."""
    r_min, r_max = info.min_reach_mm, info.max_reach_mm
    n = len(info.bases)
    x, y = np.empty(n), np.empty(n)
    par = np.empty(n, dtype=np.int32) if info.scenario == "generalized" else None
    for k, b in enumerate(info.bases):
        r = math.sqrt(rng.uniform(r_min * r_min + 1e-6, r_max * r_max - 1e-6))
        phi = rng.uniform(0.0, 2.0 * math.pi)
        x[k], y[k] = b.x_mm + r * math.cos(phi), b.y_mm + r * math.sin(phi)
        if par is not None:
            par[k] = parity if parity is not None else rng.choice([CLOCKWISE, COUNTER_CLOCKWISE])
    return x, y, par


def read_field_csv(path: str) -> dict:
    """A field file (`astroconv field`: target_id,x_mm,y_mm,priority) as optimize()'s mapping
    of columns (numpy arrays)."""
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {"target_id": np.array([int(r["target_id"]) for r in rows], dtype=np.int64),
            "x_mm": np.array([float(r["x_mm"]) for r in rows], dtype=np.float64),
            "y_mm": np.array([float(r["y_mm"]) for r in rows], dtype=np.float64),
            "priority": np.array([int(r["priority"]) for r in rows], dtype=np.int64)}


def read_assignment_csv(path: str) -> dict:
    """An assignment file (`astroconv assign` / `optimize`: robot_id,x_mm,y_mm,parity,target_id;
    parity 0 clockwise, 1 counter-clockwise; target_id empty for sky) as optimize()'s `initial`."""
    import csv

    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            parity = {"0": CLOCKWISE, "1": COUNTER_CLOCKWISE}.get(r["parity"].strip())
            if parity is None:
                raise ValueError("%s: robot %s: parity must be 0 or 1, not %r"
                                 % (path, r["robot_id"], r["parity"]))
            target = r["target_id"].strip()
            out[int(r["robot_id"])] = (float(r["x_mm"]), float(r["y_mm"]), parity,
                                       int(target) if target else None)
    return out
