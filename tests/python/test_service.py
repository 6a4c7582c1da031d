"""End to end: ``breather serve`` as a real process, real OSC over loopback, real TTS."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest
import soundfile

from breather import __version__
from breather.groups import breath_groups
from oscclient import OscClient, group_fields, message

PROSE = (Path(__file__).parent / "data" / "prose.txt").read_text()
UNICODE_LINE = "Le café était naïve_ et très calme 😀. Übermäßig schön, sagte Zoë. "


def big_text(size: int = 100_000) -> str:
    parts, n = [], 0
    while sum(map(len, parts)) < size:
        parts.append(f"Part {n}. {UNICODE_LINE}{PROSE}")
        n += 1
    return "".join(parts)


@pytest.fixture
def service(sidecar_factory):
    car = sidecar_factory()
    client = OscClient(car.port)
    yield car, client
    client.close()


def test_ping_answers_with_the_version(service):
    _, client = service
    reply = client.request("/breather/ping")
    assert reply.address == "/breather/pong"
    assert reply.params[1] == __version__ and isinstance(reply.params[2], int)


def test_a_100_kb_text_in_pieces_gives_measured_groups(service):
    car, client = service
    text = big_text()
    data = text.encode("utf-8")
    assert len(data) > 100_000
    ok = client.send_text("big", data)
    assert ok.address == "/breather/text/ok", ok.params
    assert ok.params[2] == len(data)

    expected = breath_groups(text, 14, 28)
    offset, seen = 0, []
    for g in expected[:40]:
        reply = group_fields(client.group("big", offset))
        assert reply["status"] == "ok", reply
        start_char, end_char = len(data[:reply["start"]].decode()), len(data[:reply["end"]].decode())
        assert (start_char, end_char) == (g.start, g.end), "the service's groups are the parser's"
        assert reply["spoken"] == g.spoken and reply["syllables"] == g.syllables
        path = Path(reply["path"])
        assert path.resolve().parent == (car.cache).resolve(), "every path lies inside the cache"
        info = soundfile.info(str(path))
        assert abs(info.duration - reply["duration"]) < 1e-4
        assert 0 <= reply["speechStart"] < reply["speechEnd"] <= reply["duration"], reply
        seen.append(reply)
        offset = reply["end"]
    # A group from the middle of the text, at a boundary the parser found.
    middle = expected[len(expected) // 2]
    reply = group_fields(client.group("big", len(text[:middle.start].encode())))
    assert reply["spoken"] == middle.spoken
    # A longer group measures longer.
    shortest = min(seen, key=lambda r: r["syllables"])
    longest = max(seen, key=lambda r: r["syllables"])
    assert longest["syllables"] > shortest["syllables"]
    assert longest["speechEnd"] - longest["speechStart"] > shortest["speechEnd"] - shortest["speechStart"]


def test_the_last_group_ends_the_text(service):
    _, client = service
    data = "One short line. And another one to end it".encode()
    client.send_text("short", data)
    first = group_fields(client.group("short", 0, 4, 8))
    last = group_fields(client.group("short", first["end"], 100, 200))
    assert last["end"] == len(data) and last["break"] == "end"


def test_same_request_after_a_restart_gives_the_same_answer(sidecar_factory, tmp_path):
    data = UNICODE_LINE.encode() * 3
    car = sidecar_factory(cache=tmp_path / "c")
    client = OscClient(car.port)
    client.send_text("t", data)
    before = [group_fields(client.group("t", 0, 8, 16))]
    before.append(group_fields(client.group("t", before[0]["end"], 8, 16)))
    assert car.stop() == 0
    client.close()

    car = sidecar_factory(cache=tmp_path / "c")
    client = OscClient(car.port)
    gone = client.group("t", 0, 8, 16)
    assert gone.address == "/breather/error" and gone.params[1] == "unknown-text"
    client.send_text("t", data)
    after = [group_fields(client.group("t", 0, 8, 16))]
    after.append(group_fields(client.group("t", after[0]["end"], 8, 16)))
    strip = lambda r: {k: v for k, v in r.items() if k != "id"}  # noqa: E731
    assert [strip(r) for r in after] == [strip(r) for r in before]
    client.close()


def test_text_transfer_errors(service):
    _, client = service
    data = b"Some words to send in pieces."
    client.send("/breather/text/piece", 0, 0, "lossy", 0, data[:10])
    client.send("/breather/text/piece", 0, 0, "lossy", 20, data[20:])  # bytes 10..20 lost
    reply = client.request("/breather/text/end", "lossy", len(data), "00000000")
    assert reply.params[1] == "incomplete-text"
    client.send("/breather/text/piece", 0, 0, "bad", 0, data)
    reply = client.request("/breather/text/end", "bad", len(data), "00000000")
    assert reply.params[1] == "checksum"
    from breather.texts import checksum
    client.send("/breather/text/piece", 0, 0, "latin1", 0, b"caf\xe9")
    reply = client.request("/breather/text/end", "latin1", 4, checksum(b"caf\xe9"))
    assert reply.params[1] == "bad-text"
    reply = client.group("never-sent", 0)
    assert reply.params[1] == "unknown-text"
    client.send_text("fine", data)
    assert client.group("fine", 3).params[1] == "bad-offset"
    assert client.group("fine", 10_000).params[1] == "bad-offset"
    reply = client.request("/breather/text/forget", "fine")
    assert reply.address == "/breather/text/forgotten" and reply.params[2] == 1
    assert client.group("fine", 0).params[1] == "unknown-text"
    assert client.ping()


def test_offsets_inside_a_character_are_refused(service):
    _, client = service
    data = "é é é é".encode()
    client.send_text("accents", data)
    assert client.group("accents", 1).params[1] == "bad-offset"
    assert group_fields(client.group("accents", 0))["end"] == len(data)


BAD_REQUESTS = [
    ("/breather/nothing", (1, 0)),
    ("/breather/ping", ()),
    ("/breather/ping", ("one", 0)),
    ("/breather/ping", (1,)),
    ("/breather/ping", (1, 0, "extra")),
    ("/breather/ping", (1, 70000)),
    ("/breather/group", (1, 0)),
    ("/breather/group", (1, 0, "t", "zero", 14.0, 28.0, "", "", 175.0, 1.0, "")),
    ("/breather/group", (1, 0, "t", 0, -14.0, 28.0, "", "", 175.0, 1.0, "")),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "x", "", 175.0, 1.0, "")),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "xx_YY", 175.0, 1.0, "")),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 5000.0, 1.0, "")),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "; rm -rf /")),
    ("/breather/group", (1, 0, "t", 0, 1e9, 28.0, "", "", 175.0, 1.0, "")),
    ("/breather/group", (1, 0, "", 0, 14.0, 28.0, "", "", 175.0, 1.0, "")),
    ("/breather/text/piece", (1, 0, "t", 0, "not a blob")),
    ("/breather/text/piece", (1, 0, "t", -5, b"x")),
    ("/breather/text/piece", (1, 0, "../../etc/passwd", 0, b"x")),
    ("/breather/text/end", (1, 0, "t", "ten", "0")),
    ("/breather/text/forget", (1, 0, "x" * 60_000)),
]


@pytest.mark.parametrize("address, args", BAD_REQUESTS)
def test_bad_requests_get_an_error_and_the_service_stays_up(service, address, args):
    _, client = service
    client.send(address, *args)
    reply = client.receive(5)
    assert reply is not None and reply.address == "/breather/error", (address, args)
    assert isinstance(reply.params[1], str) and reply.params[2]
    assert client.ping()


def test_random_bytes_and_broken_packets_are_dropped(service):
    _, client = service
    rng = random.Random(7)
    for _ in range(300):
        client.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400))))
    good = message("/breather/ping", 1, 0)
    for cut in range(1, len(good)):
        client.send_raw(good[:cut])  # truncated OSC
    client.send_raw(b"/breather/ping\x00\x00,ii\x00\x00\x00")  # type tags without values
    client.send_raw(b"#bundle\x00" + b"\xff" * 20)
    client.send_raw(b"/" * 70000 if False else b"/" + b"a" * 65000)
    while client.receive(0.3) is not None:  # whatever the broken packets got, drain it
        pass
    assert client.ping(timeout=1, tries=5)


def test_a_bundle_from_the_far_future_does_not_stall_the_service(service):
    _, client = service
    from pythonosc.osc_bundle_builder import OscBundleBuilder
    from pythonosc.osc_message_builder import OscMessageBuilder
    bundle = OscBundleBuilder(time.time() + 3600)
    m = OscMessageBuilder("/breather/ping")
    m.add_arg(99, "i")
    m.add_arg(0, "i")
    bundle.add_content(m.build())
    client.send_raw(bundle.build().dgram)
    reply = client.wait_for(99, 5)
    assert reply is not None and reply.address == "/breather/pong"


def test_liblo_oscsend_requests(service):
    """Datagrams from an independent OSC implementation: liblo's oscsend."""
    car, client = service

    def oscsend(address: str, types: str = "", *values: str) -> None:
        subprocess.run(["oscsend", "127.0.0.1", str(car.port), address, types, *values],
                       check=True, timeout=10, capture_output=True)

    # oscsend sends from a port of its own and never listens: name ours as the reply port.
    oscsend("/breather/ping", "ii", "7", str(client.port))
    reply = client.wait_for(7, 5)
    assert reply is not None and reply.address == "/breather/pong"
    bad = [("/breather/ping", "s", "seven"), ("/breather/ping", "fT", "1.5"), ("/breather/group", "ii", "8", str(client.port)),
           ("/breather/group", "iisifffssfs", "9", str(client.port), "t", "0", "1", "2", "3", "", "", "4", ""),
           ("/breather/text/piece", "iisis", "10", str(client.port), "x", "0", "not a blob"),
           ("/breather/nothing", "ii", "11", str(client.port))]
    for address, types, *values in bad:
        oscsend(address, types, *values)
    for request_id in (8, 9, 10, 11):
        reply = client.wait_for(request_id, 5)
        assert reply is not None and reply.address == "/breather/error", request_id
    assert client.ping()


