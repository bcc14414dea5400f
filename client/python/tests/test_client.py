"""The installed astroconv_client against live servers, as a planner uses it.

Needs (tests/python_client_test.sh sets them): ASTROCONV_TARGET, a server of a constrained bundle;
ASTROCONV_TARGET_GENERALIZED, one of a generalized bundle; ASTROCONV_TARGET_WOK, one of a bundle
that names its robots (a constructed 19-hole wok: positioner ids 3000 + 10 k, holes Hkk); ASTROCONV_SOURCE, the source tree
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
    # A deadline the call cannot meet: 1,000 candidates (12 MB to encode, send and score) in 10 ms.
    # (A 1 us deadline is not reliable: gRPC may round it up to a millisecond, which a fast
    # Predict on loopback can beat.)
    with ac.Client(target, timeout=0.01) as hurried:
        with pytest.raises(ac.DeadlineExceededError):
            hurried.rank([(x, y)] * 1000)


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
    alpha, beta = ac.poses(x, y, np.full(len(x), ac.CLOCKWISE), info)
    config = {i: (alpha[i], beta[i], 0.0, 180.0, i == 2) for i in range(len(x))}
    sync_c = client.predict_configuration(config, info.collision_buffer_mm, by="robot_id")

    async def run():
        async with ac.AsyncClient(target, timeout=30.0) as c:
            got_info = await c.info()
            health = await c.health()
            p, ranked = await asyncio.gather(c.predict(x, y), c.rank([(x, y), (x, y)]))
            o = await c.optimize(field, initial=initial, max_moves=100, budget_ms=20000, seed=3)
            q = await c.predict_configuration(config, info.collision_buffer_mm, by="robot_id")
            assert (q.decision_value == sync_c.decision_value).all() and q.offline[2]
            assert q.robots_total == len(x) - 1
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


def test_configuration_round_trip(client, info):
    """A kaiju-style configuration against the server's C++ kinematics: poses() of random targets,
    the server's conversion of them, configuration_targets() and predict() all agree."""
    x, y, _ = ac.random_targets(info, random.Random(8))
    n = len(x)
    parity = np.full(n, ac.CLOCKWISE)  # the constrained bundle's
    alpha, beta = ac.poses(x, y, parity, info)
    assert alpha.dtype == np.float64 and alpha.shape == (n,)
    assert ((alpha >= 0) & (alpha < 360) & (beta >= 0) & (beta <= 180)).all()
    config = {i: (alpha[i], beta[i], 0.0, 180.0, False) for i in range(n)}
    local = ac.configuration_targets(config, info, by="robot_id")
    assert np.allclose(local["x_mm"], x, rtol=0, atol=1e-9)
    assert np.allclose(local["y_mm"], y, rtol=0, atol=1e-9)
    assert (local["parity"] == ac.CLOCKWISE).all() and not local["offline"].any()
    p = client.predict_configuration(config, info.collision_buffer_mm, by="robot_id",
                                     label="kaiju")
    assert np.allclose(p.x_mm, local["x_mm"], rtol=0, atol=1e-9)
    assert np.allclose(p.y_mm, local["y_mm"], rtol=0, atol=1e-9)
    assert (p.parity == local["parity"]).all() and p.label == "kaiju"
    q = client.predict(x, y)
    assert np.allclose(p.probability, q.probability, rtol=0, atol=1e-6)
    # Back to the angles: the poses of the server's targets are the configuration's.
    a2, b2 = ac.poses(p.x_mm, p.y_mm, p.parity, info)
    assert np.allclose(a2, alpha, rtol=0, atol=1e-7) and np.allclose(b2, beta, rtol=0, atol=1e-7)

    # Robot 5 offline: a fixed obstacle, out of the rate.
    config[5] = (alpha[5], beta[5], alpha[5], beta[5], True)
    o = client.predict_configuration(config, info.collision_buffer_mm, by="robot_id")
    assert o.offline.dtype == np.bool_ and o.offline[5] and o.offline.sum() == 1
    assert o.robots_total == n - 1
    assert o.rate == pytest.approx(o.probability[~o.offline].mean(), abs=1e-12)

    with pytest.raises(ac.InvalidArgumentError) as e:
        client.predict_configuration(config, info.collision_buffer_mm + 0.5, by="robot_id")
    assert ("trained with a collision buffer of %g mm" % info.collision_buffer_mm
            in e.value.details)
    with pytest.raises(ac.InvalidArgumentError) as e:
        client.predict_configuration(config, info.collision_buffer_mm)  # by positioner id
    assert "does not name its robots" in e.value.details
    with pytest.raises(ValueError):
        ac.configuration_targets(config, info)  # no positioner ids in this bundle
    bad = dict(config)
    bad[7] = (alpha[7], beta[7], 0.0, 170.0, False)
    with pytest.raises(ac.InvalidArgumentError) as e:
        client.predict_configuration(bad, info.collision_buffer_mm, by="robot_id")
    assert "folded formation" in e.value.details
    with pytest.raises(ValueError):
        ac.configuration_message({1: (0.0, 180.0)}, 2.0)


def test_the_wok_bundle_names_its_robots(tmp_path):
    """Robots by SDSS-V positioner id: info, predict, configurations, responses, the plot."""
    with ac.Client(setting("ASTROCONV_TARGET_WOK"), timeout=30.0) as c:
        info = c.info()
        assert info.layout == "sdss-v-apo" and info.robots == 19
        assert [b.positioner_id for b in info.bases] == [3000 + 10 * k for k in range(19)]
        assert info.bases[4].hole_id == "H04"
        assert [f.name for f in info.fiducials] == ["F%d" % k for k in range(6)]
        x, y, _ = ac.random_targets(info, random.Random(4))
        by_id = c.predict(x, y)
        order = np.random.default_rng(5).permutation(19)
        pid = np.array([info.bases[int(i)].positioner_id for i in order])
        by_pid = c.predict(x[order], y[order], positioner_ids=pid)
        assert (by_pid.decision_value == by_id.decision_value).all()
        assert by_pid.positioner_id.dtype == np.int32
        assert list(by_pid.positioner_id) == [3000 + 10 * k for k in range(19)]
        assert list(by_pid.hole_id) == ["H%02d" % k for k in range(19)]
        with pytest.raises(ac.InvalidArgumentError) as e:
            c.predict(x, y, positioner_ids=pid + 1)
        assert "unknown positioner" in e.value.details
        alpha, beta = ac.poses(x, y, np.full(19, ac.CLOCKWISE), info)
        config = {info.bases[i].positioner_id: (alpha[i], beta[i], 0.0, 180.0, i == 3)
                  for i in range(19)}
        p = c.predict_configuration(config, info.collision_buffer_mm)
        local = ac.configuration_targets(config, info)
        assert np.allclose(p.x_mm, local["x_mm"], rtol=0, atol=1e-9)
        assert p.offline[3] and p.robots_total == 18
        import matplotlib

        matplotlib.use("Agg")
        ax = ac.plot(p, info=info)
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "fiducial" in labels and "offline robot (1)" in labels
        ax.figure.savefig(tmp_path / "wok.png", dpi=60)
        assert (tmp_path / "wok.png").stat().st_size > 10000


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
