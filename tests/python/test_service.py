"""End to end: ``breather serve`` as a real process, real OSC over loopback, real TTS."""

from __future__ import annotations

import os
import random
import signal
import socket
import stat
import subprocess
import threading
import time
from pathlib import Path

import pytest
import soundfile
from commands import BREATHER
from conftest import Sidecar
from oscclient import OscClient, expect, group_reply, message
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message import OscMessage

from breather import __version__
from breather.protocol import (
    MAX_TEXT_BYTES,
    ErrorReply,
    GroupReply,
    GroupRequest,
    Ping,
    Pong,
    TextForgotten,
    TextLoad,
    TextOk,
)
from breather.sidecar.groups import breath_groups
from breather.sidecar.service import MAX_PENDING_GROUPS

PROSE = (Path(__file__).parent / "data" / "prose.txt").read_text()
UNICODE_LINE = "Le café était naïve_ et très calme 😀. Übermäßig schön, sagte Zoë. "


def big_text(size: int = 100_000) -> str:
    parts: list[str] = []
    n = 0
    while sum(map(len, parts)) < size:
        parts.append(f"Part {n}. {UNICODE_LINE}{PROSE}")
        n += 1
    return "".join(parts)


def error_code(reply: OscMessage | None) -> str:
    return expect(ErrorReply, reply).code


@pytest.fixture
def service(sidecar_factory):
    car = sidecar_factory()
    client = OscClient(car.port)
    yield car, client
    client.close()


@pytest.mark.tts
def test_ping_answers_with_the_version_and_the_inbox(service):
    car, client = service
    pong = expect(Pong, client.request(Ping))
    assert pong.version == __version__ and pong.pid == car.proc.pid
    assert pong.max_text_bytes == MAX_TEXT_BYTES
    inbox = Path(pong.inbox)
    assert inbox.is_absolute() and inbox == (car.cache / "inbox").resolve()
    assert stat.S_IMODE(inbox.stat().st_mode) == 0o700