def test_a_reply_port_that_never_reads(service):
    car, client = service
    mute = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mute.bind(("127.0.0.1", 0))
    mute.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    closed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    closed.bind(("127.0.0.1", 0))
    closed_port = closed.getsockname()[1]
    closed.close()
    for i in range(500):
        client.send("/breather/ping", i + 1000, mute.getsockname()[1])
        client.send("/breather/ping", i + 5000, closed_port)
    # A burst this size overflows the service's receive buffer, so the first ping after it
    # may be dropped, as UDP does: the service must answer a later one.
    assert client.ping(timeout=1, tries=5)
    mute.close()


def test_several_clients_at_once_get_only_their_own_replies(service):
    car, _ = service
    clients = [OscClient(car.port) for _ in range(4)]
    results: dict[int, list] = {}
    texts = {i: f"Client {i} says: " + " ".join(f"word{i}x{j}." for j in range(40)) for i in range(4)}

    def run(i: int) -> None:
        c = clients[i]
        c.send_text(f"text{i}", texts[i].encode())
        got, offset = [], 0
        while offset < len(texts[i]):
            reply = group_fields(c.group(f"text{i}", offset, 6, 12))
            got.append(reply)
            offset = reply["end"]
        results[i] = got

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    for i in range(4):
        assert "".join(r["spoken"] + " " for r in results[i]).split() == texts[i].split()
        assert all(r["textId"] == f"text{i}" for r in results[i])
        assert clients[i].receive(0.2) is None, "no stray reply arrived"
        clients[i].close()


