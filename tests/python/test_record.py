"""`breather record` as a real process: what a mirror sends, one JSON object a line."""

from __future__ import annotations

import json
import signal
import socket
import time

import pytest
from commands import breather
from viewing import Tool, bundle, frame, group, message, state, wait_until

from breather.protocol import MIRROR_FRAME, State, mirror_address


def lines_of(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_every_frame_and_event_with_its_tag_and_arrival(tmp_path):
    out = tmp_path / "take.jsonl"
    rec = Tool("record", "--osc-port", "0", "--out", str(out))
    try:
        assert rec.first_line.startswith("breather: recording 127.0.0.1:")
        tag = time.time() + 0.25
        rec.send(frame("ada", 1, 0.1),  # plain: no tag
                 bundle(tag, frame("ada", 2, 0.2, State.INSPIRATION)),
                 bundle(tag, state("ada", "inspiration", 2.0), group("ada", "Hello there.", 2.4, 1.2)),
                 message(mirror_address("ada", "status"), "ready", 0.0),
                 b"not osc at all", message("/breather/ada/frame", "junk"), message("/somewhere/else", 1))
        assert wait_until(lambda: out.exists() and len(out.read_text().splitlines()) >= 6)
        code, stdout, stderr = rec.stop(signal.SIGINT)
    finally:
        rec.stop()
    assert code == 0, stderr
    records = lines_of(out)
    assert records[0]["kind"] == "header" and records[0]["format"] == "breather-take"
    assert [(r["kind"], r["name"]) for r in records[1:]] == [
        ("frame", "ada"), ("frame", "ada"), ("state", "ada"), ("group", "ada"), ("status", "ada")]
    plain, tagged, changed, spoken, status = records[1:]
    assert plain["tag"] is None and plain["arrived"] == pytest.approx(time.time(), abs=30)
    assert tagged["tag"] == pytest.approx(tag, abs=1e-6) and tagged["arrived"] < tagged["tag"]
    assert tagged["counter"] == 2 and tagged["lung"] == pytest.approx(0.2) and tagged["state"] == "inspiration"
    assert changed["state"] == "inspiration" and changed["tag"] == pytest.approx(tag, abs=1e-6)
    assert spoken["spoken"] == "Hello there." and spoken["duration"] == pytest.approx(1.2)
    assert status["status"] == "ready"
    assert "2 frames, 3 events" in stdout and "3 datagrams or messages ignored" in stdout
    assert "not OSC" in stderr and "no such address" in stderr
    assert f"takes {len(MIRROR_FRAME)} arguments, not 1" in stderr


def test_sigterm_ends_it_cleanly_with_every_line_written(tmp_path):
    out = tmp_path / "take.jsonl"
    rec = Tool("record", "--osc-port", "0", "--out", str(out))
    try:
        for n in range(1, 301):
            rec.send(frame("ada", n, n / 1000))
            if n % 30 == 0:
                time.sleep(0.01)  # bursts of 30 (a mirror sends 60 a second)
        time.sleep(0.3)
        code, stdout, _ = rec.stop(signal.SIGTERM)
    finally:
        rec.stop()
    assert code == 0
    counters = [r["counter"] for r in lines_of(out)[1:]]
    assert counters == list(range(1, 301)), "every frame, in order, flushed at the end"
    assert "300 frames" in stdout


def test_it_asks_a_new_character_for_its_schema(tmp_path):
    """Its first frame from sclang's port (here: ours) gets a handshake request there."""
    out = tmp_path / "take.jsonl"
    rec = Tool("record", "--osc-port", "0", "--out", str(out))
    try:
        rec.sock.settimeout(3)
        rec.send(frame("ada", 1, 0.1), frame("ada", 2, 0.1))
        data, _ = rec.sock.recvfrom(1024)
        assert data == message(mirror_address("ada", "handshake"), rec.osc_port)
        rec.send(message(mirror_address("ada", "handshake/reply"), "ada", 60, 4, 7,
                         "lung", "thorax", "abdomen", "neck", "nostril", "mouth", "state"))
        assert wait_until(lambda: '"character"' in out.read_text())
        rec.sock.settimeout(0.3)
        with pytest.raises(TimeoutError):
            rec.sock.recvfrom(1024)  # asked once only
    finally:
        rec.stop()
    character = [r for r in lines_of(out) if r["kind"] == "character"]
    assert character[0]["rate"] == 60 and character[0]["values"][-1] == "state"


def test_seconds_ends_it_by_itself(tmp_path):
    out = tmp_path / "take.jsonl"
    started = time.monotonic()
    result = breather("record", "--osc-port", "0", "--out", str(out), "--seconds", "0.5", timeout=20)
    assert result.returncode == 0, result.stderr
    assert 0.5 <= time.monotonic() - started < 10
    assert lines_of(out)[0]["kind"] == "header" and "0 frames, 0 events" in result.stdout


def test_out_dash_writes_to_stdout(tmp_path):
    result = breather("record", "--osc-port", "0", "--out", "-", "--seconds", "0.2", timeout=20)
    assert result.returncode == 0
    assert json.loads(result.stdout.splitlines()[0])["kind"] == "header"
    assert "breather: recording" in result.stderr


@pytest.mark.parametrize("args, message", [
    (["--osc-port", "70000", "--out", "x.jsonl"], "port number"),
    (["--osc-port", "0", "--out", "x.jsonl", "--seconds", "-1"], "positive number"),
    (["--osc-port", "0"], "--out"),
    (["--osc-port", "0", "--out", "/no/such/dir/take.jsonl"], "cannot write"),
    (["--osc-host", "no.such.host.invalid", "--osc-port", "0", "--out", "x.jsonl"], "cannot listen"),
])
def test_bad_input_gets_status_2_and_a_message(tmp_path, args, message):
    result = breather("record", *args, timeout=30)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert result.stderr.startswith("breather: ") and message in result.stderr, result.stderr


def test_a_port_in_use_gets_status_2(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        result = breather("record", "--osc-port", str(port), "--out", str(tmp_path / "t.jsonl"), timeout=30)
        assert result.returncode == 2 and "cannot listen on 127.0.0.1:" in result.stderr
        view = breather("view", "--osc-port", str(port), "--http-port", "0", timeout=30)
        assert view.returncode == 2 and "cannot listen" in view.stderr