@pytest.mark.tts
def test_a_100_kb_text_gives_measured_groups(service):
    car, client = service
    text = big_text()
    data = text.encode("utf-8")
    assert len(data) > 100_000
    ok = expect(TextOk, client.load_text("big", data))
    assert (ok.text_id, ok.length) == ("big", len(data))
    assert list(client.inbox().iterdir()) == [], "the file was taken out of the inbox"

    expected = breath_groups(text, 14, 28)
    offset, seen = 0, []
    for g in expected[:40]:
        reply = group_reply(client.group("big", offset))
        assert reply.status == "ok", reply
        start_char, end_char = len(data[:reply.start].decode()), len(data[:reply.end].decode())
        assert (start_char, end_char) == (g.start, g.end), "the service's groups are the parser's"
        assert reply.spoken == g.spoken and reply.syllables == g.syllables and reply.break_ == g.brk
        path = Path(reply.path)
        assert path.resolve().parent == (car.cache).resolve(), "every path lies inside the cache"
        info = soundfile.info(str(path))
        assert abs(info.duration - reply.duration) < 1e-4
        assert 0 <= reply.speech_start < reply.speech_end <= reply.duration, reply
        seen.append(reply)
        offset = reply.end
    # A group from the middle of the text, at a boundary the parser found.
    middle = expected[len(expected) // 2]
    reply = group_reply(client.group("big", len(text[:middle.start].encode())))
    assert reply.spoken == middle.spoken
    # A longer group measures longer.
    shortest = min(seen, key=lambda r: r.syllables)
    longest = max(seen, key=lambda r: r.syllables)
    assert longest.syllables > shortest.syllables
    assert longest.speech_end - longest.speech_start > shortest.speech_end - shortest.speech_start


@pytest.mark.tts
def test_the_last_group_ends_the_text(service):
    _, client = service
    data = b"One short line. And another one to end it"
    client.load_text("short", data)
    first = group_reply(client.group("short", 0, 4, 8))
    last = group_reply(client.group("short", first.end, 100, 200))
    assert last.end == len(data) and last.break_ == "end"


@pytest.mark.tts
def test_same_request_after_a_restart_gives_the_same_answer(sidecar_factory, tmp_path):
    data = UNICODE_LINE.encode() * 3
    car = sidecar_factory(cache=tmp_path / "c")
    client = OscClient(car.port)
    client.load_text("t", data)
    before = [group_reply(client.group("t", 0, 8, 16))]
    before.append(group_reply(client.group("t", before[0].end, 8, 16)))
    assert car.stop() == 0
    client.close()

    car = sidecar_factory(cache=tmp_path / "c")
    client = OscClient(car.port)
    assert error_code(client.group("t", 0, 8, 16)) == "unknown-text"
    client.load_text("t", data)
    after = [group_reply(client.group("t", 0, 8, 16))]
    after.append(group_reply(client.group("t", after[0].end, 8, 16)))
    assert [r.args()[1:] for r in after] == [r.args()[1:] for r in before]
    client.close()


@pytest.mark.tts
def test_sending_an_id_again_replaces_its_text_and_a_refused_one_changes_nothing(service):
    _, client = service
    client.load_text("t", b"First words.")
    assert expect(TextOk, client.load_text("t", b"Second words here.")).length == 18
    assert group_reply(client.group("t", 0, 100, 0)).spoken == "Second words here."
    assert error_code(client.load_text("t", b"caf\xe9")) == "bad-text"
    assert group_reply(client.group("t", 0, 100, 0)).spoken == "Second words here."


@pytest.mark.tts
def test_text_load_errors(service):
    _, client = service
    inbox = client.inbox()

    def load(name: str, length: int, text_id: str = "t"):
        return client.request(TextLoad, text_id, name, length)

    assert error_code(load("never-written.txt", 3)) == "bad-text"
    name = client.put_file(b"Some words.")
    reply = load(name, 99)
    assert error_code(reply) == "bad-text" and "11 bytes, not the 99" in expect(ErrorReply, reply).message
    assert not (inbox / name).exists(), "a refused file is deleted all the same"
    name = client.put_file("naïve".encode()[:3])  # cut inside a character
    assert error_code(load(name, 3)) == "bad-text"
    assert not (inbox / name).exists()
    name = client.put_file(b"a NUL \0 inside")
    assert error_code(load(name, 14)) == "bad-text"
    # Over the limit: a sparse file, refused by its size before anything is read.
    with open(inbox / "huge.txt", "wb") as handle:
        handle.truncate(MAX_TEXT_BYTES + 1)
    reply = load("huge.txt", MAX_TEXT_BYTES + 1)
    assert error_code(reply) == "too-large"
    assert f"{MAX_TEXT_BYTES + 1} bytes" in expect(ErrorReply, reply).message
    assert str(MAX_TEXT_BYTES) in expect(ErrorReply, reply).message
    assert not (inbox / "huge.txt").exists()
    # Not a regular file: a symbolic link (not followed), a FIFO (no hang), a folder.
    secret = inbox.parent / "secret.txt"
    secret.write_text("not for you")
    (inbox / "link.txt").symlink_to(secret)
    assert error_code(load("link.txt", 11)) == "bad-text"
    assert not (inbox / "link.txt").is_symlink() and secret.read_text() == "not for you"
    os.mkfifo(inbox / "fifo")
    assert error_code(load("fifo", 1)) == "bad-text"
    (inbox / "folder").mkdir()
    assert error_code(load("folder", 1)) == "bad-text"
    # Names that are not bare file names in the inbox: refused, and nothing is touched.
    (inbox / ".hidden").write_bytes(b"x")
    for bad in ["../secret.txt", "sub/x", ".hidden", "", ".."]:
        assert error_code(load(bad, 1)) == "bad-request", bad
    assert (inbox / ".hidden").exists() and secret.exists()
    # A bad text id with a good file: refused, the file deleted.
    name = client.put_file(b"x")
    assert error_code(load(name, 1, text_id="no spaces")) == "bad-request"
    assert not (inbox / name).exists()
    assert error_code(load(client.put_file(b"x"), -1)) == "bad-request"
    assert client.ping()


@pytest.mark.tts
def test_groups_of_texts_not_held_and_offsets_outside(service):
    _, client = service
    assert error_code(client.group("never-sent", 0)) == "unknown-text"
    data = b"Some words to say. And more."
    client.load_text("fine", data)
    assert error_code(client.group("fine", 3)) == "bad-offset"
    assert error_code(client.group("fine", 10_000)) == "bad-offset"
    assert error_code(client.group("fine", len(data))) == "bad-offset"
    forgotten = expect(TextForgotten, client.forget("fine"))
    assert (forgotten.text_id, forgotten.held) == ("fine", 1)
    assert expect(TextForgotten, client.forget("fine")).held == 0
    assert error_code(client.group("fine", 0)) == "unknown-text"
    assert client.ping()


@pytest.mark.tts
def test_offsets_are_bytes_and_errors_quote_bytes(service):
    _, client = service
    data = "é é é é".encode()
    client.load_text("accents", data)
    reply = client.group("accents", 1)
    assert error_code(reply) == "bad-offset" and "byte offset 1 " in expect(ErrorReply, reply).message
    assert group_reply(client.group("accents", 0)).end == len(data)
    # "wörld." starts at character 3, byte 4; byte 9 ("d", character 7) is inside it.
    client.load_text("world", "Hé wörld. Again.".encode())
    reply = expect(ErrorReply, client.group("world", 9))
    assert reply.code == "bad-offset" and "byte offset 9 " in reply.message and "7" not in reply.message
    assert group_reply(client.group("world", 4, 1, 0)).start == 4


BAD_REQUESTS = [
    ("/breather/nothing", (1, 0), "unknown-address"),
    ("/breather/text/piece", (1, 0, "t", 0, b"x"), "unknown-address"),  # the old transfer is gone
    ("/breather/ping", (), "bad-request"),
    ("/breather/ping", ("one", 0), "bad-request"),
    ("/breather/ping", (1,), "bad-request"),
    ("/breather/ping", (1, 0, "extra"), "bad-request"),
    ("/breather/ping", (1, 70000), "bad-request"),
    ("/breather/ping", (1, -1), "bad-request"),
    ("/breather/group", (1, 0), "bad-request"),
    ("/breather/group", (1, 0, "t", "zero", 14.0, 28.0, "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, -14.0, 28.0, "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, float("nan"), 28.0, "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, float("inf"), "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "x", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "xx_YY", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 5000.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "; rm -rf /", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 1e9, 28.0, "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "poetry", 1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, ""), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", ""), "bad-request"),  # no seed
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "", -1), "bad-request"),
    ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "", 1.5), "bad-request"),
    ("/breather/text/load", (1, 0, "t", "f.txt"), "bad-request"),
    ("/breather/text/load", (1, 0, "t", "f.txt", "five"), "bad-request"),
    ("/breather/text/load", (1, 0, "t", "f.txt", 1.5), "bad-request"),
    ("/breather/text/load", (1, 0, "t", "../../etc/passwd", 5), "bad-request"),
    ("/breather/text/load", (1, 0, "t", b"blob", 5), "bad-request"),
    ("/breather/text/forget", (1, 0, "x" * 60_000), "bad-request"),
    ("/breather/text/forget", (1, 0, "../../etc"), "bad-request"),
]


