"""The lab's Python usage of bearing-server over gRPC: stubs from proto/ (grpcio-tools), Solve,
Frequencies, a streamed Sweep, FitStiffness, health, a long Simulate reply. Run by tests/python/run.sh (from
tests/run.sh)."""

import math

import grpc
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc


def test_solve_the_study_case(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    req = pb2.SolveRequest(
        model=pb2.Model(defect=pb2.Defect()),
        speed_rpm=4055.0,
        harmonics=8,
        stability=True,
    )
    r = stub.Solve(req, timeout=30)
    assert r.converged
    assert r.residual_norm < 1e-10
    assert r.harmonics == 8
    assert len(r.coefficients.x.cos) == 8 and len(r.coefficients.y.sin) == 8
    # Gravity along -y: the mean vertical displacement is below the centre.
    assert r.coefficients.y.mean < 0
    assert abs(r.fundamental_hz - r.frequencies.vc_hz) < 1e-9
    assert r.HasField("stability")
    assert r.warm_start in ("none", "cache")

    # An exact repeat is answered from the warm-start cache.
    again = stub.Solve(req, timeout=30)
    assert again.warm_start == "cache"
    assert list(again.coefficients.y.cos) == list(r.coefficients.y.cos)


def test_optional_fields_have_presence(stubs, channel):
    pb2, pb2_grpc = stubs
    req = pb2.SolveRequest()
    assert not req.HasField("speed_rpm")
    stub = pb2_grpc.BearingDynamicsStub(channel)
    with pytest.raises(grpc.RpcError) as e:
        stub.Solve(req, timeout=30)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert e.value.details().startswith("speed_rpm:")


def test_invalid_input_names_the_field(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    req = pb2.SolveRequest(speed_rpm=4055.0, model=pb2.Model(bearing=pb2.Bearing(balls=2)))
    with pytest.raises(grpc.RpcError) as e:
        stub.Solve(req, timeout=30)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "model.bearing.balls" in e.value.details()
    trailers = dict(e.value.trailing_metadata() or ())
    assert trailers.get("x-error-field") == "model.bearing.balls"


def test_deadline_exceeded(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    req = pb2.SolveRequest(speed_rpm=3500.0, method="rk", timeout_ms=1)
    with pytest.raises(grpc.RpcError) as e:
        stub.Solve(req, timeout=30)
    assert e.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED


def test_frequencies(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    f = stub.Frequencies(pb2.FrequenciesRequest(speed_rpm=4055.0), timeout=10)
    assert abs(f.shaft_hz - 4055.0 / 60.0) < 1e-9
    assert abs(f.bpfo_hz - f.vc_hz) < 1e-12
    assert f.cage_ratio_form in ("raceways", "textbook")


def test_health(channel):
    health = health_pb2_grpc.HealthStub(channel)
    for service in ("bearing.v1.BearingDynamics", ""):
        r = health.Check(health_pb2.HealthCheckRequest(service=service), timeout=10)
        assert r.status == health_pb2.HealthCheckResponse.SERVING, service


def test_sweep_streams_points_then_summary(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    req = pb2.SweepRequest(from_rpm=2300, to_rpm=2400, step_rpm=25, direction="up")
    events = list(stub.Sweep(req, timeout=60))
    assert len(events) == 6
    points = [e.point for e in events[:-1]]
    assert all(e.WhichOneof("event") == "point" for e in events[:-1])
    assert [p.speed_rpm for p in points] == [2300.0, 2325.0, 2350.0, 2375.0, 2400.0]
    for p in points:
        assert p.direction == "up"
        assert p.converged
        assert p.HasField("stable")
        assert len(p.amplitude.x) == 8 and len(p.coefficients.y.cos) == 8
        # amplitude = sqrt(cos^2 + sin^2) of each harmonic.
        c, s = p.coefficients.x.cos[0], p.coefficients.x.sin[0]
        assert abs(p.amplitude.x[0] - (c * c + s * s) ** 0.5) < 1e-12 * max(1.0, p.amplitude.x[0])
    assert events[-1].WhichOneof("event") == "summary"
    summary = events[-1].summary
    assert summary.points == 5
    assert {e.direction for e in summary.linear_estimates} == {"x", "y"}
    for r in summary.resonances:
        assert r.direction in ("x", "y") and r.kind in ("primary", "superharmonic")


def test_sweep_invalid_range_names_the_field(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    with pytest.raises(grpc.RpcError) as e:
        list(stub.Sweep(pb2.SweepRequest(from_rpm=2400, to_rpm=2300, step_rpm=25), timeout=30))
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert e.value.details().startswith("to_rpm:")


def test_fit_stiffness_interval_has_two_entries(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    # E21 data from K_c = 7.26e9, clearance 2 um, W_r = 431.49 N, theta_s = pi/4 (noise-free).
    kc, d0, wr, ts = 7.26e9, 1e-6, 431.49, math.pi / 4
    pts = []
    for i in range(3, 13):
        dr = d0 + 10e-6 + 2e-6 * i
        g = 2 * max(dr * math.cos(ts) - d0, 0) ** 1.5 * math.cos(ts) + max(dr - d0, 0) ** 1.5
        pts.append(pb2.LoadPoint(load_n=2 * kc * g - wr, displacement_m=dr))
    r = stub.FitStiffness(pb2.FitStiffnessRequest(measurements=pts, rotor_weight_n=wr), timeout=30)
    assert abs(r.contact_stiffness_n_per_m1_5 / kc - 1) < 1e-6
    assert len(r.ci95) == 2 and r.ci95[0] <= r.contact_stiffness_n_per_m1_5 <= r.ci95[1]
    assert len(r.clearance_ci95) == 0
    assert r.points == 10


def test_attractor_period_two_with_multistart(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    # The study's defect at 1310 rpm: a period-2 orbit (tests/engine_attractor.rs checks it
    # against Newton on the twice-iterated period map).
    req = pb2.AttractorRequest(
        model=pb2.Model(defect=pb2.Defect()),
        speed_rpm=1310.0,
        options=pb2.AttractorOptions(transient_periods_min=100, window_periods=64),
        multistart=pb2.Multistart(count=1, size=0.2, seed=3),
    )
    r = stub.Attractor(req, timeout=60)
    a = r.attractor
    assert a.__getattribute__("class") == "period-p"
    assert a.period == 2
    assert len(a.poincare) == 64 and all(len(p.v) == 4 for p in a.poincare)
    # Period 2: every other section point repeats to the tolerance.
    for p, q in zip(a.poincare, a.poincare[2:]):
        assert max(abs(u - v) for u, v in zip(p.v, q.v)) <= a.tolerance
    assert a.HasField("lyapunov_per_s") and a.lyapunov_per_s < 0
    assert len(a.spectrum.peaks) > 0
    assert sum(len(f.starts) for f in r.attractors) == 2
    assert {s.kind for f in r.attractors for s in f.starts} == {"static", "random"}


def test_bifurcation_streams_points_then_summary(stubs, channel):
    pb2, pb2_grpc = stubs
    stub = pb2_grpc.BearingDynamicsStub(channel)
    req = pb2.BifurcationRequest(
        model=pb2.Model(defect=pb2.Defect()),
        from_rpm=1300,
        to_rpm=1320,
        step_rpm=10,
        options=pb2.AttractorOptions(transient_periods_min=100, window_periods=64),
        max_points_per_speed=4,
    )
    events = list(stub.Bifurcation(req, timeout=60))
    assert len(events) == 4
    assert all(e.WhichOneof("event") == "point" for e in events[:-1])
    points = [e.point for e in events[:-1]]
    assert [p.attractor.speed_rpm for p in points] == [1300.0, 1310.0, 1320.0]
    assert all(len(p.attractor.poincare) == 4 and p.direction == "up" for p in points)
    assert events[-1].WhichOneof("event") == "summary"
    assert events[-1].summary.points == 3
    with pytest.raises(grpc.RpcError) as e:
        list(stub.Bifurcation(pb2.BifurcationRequest(from_rpm=1000, to_rpm=1e5, step_rpm=1), timeout=30))
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert e.value.details().startswith("step_rpm:")


def test_long_simulate_reply_with_the_readme_channel_option(stubs, server):
    """A 20 s simulate reply (7.9 MB) is above grpcio's default 4 MiB receive limit; with the
    channel option the README gives, it arrives whole (the server does not cap replies)."""
    pb2, pb2_grpc = stubs
    req = pb2.SimulateRequest(model=pb2.Model(), speed_rpm=4055.0, duration_s=20.0)
    with grpc.insecure_channel(server) as ch:
        with pytest.raises(grpc.RpcError) as e:
            pb2_grpc.BearingDynamicsStub(ch).Simulate(req, timeout=60)
        assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    opts = [("grpc.max_receive_message_length", 64 << 20)]
    with grpc.insecure_channel(server, options=opts) as ch:
        r = pb2_grpc.BearingDynamicsStub(ch).Simulate(req, timeout=60)
    assert r.ByteSize() > 4 << 20
    n = len(r.x_m)
    assert len(r.y_m) == n and len(r.time_s) == n
    assert abs(n - 20.0 * r.sample_rate_hz) <= 1
    assert all(math.isfinite(v) for v in r.x_m[:: n // 100])
