"""The installed astroconv_client against live servers, as a planner uses it.

Needs (tests/python_client_test.sh sets them): ASTROCONV_TARGET, a server of a constrained bundle;
ASTROCONV_TARGET_GENERALIZED, one of a generalized bundle; ASTROCONV_SOURCE, the source tree
(the proto the stubs must match); ASTROCONV_BIN, the programs (fields for optimize). Missing
settings are errors, not skips: a suite that skips itself cannot fail.
"""

import asyncio
import hashlib
import os
import random
import subprocess

import grpc
import numpy as np
import pytest

import astroconv_client as ac
from astroconv.v1 import convergence_pb2 as pb


def setting(name):
    value = os.environ.get(name)
    if not value:
        raise RuntimeError("%s is not set (tests/python_client_test.sh sets it)" % name)
    return value


@pytest.fixture(scope="session")
def target():
    return setting("ASTROCONV_TARGET")


@pytest.fixture(scope="session")
def target_generalized():
    return setting("ASTROCONV_TARGET_GENERALIZED")


@pytest.fixture(scope="session")
def client(target):
    with ac.Client(target, timeout=30.0) as c:
        yield c


@pytest.fixture(scope="session")
def info(client):
    return client.info()


@pytest.fixture(scope="session")
def field_and_base(tmp_path_factory):
    """A field of the default layout and the baseline planner's assignment of it (the CLI's)."""
    binary = os.path.join(setting("ASTROCONV_BIN"), "astroconv")
    d = tmp_path_factory.mktemp("field")
    subprocess.run([binary, "field", "--seed", "6", "--out", str(d / "f.csv")], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([binary, "assign", "--field", str(d / "f.csv"), "--seed", "3", "--out",
                    str(d / "a.csv")], check=True, stdout=subprocess.DEVNULL)
    field = [tuple(r) for r in zip(*ac.read_field_csv(str(d / "f.csv")).values())]
    initial = ac.read_assignment_csv(str(d / "a.csv"))
    return field, initial


def test_stubs_are_current(tmp_path):
    """The installed stubs were generated from this tree's proto (a stale package fails)."""
    import astroconv_client._stubs as stubs

    proto_root = os.path.join(setting("ASTROCONV_SOURCE"), "proto")
    source = os.path.join(proto_root, stubs.PROTO)
    with open(source, "rb") as f:
        assert hashlib.sha256(f.read()).hexdigest() == stubs.PROTO_SHA256, \
            "the installed stubs are older than %s: reinstall the package" % source
    out = tmp_path / "set.pb"
    subprocess.run(["protoc", "-I", proto_root, "--descriptor_set_out=%s" % out, stubs.PROTO],
                   check=True)
    from google.protobuf import descriptor_pb2

    fresh = descriptor_pb2.FileDescriptorSet.FromString(out.read_bytes()).file[0]

    def drop_json_names(messages):  # protoc's descriptor sets carry them, generated code not
        for m in messages:
            for f in m.field:
                f.ClearField("json_name")
            drop_json_names(m.nested_type)

    drop_json_names(fresh.message_type)
    installed = descriptor_pb2.FileDescriptorProto.FromString(pb.DESCRIPTOR.serialized_pb)
    assert installed == fresh, "the installed stubs do not describe %s" % source


def test_info_and_health(client, info):
    assert info.robots == 487 and len(info.bases) == 487
    assert info.scenario == "constrained"
    assert [b.robot_id for b in info.bases] == list(range(487))
    assert client.health() == "SERVING"
    assert client.health(ac.SERVICE) == "SERVING"
    with pytest.raises(ac.AstroconvError) as e:
        # The default health service answers NOT_FOUND for a service it does not know.
        client.health("no.such.Service")
    assert e.value.code == grpc.StatusCode.NOT_FOUND


def test_predict_arrays(client, info):
    x, y, parity = ac.random_targets(info, random.Random(1))
    assert parity is None  # constrained bundle
    p = client.predict(x, y, min_rate=0.5, label="one")
    n = 487
    for name, dtype in (("robot_id", np.int32), ("x_mm", np.float64), ("y_mm", np.float64),
                        ("probability", np.float64), ("decision_value", np.float64),
                        ("converges", np.bool_)):
        a = getattr(p, name)
        assert isinstance(a, np.ndarray) and a.shape == (n,) and a.dtype == dtype, name
    assert (p.robot_id == np.arange(n)).all()
    assert (p.x_mm == x).all() and (p.y_mm == y).all()
    assert (p.converges == (p.decision_value > 0)).all()
    assert ((p.probability > 0) & (p.probability < 1)).all()
    assert p.rate == pytest.approx(p.probability.mean(), abs=1e-12)
    assert p.converging == int(p.converges.sum()) and p.robots_total == n
    assert p.meets_threshold == (p.rate >= 0.5) and p.label == "one"
    assert p.bundle_id == info.bundle.bundle_id
    # Lists, robot ids in another order: the same answer, robots in id order.
    order = np.random.default_rng(2).permutation(n)
    q = client.predict(list(x[order]), list(y[order]), robot_ids=order)
    assert (q.decision_value == p.decision_value).all() and q.meets_threshold is None


def test_predict_generalized_parities(target_generalized):
    with ac.Client(target_generalized) as c:
        info = c.info()
        assert info.scenario == "generalized"
        x, y, parity = ac.random_targets(info, random.Random(3))
        assert parity.dtype == np.int32 and set(parity) <= {ac.CLOCKWISE, ac.COUNTER_CLOCKWISE}
        p = c.predict(x, y, parity)
        flipped = np.where(parity == ac.CLOCKWISE, ac.COUNTER_CLOCKWISE, ac.CLOCKWISE)
        q = c.predict(x, y, flipped)
        assert p.probability.shape == (487,) and not (p.decision_value == q.decision_value).all()
        with pytest.raises(ac.InvalidArgumentError) as e:
            c.predict(x, y)  # a generalized bundle needs every parity
        assert "parity" in e.value.details


def test_errors_carry_the_servers_code_and_message(target, client, info):
    x, y, _ = ac.random_targets(info, random.Random(1))
    with pytest.raises(ac.InvalidArgumentError) as e:
        client.predict(x[:486], y[:486])
    assert e.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "robot 486 missing" in e.value.details
    assert isinstance(e.value, ac.AstroconvError)
    far = x.copy()
    far[7] += 500.0
    with pytest.raises(ac.InvalidArgumentError) as e:
        client.predict(far, y)
    assert "robot 7" in e.value.details
    with pytest.raises(ValueError):
        client.predict(x, y[:10])  # the client's own check: lengths differ
    with pytest.raises(ac.DeadlineExceededError):
        ac.Client(target, timeout=1e-6).predict(x, y)


def test_unavailable_after_retries():
    with ac.Client("127.0.0.1:1", timeout=3.0, retries=2) as c:
        with pytest.raises(ac.UnavailableError) as e:
            c.info()
    assert e.value.code == grpc.StatusCode.UNAVAILABLE


def test_rank(client, info):
    rng = random.Random(4)
    cands = [ac.random_targets(info, rng)[:2] for _ in range(5)]
    ranked = client.rank(cands, min_rate=0.0, top_k=3)
    assert len(ranked) == 3 and all(isinstance(r, ac.Ranked) for r in ranked)
    rates = [client.predict(*cands[r.index]).rate for r in ranked]
    assert rates == pytest.approx([r.rate for r in ranked], abs=1e-12)
    assert rates == sorted(rates, reverse=True)
    assert ranked[0].label == "candidate-%d" % ranked[0].index
    mapped = client.rank([{"x_mm": cands[0][0], "y_mm": cands[0][1], "label": "m"}])
    assert mapped[0].label == "m"


def test_optimize_and_repair(client, field_and_base):
    field, initial = field_and_base
    r = client.optimize(field, initial=initial, max_moves=300, budget_ms=20000, seed=2)
    assert isinstance(r, ac.OptimizeResult)
    assert r.robot_id.dtype == np.int32 and r.target_id.dtype == np.int64
    assert r.x_mm.shape == (487,) and (r.robot_id == np.arange(487)).all()
    assert r.moves_tried == 300 and r.objective_after > r.objective_before
    assert r.per_priority_after == r.per_priority_before  # keep-counts
    science = r.target_id[r.target_id != ac.SKY]
    assert len(set(science.tolist())) == len(science)  # each target once
    # The same search again gives the same assignment; the result feeds the next call.
    again = client.optimize(field, initial=initial, max_moves=300, budget_ms=20000, seed=2)
    assert (again.x_mm == r.x_mm).all() and (again.target_id == r.target_id).all()
    dead = [int(i) for i in r.robot_id[r.target_id != ac.SKY][:2]]
    fixed = client.optimize(field, initial=r.initial(), mode="repair", deadlocked=dead,
                            changes=2)
    assert sorted(c.robot_id for c in fixed.changes) == sorted(dead)
    as_array = np.array(field, dtype=np.float64)
    columns = {"target_id": as_array[:, 0].astype(np.int64), "x_mm": as_array[:, 1],
               "y_mm": as_array[:, 2], "priority": as_array[:, 3].astype(np.int64)}
    same = client.optimize(columns, initial=initial, max_moves=300, budget_ms=20000, seed=2)
    assert (same.target_id == r.target_id).all()
    with pytest.raises(ValueError):
        client.optimize(field, initial=initial, mode="sideways")
    with pytest.raises(ac.InvalidArgumentError) as e:
        client.optimize([], initial=initial)
    assert "field: empty" in e.value.details


def test_asyncio_client_gives_the_same_answers(target, client, info, field_and_base):
    field, initial = field_and_base
    x, y, _ = ac.random_targets(info, random.Random(5))
    sync_p = client.predict(x, y)
    sync_o = client.optimize(field, initial=initial, max_moves=100, budget_ms=20000, seed=3)

    async def run():
        async with ac.AsyncClient(target, timeout=30.0) as c:
            got_info = await c.info()
            health = await c.health()
            p, ranked = await asyncio.gather(c.predict(x, y), c.rank([(x, y), (x, y)]))
            o = await c.optimize(field, initial=initial, max_moves=100, budget_ms=20000, seed=3)
            try:
                await c.predict(x[:3], y[:3])
                error = None
            except ac.InvalidArgumentError as e:
                error = e
            return got_info, health, p, ranked, o, error

    got_info, health, p, ranked, o, error = asyncio.run(run())
    assert got_info.bundle.bundle_id == info.bundle.bundle_id and health == "SERVING"
    assert (p.decision_value == sync_p.decision_value).all()
    assert ranked[0].rate == pytest.approx(sync_p.rate, abs=1e-12)
    assert (o.target_id == sync_o.target_id).all() and (o.x_mm == sync_o.x_mm).all()
    assert error is not None and error.code == grpc.StatusCode.INVALID_ARGUMENT


def test_plot_writes_a_picture(client, info, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    x, y, _ = ac.random_targets(info, random.Random(6))
    p = client.predict(x, y)
    ax = ac.plot(p, info=info)
    assert info.bundle.bundle_id in ax.get_title() and "%.3f" % p.rate in ax.get_title()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("not to converge (%d)" % (p.robots_total - p.converging) in t for t in labels)
    out = tmp_path / "map.png"
    ax.figure.savefig(out, dpi=80)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
