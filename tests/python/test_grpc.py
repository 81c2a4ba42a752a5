"""The lab's Python usage of bearing-server over gRPC: stubs from proto/ (grpcio-tools), Solve,
Frequencies, health. Run by tests/python/run.sh (from tests/run.sh)."""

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


# ---- Sweep (server-streaming) goes here once the Sweep rpc lands: ----
# def test_sweep_streams_points_then_summary(stubs, channel):
#     pb2, pb2_grpc = stubs
#     stub = pb2_grpc.BearingDynamicsStub(channel)
#     events = list(stub.Sweep(pb2.SweepRequest(from_rpm=2000, to_rpm=2600, step_rpm=100,
#                                               direction="up"), timeout=120))
#     assert all(e.HasField("point") for e in events[:-1])
#     assert events[-1].HasField("summary")
