"""breather.clients.mirror.timed_messages: every message of a datagram with its time tag, whatever its
address (the receivers of the values, VMC and VRChat formats read them so)."""

from __future__ import annotations

import time

import pytest
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from breather.clients.mirror import timed_messages


def message(address, *args):
    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a)
    return builder.build()


def bundle(tag, *contents):
    builder = OscBundleBuilder(tag)
    for c in contents:
        builder.add_content(c)
    return builder.build()


def test_a_past_tag_is_kept_as_it_was():
    past = time.time() - 3.25
    ((tag, m),) = timed_messages(bundle(past, message("/VMC/Ext/Blend/Val", "A", 0.5)).dgram)
    assert tag == pytest.approx(past, abs=1e-6), "not replaced by now, as OscPacket does"
    assert (m.address, list(m.params)) == ("/VMC/Ext/Blend/Val", ["A", 0.5])


def test_every_message_of_a_bundle_and_of_bundles_inside_it_in_order():
    tag = time.time() + 0.2
    inner = bundle(tag + 1, message("/b"))
    got = timed_messages(bundle(tag, message("/a"), inner, message("/c", 1.0)).dgram)
    assert [m.address for _, m in got] == ["/a", "/b", "/c"]
    assert [t for t, _ in got] == pytest.approx([tag, tag + 1, tag])


def test_a_bare_message_and_now_have_no_tag():
    assert timed_messages(message("/avatar/parameters/BreatherLung", 0.5).dgram)[0][0] is None
    assert timed_messages(bundle(IMMEDIATELY, message("/x")).dgram)[0][0] is None


def test_what_is_not_osc_is_dropped():
    assert timed_messages(b"hello") == []
    assert timed_messages(b"") == []