@pytest.mark.tts
@pytest.mark.parametrize("address, args, code", BAD_REQUESTS)
def test_bad_requests_get_an_error_and_the_service_stays_up(service, address, args, code):
    _, client = service
    client.send(address, *args)
    reply = client.receive(5)
    assert error_code(reply) == code, (address, args)
    error = expect(ErrorReply, reply)
    assert error.message and error.id == (args[0] if args and isinstance(args[0], int) else -1)
    assert client.ping()


@pytest.mark.tts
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
    client.send_raw(b"/" + b"a" * 65000)
    while client.receive(0.3) is not None:  # whatever the broken packets got, drain it
        pass
    assert client.ping(timeout=1, tries=5)


@pytest.mark.tts
def test_a_bundle_from_the_far_future_does_not_stall_the_service(service):
    _, client = service
    bundle = OscBundleBuilder(int(time.time()) + 3600)
    bundle.add_content(Ping(99, 0).to_message())
    client.send_raw(bundle.build().dgram)
    reply = client.wait_for(99, 5)
    assert reply is not None and reply.address == Pong.ADDRESS


@pytest.mark.tts
def test_liblo_oscsend_requests(service):
    """Datagrams from an independent OSC implementation: liblo's oscsend."""
    car, client = service

    def oscsend(address: str, types: str = "", *values: str) -> None:
        subprocess.run(["oscsend", "127.0.0.1", str(car.port), address, types, *values],
                       check=True, timeout=10, capture_output=True)

    # oscsend sends from a port of its own and never listens: name ours as the reply port.
    oscsend("/breather/ping", "ii", "7", str(client.port))
    reply = client.wait_for(7, 5)
    assert reply is not None and reply.address == Pong.ADDRESS
    name = client.put_file(b"Said by liblo.")
    oscsend("/breather/text/load", "iissi", "8", str(client.port), "lib", name, "14")
    assert expect(TextOk, client.wait_for(8, 5)).length == 14
    bad = [("/breather/ping", "s", "seven"), ("/breather/ping", "fT", "1.5"),
           ("/breather/group", "ii", "9", str(client.port)),
           ("/breather/group", "iisifffssfssi", "10", str(client.port), "t", "0", "1", "2", "3", "", "", "4", "", "",
            "1"),
           ("/breather/text/load", "iisis", "11", str(client.port), "x", "0", "five"),
           ("/breather/nothing", "ii", "12", str(client.port))]
    for address, types, *values in bad:
        oscsend(address, types, *values)
    for request_id in (9, 10, 11, 12):
        reply = client.wait_for(request_id, 5)
        assert reply is not None and reply.address == ErrorReply.ADDRESS, request_id
    assert client.ping()