def test_a_hanging_engine_costs_one_bounded_wait(sidecar_factory):
    car = sidecar_factory("--tts-engine", "fake_engines:ScriptedEngine", "--tts-timeout", "1")
    client = OscClient(car.port)
    client.send_text("t", b"Please HANG now. Then speak normally.")
    started = time.monotonic()
    request_id = 4242
    client.send("/breather/group", request_id, 0, "t", 0, 3.0, 0.0, "", "", 175.0, 1.0, "")
    assert client.ping(), "a ping is answered while a render hangs"
    reply = group_fields(client.wait_for(request_id, 10))
    elapsed = time.monotonic() - started
    assert reply["status"] == "estimated" and "did not answer" in reply["message"]
    assert reply["path"] == "" and reply["duration"] > 0
    assert elapsed < 4
    # The hung worker was replaced: the next group renders.
    after = group_fields(client.group("t", reply["end"], 10, 0))
    assert after["status"] == "ok", after
    client.close()


def test_an_engine_that_cannot_start_gives_estimates(sidecar_factory):
    car = sidecar_factory("--tts-engine", "fake_engines:BrokenEngine", "--tts-workers", "1")
    client = OscClient(car.port)
    client.send_text("t", b"Ten syllables are here in this short sentence now.")
    reply = group_fields(client.group("t", 0, 100, 0))
    assert reply["status"] == "estimated" and "libespeak-ng" in reply["message"]
    assert 1.0 < reply["duration"] < 5.0
    assert client.ping()
    client.close()


def test_an_unknown_voice_gives_an_estimate_and_the_engine_stays(service):
    _, client = service
    client.send_text("t", b"Hello there.")
    reply = group_fields(client.group("t", 0, voice="no/such-voice"))
    assert reply["status"] == "estimated" and "unknown voice" in reply["message"]
    assert group_fields(client.group("t", 0))["status"] == "ok"


def test_stops_cleanly_on_sigint_and_sigterm(sidecar_factory):
    for sig in (signal.SIGINT, signal.SIGTERM):
        car = sidecar_factory()
        car.proc.send_signal(sig)
        assert car.proc.wait(timeout=10) == 0


def test_exits_when_its_parent_goes_away(sidecar_factory):
    parent = subprocess.Popen(["sleep", "60"])
    car = sidecar_factory("--parent-pid", str(parent.pid))
    assert OscClient(car.port).ping()
    parent.kill()
    parent.wait()
    assert car.proc.wait(timeout=10) == 0


def test_serve_refuses_a_busy_port(sidecar_factory):
    car = sidecar_factory()
    result = subprocess.run([car.args[0], "serve", "--port", str(car.port)], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2 and "cannot listen" in result.stderr and result.stdout == ""
