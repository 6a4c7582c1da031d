"""Reading a mirror (breather.clients.mirror): real OSC datagrams, plain and in bundles, good and bad."""

from __future__ import annotations

import logging
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st
from viewing import bundle, frame, group, message, state

from breather.clients.mirror import Complaints, Handshakes, Problem, read_datagram
from breather.protocol import MIRROR_EVENTS, MIRROR_FRAME, State, mirror_address


def test_a_plain_frame_has_no_tag_and_every_field():
    records, problems = read_datagram(frame("ada", 7, 0.25, State.INSPIRATION, mouth=0.5), arrived=100.0)
    assert problems == []
    [r] = records
    assert (r.kind, r.name, r.tag, r.arrived, r.when) == ("frame", "ada", None, 100.0, 100.0)
    assert list(r.fields) == [name for name, _ in MIRROR_FRAME]
    assert r.fields["counter"] == 7 and r.fields["time"] == pytest.approx(6 / 60)
    assert r.fields["lung"] == pytest.approx(0.25) and r.fields["mouth"] == 0.5
    assert r.fields["state"] == "inspiration"


def test_a_bundled_frame_keeps_its_tag_even_when_it_has_passed():
    """python-osc's OscPacket would put a past tag to "now": a recording must show lateness."""
    future, past = time.time() + 0.2, time.time() - 3.0
    [ahead], _ = read_datagram(bundle(future, frame("ada", 1, 0.1)))
    [late], _ = read_datagram(bundle(past, frame("ada", 2, 0.1)))
    assert ahead.tag == pytest.approx(future, abs=1e-6) and ahead.when == ahead.tag
    assert late.tag is not None and late.tag == pytest.approx(past, abs=1e-6) and late.arrived > late.tag


def test_an_immediate_bundle_means_now():
    [r], _ = read_datagram(bundle(None, frame("ada", 1, 0.1)), arrived=5.0)
    assert r.tag is None and r.when == 5.0


def test_nested_bundles_give_each_message_its_own_tag_in_order():
    inner = bundle(1000.5, state("ada", "expiration"), group("ada", "Hello there."))
    outer = bundle(1000.0, frame("ada", 1, 0.1), inner, frame("bob", 1, 0.2))
    records, problems = read_datagram(outer)
    assert problems == []
    assert [(r.kind, r.name, r.tag) for r in records] == [
        ("frame", "ada", 1000.0), ("state", "ada", 1000.5), ("group", "ada", 1000.5), ("frame", "bob", 1000.0)]


def test_every_event_has_its_fields():
    records, _ = read_datagram(bundle(None, state("ada", "hold", 2.5), group("ada", "Say it.", 3.0, 1.5),
                                      message(mirror_address("ada", "status"), "ready", 0.0)))
    assert [r.kind for r in records] == ["state", "group", "status"]
    for r in records:
        assert list(r.fields) == [name for name, _ in MIRROR_EVENTS[r.kind]]
    assert records[0].fields == {"state": "hold", "time": 2.5}
    assert records[1].fields["spoken"] == "Say it." and records[1].fields["duration"] == 1.5


def test_the_handshake_reply_gives_the_schema():
    reply = message(mirror_address("ada", "handshake/reply"), "ada", 60, 4, 7,
                    "lung", "thorax", "abdomen", "neck", "nostril", "mouth", "state")
    [r], problems = read_datagram(reply)
    assert problems == []
    assert (r.kind, r.fields["rate"], r.fields["busIndex"], r.fields["values"][-1]) == ("character", 60.0, 4, "state")


def test_more_arguments_than_known_are_ignored():
    extended = message(mirror_address("ada", "state"), "idle", 1.0, "something new", 3)
    [r], problems = read_datagram(extended)
    assert problems == [] and r.fields == {"state": "idle", "time": 1.0}