@pytest.mark.tts
def test_a_reply_port_that_never_reads(service):
    _, client = service
    mute = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mute.bind(("127.0.0.1", 0))
    mute.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    closed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    closed.bind(("127.0.0.1", 0))
    closed_port = closed.getsockname()[1]
    closed.close()
    for i in range(500):
        client.send_message(Ping(i + 1000, mute.getsockname()[1]))
        client.send_message(Ping(i + 5000, closed_port))
    # A burst this size may overflow the service's receive buffer, so the first ping after it
    # may be dropped, as UDP does: the service must answer a later one.
    assert client.ping(timeout=1, tries=5)
    mute.close()


@pytest.mark.tts
def test_several_clients_at_once_get_only_their_own_replies(service):
    car, _ = service
    clients = [OscClient(car.port) for _ in range(4)]
    results: dict[int, list] = {}
    texts = {i: f"Client {i} says: " + " ".join(f"word{i}x{j}." for j in range(40)) for i in range(4)}

    def run(i: int) -> None:
        c = clients[i]
        c.load_text(f"text{i}", texts[i].encode())
        got, offset = [], 0
        while offset < len(texts[i]):
            reply = group_reply(c.group(f"text{i}", offset, 6, 12))
            got.append(reply)
            offset = reply.end
        results[i] = got

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    for i in range(4):
        assert "".join(r.spoken + " " for r in results[i]).split() == texts[i].split()
        assert all(r.text_id == f"text{i}" for r in results[i])
        assert clients[i].receive(0.2) is None, "no stray reply arrived"
        clients[i].close()


FLOOD = 5000
FIRST_ID = 1_000_000  # the flood's request ids, apart from the client's own


