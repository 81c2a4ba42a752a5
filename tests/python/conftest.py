"""Fixtures of the Python gRPC test: stubs generated from proto/ with grpc_tools.protoc (as the
lab's scripts will do), and a bearing-server started on a free loopback port.

Environment: BEARING_SERVER_BIN (default target/release/bearing-server)."""

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import grpc
import pytest

ROOT = Path(__file__).resolve().parents[2]
PROTO_DIR = ROOT / "proto"


def _generate_stubs() -> Path:
    from grpc_tools import protoc
    import grpc_tools

    out = Path(tempfile.mkdtemp(prefix="bearing-stubs-"))
    well_known = Path(grpc_tools.__file__).parent / "_proto"
    rc = protoc.main(
        [
            "grpc_tools.protoc",
            f"-I{PROTO_DIR}",
            f"-I{well_known}",
            f"--python_out={out}",
            f"--grpc_python_out={out}",
            str(PROTO_DIR / "bearing" / "v1" / "bearing.proto"),
        ]
    )
    if rc != 0:
        raise RuntimeError(f"grpc_tools.protoc failed with {rc}")
    return out


@pytest.fixture(scope="session")
def stubs():
    """(bearing_pb2, bearing_pb2_grpc), generated fresh from the repository's proto."""
    out = _generate_stubs()
    sys.path.insert(0, str(out))
    from bearing.v1 import bearing_pb2, bearing_pb2_grpc  # noqa: E402

    return bearing_pb2, bearing_pb2_grpc


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def server():
    """The address of a running bearing-server; stopped with SIGTERM at the end, and its exit
    code checked (graceful shutdown exits 0)."""
    binary = Path(os.environ.get("BEARING_SERVER_BIN", ROOT / "target/release/bearing-server"))
    if not binary.exists():
        pytest.fail(f"{binary} not found: run `cargo build --release` first")
    port = _free_port()
    addr = f"127.0.0.1:{port}"
    log = open(ROOT / "target" / "py-server.log", "w")
    proc = subprocess.Popen(
        [str(binary), "--listen", addr, "--log-format", "json"],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        channel = grpc.insecure_channel(addr)
        deadline = time.time() + 30
        while True:
            try:
                grpc.channel_ready_future(channel).result(timeout=1)
                break
            except grpc.FutureTimeoutError:
                if proc.poll() is not None or time.time() > deadline:
                    pytest.fail(f"bearing-server did not start (exit {proc.poll()}); see target/py-server.log")
        channel.close()
        yield addr
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = proc.wait()
        log.close()
        assert rc == 0, f"bearing-server exited with {rc} after SIGTERM"


@pytest.fixture
def channel(server):
    with grpc.insecure_channel(server) as ch:
        yield ch
