"""``breather oscquery`` as a process, without sclang: a description written here, a mirror
played from a socket here, an HTTP and a WebSocket client; and its refusals."""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import socket
import subprocess
import time

import psutil
import pytest
from commands import BREATHER, breather
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from test_oscquery_e2e import free_tcp_and_udp_port
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect
from websockets.typing import Origin

from breather.clients.mirror import timed_messages
from breather.protocol import MIRROR_VALUES, mirror_address


def description(osc_port: int) -> dict:
    return {"name": "ada", "format": "values", "oscPort": osc_port, "rate": 60,
            "values": {v: {"min": 0, "max": 1, "unit": ""} for v in MIRROR_VALUES},
            "tables": {"values": [{"from": v, "to": v, "scale": 1, "offset": 0, "min": None, "max": None}
                                  for v in MIRROR_VALUES]}}


def frame(lung: float, tag: float) -> bytes:
    bundle = OscBundleBuilder(tag)  # type: ignore[arg-type]  # a float of Unix seconds, as python-osc takes it
    message = OscMessageBuilder(mirror_address("ada", "lung"))
    message.add_arg(lung, "f")
    bundle.add_content(message.build())
    return bundle.build().dgram


def get(port: int, target: str, headers: dict[str, str] | None = None) -> tuple[int, str]:
    return get_with_headers(port, target, headers)[::2]


def get_with_headers(port: int, target: str, headers: dict[str, str] | None = None) -> tuple[int, dict[str, str], str]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        connection.request("GET", target, headers=headers or {})
        answer = connection.getresponse()
        return answer.status, dict(answer.getheaders()), answer.read().decode()
    finally:
        connection.close()


@pytest.fixture
def character_socket():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # plays the character's sclang
    sock.bind(("127.0.0.1", 0))
    yield sock
    sock.close()


def start_oscquery(tmp_path, character_socket) -> tuple[subprocess.Popen[str], int]:
    """`breather oscquery` on a free port, for the character whose sclang `character_socket` plays."""
    path = tmp_path / "ada.json"
    path.write_text(json.dumps(description(character_socket.getsockname()[1])))
    port = free_tcp_and_udp_port()
    proc = subprocess.Popen([BREATHER, "oscquery", "--description", str(path), "--port", str(port), "--no-zeroconf"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, port


def test_it_serves_the_latest_values_and_streams_them(tmp_path, character_socket):
    proc, port = start_oscquery(tmp_path, character_socket)
    try:
        assert proc.stdout is not None
        assert f"at http://127.0.0.1:{port}/" in proc.stdout.readline()
        with connect(f"ws://127.0.0.1:{port}/", open_timeout=5) as ws:
            ws.send(json.dumps({"COMMAND": "LISTEN", "DATA": mirror_address("ada", "lung")}))
            time.sleep(0.2)  # the command is read before the frames come
            sent = [(0.1 * i, 1767225600 + i / 60) for i in range(1, 6)]
            for lung, tag in sent:
                character_socket.sendto(frame(lung, tag), ("127.0.0.1", port))
            received = [ws.recv(timeout=5) for _ in sent]
        assert all(isinstance(data, bytes) for data in received), "LISTEN sends binary OSC"
        streamed = [timed_messages(data)[0] for data in received if isinstance(data, bytes)]
        for (got_tag, message), (lung, sent_tag) in zip(streamed, sent, strict=True):
            assert got_tag == pytest.approx(sent_tag, abs=1e-6) and message.params[0] == pytest.approx(lung)
        status, body = get(port, mirror_address("ada", "lung") + "?VALUE")
        assert status == 200 and json.loads(body)["VALUE"] == [pytest.approx(0.5)]
        assert get(port, "/breather/ada/nothing")[0] == 404
    finally:
        proc.terminate()
        assert proc.wait(10) == 0


def test_it_refuses_a_bad_description_and_a_port_in_use(tmp_path, character_socket):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(description(character_socket.getsockname()[1]) | {"format": "midi"}))
    result = breather("oscquery", "--description", str(bad), "--port", "9999", "--no-zeroconf")
    assert result.returncode == 2 and "format 'midi'" in result.stderr
    result = breather("oscquery", "--description", str(tmp_path / "missing.json"), "--port", "9999")
    assert result.returncode == 2 and "cannot read the description" in result.stderr
    good = tmp_path / "good.json"
    good.write_text(json.dumps(description(character_socket.getsockname()[1])))
    result = breather("oscquery", "--description", str(good), "--port", "70000")
    assert result.returncode == 2 and "not a port number" in result.stderr
    taken = character_socket.getsockname()[1]  # its UDP port is in use
    result = breather("oscquery", "--description", str(good), "--port", str(taken), "--no-zeroconf")
    assert result.returncode == 2 and "cannot serve OSCQuery" in result.stderr and result.stdout == ""


def test_web_pages_get_nothing_neither_a_get_nor_a_listen(tmp_path, character_socket):
    """Any page open in the user's browser could otherwise read the tree and LISTEN to the character."""
    proc, port = start_oscquery(tmp_path, character_socket)
    try:
        assert proc.stdout is not None and f"at http://127.0.0.1:{port}/" in proc.stdout.readline()
        status, headers, _ = get_with_headers(port, "/")
        assert status == 200, "a client that is no web page (no Origin) reads the tree"
        assert not any(name.lower().startswith("access-control-") for name in headers), headers
        for origin in ("http://attacker.example", "null", f"http://localhost:{port + 1}"):
            assert get(port, "/", {"Origin": origin})[0] == 403, origin
            assert get(port, "/?HOST_INFO", {"Origin": origin})[0] == 403, origin
            with pytest.raises(InvalidStatus) as refused:
                connect(f"ws://127.0.0.1:{port}/", origin=Origin(origin), open_timeout=5).close()
            assert refused.value.response.status_code == 403, origin
        with connect(f"ws://127.0.0.1:{port}/", open_timeout=5):
            pass  # a script's WebSocket, with no Origin, is taken
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert "refused a request from the origin 'http://attacker.example'" in err


def test_it_stops_when_the_shell_that_started_it_is_killed(tmp_path, character_socket):
    """sclang starts it below a shell (BreatherOSCQuery.shellScript); a shell killed must not
    leave it serving on the port that the restart needs (issue 24, item 6)."""
    path = tmp_path / "ada.json"
    path.write_text(json.dumps(description(character_socket.getsockname()[1])))
    port = free_tcp_and_udp_port()
    shell = subprocess.Popen(["/bin/sh", "-c", '"$0" "$@" & wait', BREATHER, "oscquery", "--description", str(path),
                              "--port", str(port), "--no-zeroconf", "--parent-pid", str(os.getpid())],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    server = psutil.Process(shell.pid)
    try:
        assert shell.stdout is not None
        assert "OSCQuery of" in shell.stdout.readline()
        server = server.children()[0]
        shell.kill()
        shell.wait()
        gone, _ = psutil.wait_procs([server], timeout=5)
        assert gone, "it stopped, although the process named by --parent-pid runs on"
    finally:
        with contextlib.suppress(psutil.NoSuchProcess):
            server.kill()
        shell.kill()
        shell.wait()