@pytest.mark.slow
def test_a_flood_of_groups_gets_busy_at_once_and_pings_are_still_answered(sidecar_factory):
    # Every render takes 1.2 s and one engine renders, so the pending groups fill up at once.
    car = sidecar_factory("--tts-engine", "fake_engines:SlowEngine", "--tts-workers", "1")
    client = OscClient(car.port)
    client.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
    words = [f"Word{n}. " for n in range(FLOOD + 1)]  # with a budget of 1 syllable, each a group
    offsets = [0]
    for word in words[:-1]:
        offsets.append(offsets[-1] + len(word))
    assert expect(TextOk, client.load_text("flood", "".join(words).encode()))
    group_reply(client.group("flood", 0, 1.0, 0.0))  # the text's index is built: the flood is what is timed

    arrived: dict[int, tuple[float, OscMessage]] = {}
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set():
            reply = client.receive(0.2)
            if reply is not None:
                arrived[reply.params[0]] = (time.monotonic(), reply)

    receiver = threading.Thread(target=drain)
    receiver.start()
    pings: dict[int, float] = {}
    try:
        for n, offset in enumerate(offsets[1:]):
            client.send_message(GroupRequest(FIRST_ID + n, 0, "flood", offset, 1.0, 0.0, "", "", 175.0, 1.0, "", "", 1))
            if n % 500 == 250:
                pings[2 * FIRST_ID + n] = time.monotonic()
                client.send_message(Ping(2 * FIRST_ID + n, 0))
            if n % 20 == 0:
                time.sleep(0.002)  # about 10,000 requests a second: the flood, not the kernel, is measured
        time.sleep(1.5)
    finally:
        stop.set()
        receiver.join()
    latencies = [arrived[i][0] - sent for i, sent in pings.items() if i in arrived]
    assert len(latencies) == len(pings), "every ping was answered during the flood"
    assert max(latencies) < 1.0, latencies
    replies = [arrived[i][1] for i in range(FIRST_ID, FIRST_ID + FLOOD) if i in arrived]
    busy = [r for r in replies if r.address == ErrorReply.ADDRESS and ErrorReply.parse(r).code == "busy"]
    # Past the pending groups, every request the service read was refused at once (some may
    # have been dropped unread, as UDP may); the rest wait for the slow engine.
    assert len(busy) >= FLOOD // 2, f"only {len(busy)} of {FLOOD} were refused as busy"
    assert FLOOD - len(busy) >= MAX_PENDING_GROUPS
    assert all(r in busy or r.address == GroupReply.ADDRESS for r in replies)
    assert client.ping()
    client.close()


def test_the_renders_of_a_text_stay_until_it_is_forgotten(sidecar_factory):
    # A 50 KB cache, far smaller than the renders of one text: while the text is held its
    # files are pinned (an offline render reads them all at its end); after it is forgotten
    # eviction keeps the bound again.
    car = sidecar_factory("--tts-engine", "fake_engines:ScriptedEngine", "--cache-max-mb", "0.05")
    client = OscClient(car.port)
    text = " ".join(f"Sentence number {n} is spoken here." for n in range(30))
    client.load_text("long", text.encode())
    paths, offset = [], 0
    while offset < len(text):
        reply = group_reply(client.group("long", offset, 8, 16))
        paths.append(Path(reply.path))
        offset = reply.end
    assert sum(p.stat().st_size for p in paths) > 5 * 50_000
    assert all(p.exists() for p in paths), "no render of a held text was evicted"
    expect(TextForgotten, client.forget("long"))
    client.load_text("other", b"Something else entirely.")
    group_reply(client.group("other", 0))
    bound = 0.05 * 1024 * 1024

    def cache_size() -> int:
        return sum(p.stat().st_size for p in car.cache.glob("*.wav"))

    deadline = time.monotonic() + 5
    while cache_size() > bound and time.monotonic() < deadline:
        time.sleep(0.05)
    assert cache_size() <= bound, "after forget, eviction keeps the bound again"
    assert sum(p.exists() for p in paths) < len(paths) // 2
    client.close()


@pytest.mark.slow  # waits out a TTS time-limit
def test_a_hanging_engine_costs_one_bounded_wait(sidecar_factory):
    car = sidecar_factory("--tts-engine", "fake_engines:ScriptedEngine", "--tts-timeout", "1")
    client = OscClient(car.port)
    client.load_text("t", b"Please HANG now. Then speak normally.")
    started = time.monotonic()
    request_id = 4242
    client.send_message(GroupRequest(request_id, 0, "t", 0, 3.0, 0.0, "", "", 175.0, 1.0, "", "", 1))
    assert client.ping(), "a ping is answered while a render hangs"
    reply = group_reply(client.wait_for(request_id, 10))
    elapsed = time.monotonic() - started
    assert reply.status == "estimated" and "did not answer" in reply.message
    assert reply.path == "" and reply.duration > 0
    assert elapsed < 4
    # The hung worker was replaced: the next group renders.
    after = group_reply(client.group("t", reply.end, 10, 0))
    assert after.status == "ok", after
    client.close()