@pytest.mark.parametrize("dgram, key", [
    (b"", "not-osc"),
    (b"hello world", "not-osc"),
    (b"#bundle\x00\x00\x00", "not-osc"),  # a bundle cut short
    (message("/other/thing", 1), "unknown-address"),
    (message("/breather/ada/frame/extra", 1), "unknown-address"),
    (message("/breather/ada/launch", "rm -rf /"), "unknown-address"),
    (message("/breather//frame", 1), "bad-name"),
    (message(mirror_address("x" * 65, "state"), "idle", 1.0), "bad-name"),
    (message(mirror_address("a b", "state"), "idle", 1.0), "bad-name"),
    (message(mirror_address("<script>", "state"), "idle", 1.0), "bad-name"),
    (message(mirror_address("ada", "frame"), 1, 0.0, 0.1), "bad-arguments"),  # too few
    (message(mirror_address("ada", "frame"), "1", *[0.0] * 8), "bad-arguments"),  # a string for the counter
    (message(mirror_address("ada", "frame"), 1.5, *[0.0] * 8), "bad-arguments"),  # not a whole counter
    (message(mirror_address("ada", "frame"), 1, float("nan"), *[0.0] * 7), "bad-arguments"),
    (message(mirror_address("ada", "frame"), 1, float("inf"), *[0.0] * 7), "bad-arguments"),
    (message(mirror_address("ada", "state"), 3, 1.0), "bad-arguments"),  # a number for the state's name
    (message(mirror_address("ada", "group"), "t", 0, 1, "x" * 9000, 1.0, 1.0, 1), "bad-arguments"),  # huge text
    (message(mirror_address("ada", "handshake/reply"), "ada", 60, 4, 9, "lung"), "bad-arguments"),
])
def test_bad_input_is_a_problem_not_a_record(dgram, key):
    records, problems = read_datagram(dgram)
    assert records == []
    assert [p.key for p in problems] == [key], [str(p) for p in problems]


def test_one_bad_message_in_a_bundle_leaves_the_others():
    dgram = bundle(None, frame("ada", 1, 0.1), message("/nope"), frame("ada", 2, 0.2))
    records, problems = read_datagram(dgram)
    assert [r.fields["counter"] for r in records] == [1, 2] and [p.key for p in problems] == ["unknown-address"]


def test_names_may_be_unicode_and_dotted():
    [r], _ = read_datagram(state("Ölga.v2:left-1", "idle"))
    assert r.name == "Ölga.v2:left-1"


@given(st.binary(max_size=300))
def test_any_bytes_are_read_or_refused_never_raised(data):
    records, problems = read_datagram(data)
    assert all(isinstance(p, Problem) for p in problems)


@given(st.binary(max_size=200))
def test_any_bytes_after_a_good_header_never_raise(tail):
    read_datagram(b"#bundle\x00" + b"\x00" * 8 + tail)
    read_datagram(b"/breather/ada/frame\x00,iffffffff\x00\x00" + tail)


def test_complaints_do_not_flood_the_log(caplog):
    complaints = Complaints(logging.getLogger("test.complaints"), interval=60)
    with caplog.at_level(logging.WARNING, logger="test.complaints"):
        for _ in range(1000):
            complaints(Problem("not-osc", "junk"), ("127.0.0.1", 1))
        complaints(Problem("bad-name", "a bad name"))
    assert complaints.count == 1001
    assert len(caplog.records) == 2, [r.getMessage() for r in caplog.records]
    assert "from 127.0.0.1:1" in caplog.records[0].getMessage()


def test_a_character_is_asked_for_its_schema_once():
    handshakes = Handshakes()
    [first], _ = read_datagram(frame("ada", 1, 0.1))
    [event], _ = read_datagram(state("ada", "idle"))
    sender = ("127.0.0.1", 57120)
    assert handshakes.request_for(event, sender, 9000) is None  # frames only
    ask = handshakes.request_for(first, sender, 9000)
    assert ask == message(mirror_address("ada", "handshake"), 9000)
    assert handshakes.request_for(first, sender, 9000) is None
    assert handshakes.request_for(first, ("10.0.0.2", 57120), 9000) is None  # sclang answers only on 127.0.0.1