def test_an_engine_that_cannot_start_gives_estimates(sidecar_factory):
    car = sidecar_factory("--tts-engine", "fake_engines:BrokenEngine", "--tts-workers", "1")
    client = OscClient(car.port)
    client.load_text("t", b"Ten syllables are here in this short sentence now.")
    reply = group_reply(client.group("t", 0, 100, 0))
    assert reply.status == "estimated" and "libespeak-ng" in reply.message
    assert 1.0 < reply.duration < 5.0
    assert client.ping()
    assert "libespeak-ng" in car.log.read_text(), "the log says why"
    client.close()


@pytest.mark.tts
def test_an_unknown_voice_gives_an_estimate_and_the_engine_stays(service):
    _, client = service
    client.load_text("t", b"Hello there.")
    reply = group_reply(client.group("t", 0, voice="no/such-voice"))
    assert reply.status == "estimated" and "unknown voice" in reply.message
    assert group_reply(client.group("t", 0)).status == "ok"


@pytest.mark.tts
def test_stops_cleanly_on_sigint_and_sigterm(sidecar_factory):
    for sig in (signal.SIGINT, signal.SIGTERM):
        car = sidecar_factory()
        car.proc.send_signal(sig)
        assert car.proc.wait(timeout=10) == 0


@pytest.mark.tts
def test_exits_when_its_parent_goes_away(sidecar_factory):
    parent = subprocess.Popen(["sleep", "60"])
    car = sidecar_factory("--parent-pid", str(parent.pid))
    assert OscClient(car.port).ping()
    parent.kill()
    parent.wait()
    assert car.proc.wait(timeout=10) == 0


@pytest.mark.tts
def test_serve_refuses_a_busy_port(sidecar_factory, tmp_path):
    car = sidecar_factory()
    result = subprocess.run([car.args[0], "serve", "--port", str(car.port), "--cache", str(tmp_path / "c2")],
                            capture_output=True, text=True, timeout=30, check=False)
    assert result.returncode == 2 and "cannot listen" in result.stderr and result.stdout == ""


@pytest.mark.tts
def test_serve_takes_an_inbox_folder_and_refuses_a_shared_one(sidecar_factory, tmp_path):
    car = sidecar_factory("--inbox", str(tmp_path / "mine"))
    assert OscClient(car.port).inbox() == (tmp_path / "mine").resolve()
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    result = subprocess.run([car.args[0], "serve", "--port", "0", "--cache", str(tmp_path / "c2"), "--inbox",
                             str(shared)], capture_output=True, text=True, timeout=30, check=False)
    assert result.returncode == 2 and "cannot use inbox" in result.stderr and "0700" in result.stderr


@pytest.mark.tts
def test_inherited_sockets_are_closed(sidecar_factory):
    """sclang starts the sidecar holding its UDP port: the sidecar must not keep a copy."""
    inherited = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inherited.bind(("127.0.0.1", 0))
    inode = os.fstat(inherited.fileno()).st_ino
    car = sidecar_factory(pass_fds=(inherited.fileno(),))
    links = []
    for fd in os.listdir(f"/proc/{car.proc.pid}/fd"):
        try:
            links.append(os.readlink(f"/proc/{car.proc.pid}/fd/{fd}"))
        except FileNotFoundError:
            continue
    assert f"socket:[{inode}]" not in links, "the inherited socket is closed"
    assert OscClient(car.port).ping()
    inherited.close()


@pytest.mark.tts
def test_the_log_is_private_takes_stderr_and_records_a_crash(sidecar_factory):
    car = sidecar_factory()
    assert OscClient(car.port).ping()
    assert stat.S_IMODE(car.log.stat().st_mode) == 0o600
    assert f"serving on 127.0.0.1:{car.port}" in car.log.read_text()
    assert Path(os.readlink(f"/proc/{car.proc.pid}/fd/2")) == car.log.resolve(), "stderr goes to the log"
    car.proc.send_signal(signal.SIGSEGV)
    car.proc.wait(timeout=10)
    assert "Fatal Python error" in car.log.read_text(), "a crash leaves its traceback in the log"


@pytest.mark.tts
def test_the_default_log_is_in_the_users_state_folder(tmp_path):
    car = Sidecar(tmp_path / "cache", env={"XDG_STATE_HOME": str(tmp_path / "state")})
    at = car.args.index("--log-file")
    del car.args[at:at + 2]
    car.start()
    try:
        log = tmp_path / "state" / "breather" / f"sidecar-{car.port}.log"
        assert log.exists() and "serving on" in log.read_text()
        assert stat.S_IMODE(log.stat().st_mode) == 0o600
        assert stat.S_IMODE(log.parent.stat().st_mode) == 0o700
    finally:
        assert car.stop() == 0


@pytest.mark.tts
def test_prefetch_renders_the_next_groups_at_once_and_answers_the_same(sidecar_factory, tmp_path):
    text = " ".join(f"Sentence number {n} of the prefetched text, said once." for n in range(12)).encode()
    answers = {}
    for extra, cache in (((), tmp_path / "plain"), (("--prefetch", "4", "--tts-workers", "2"), tmp_path / "ahead")):
        car = sidecar_factory(*extra, cache=cache)
        client = OscClient(car.port)
        try:
            expect(TextOk, client.load_text("t", text))
            first = group_reply(client.group("t", 0))
            deadline = time.monotonic() + 20
            while len(list(cache.glob("*[0-9a-f].wav"))) < (5 if extra else 1) and time.monotonic() < deadline:
                time.sleep(0.05)
            rendered = len(list(cache.glob("*[0-9a-f].wav")))  # the speech, not the mouth tracks
            replies, offset = [first], first.end
            while offset < len(text):
                replies.append(group_reply(client.group("t", offset)))
                offset = replies[-1].end
        finally:
            client.close()
        answers[bool(extra)] = [(r.start, r.end, r.status, r.syllables, Path(r.path).name) for r in replies]
        assert rendered == (5 if extra else 1), "with --prefetch 4, the next 4 groups are rendered before asked for"
    # The same groups and files; not quite the same durations: espeak-ng's sound depends on what
    # its process said before (takes.PREFETCH_GROUPS).
    assert answers[True] == answers[False], "prefetching changes no group"


@pytest.mark.tts
def test_tts_after_stdin_starts_the_workers_only_when_stdin_closes(tmp_path):
    """``serve --tts-after-stdin`` (a render's sidecar, while sclang compiles): it answers at
    once, but its TTS worker (a process of its own) starts only once stdin is closed, and
    a group asked for meanwhile waits for it."""
    command = [*Sidecar(tmp_path / "cache").args, "--tts-workers", "1", "--tts-after-stdin"]
    proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True)
    assert proc.stdin is not None and proc.stdout is not None
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    try:
        port = int(proc.stdout.readline().split("127.0.0.1:")[1].split()[0])
        client = OscClient(port)
        assert expect(Pong, client.request(Ping)).pid == proc.pid
        assert expect(TextOk, client.load_text("t", b"Hello there.")).text_id == "t"
        time.sleep(0.5)
        assert children.read_text().split() == [], "no TTS worker yet"
        asked = time.monotonic()
        threading.Timer(0.5, proc.stdin.close).start()
        reply = group_reply(client.group("t", 0))
        assert reply.status == "ok", reply
        assert time.monotonic() - asked >= 0.5, "the group waited for the worker"
        assert children.read_text().split(), "the TTS worker runs"
        client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.0.2.1"])
def test_serve_refuses_a_host_others_reach_unless_told_so(tmp_path, host):
    result = subprocess.run([BREATHER, "serve", "--host", host, "--port", "0", "--cache", str(tmp_path / "c"),
                             "--log-file", str(tmp_path / "log")], capture_output=True, text=True, timeout=30,
                            check=False)
    assert (result.returncode, result.stdout) == (2, "")
    assert "refusing to serve on" in result.stderr and "--allow-remote" in result.stderr, result.stderr
    assert not (tmp_path / "log").exists(), "nothing was started"


def test_serve_warns_when_allowed_to_serve_the_network(tmp_path):
    proc = subprocess.Popen([BREATHER, "serve", "--host", "0.0.0.0", "--allow-remote", "--port", "0",
                             "--cache", str(tmp_path / "c"), "--log-file", str(tmp_path / "log"),
                             "--tts-after-stdin"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert "serving on 0.0.0.0:" in proc.stdout.readline()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert "warning: serving on 0.0.0.0 (--allow-remote)" in err, err
