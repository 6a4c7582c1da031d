"""`breather view` in a real headless Chromium, fed OSC datagrams made here: time tags held,
the drawing following the frames, bad input ignored, only its own page served.

(test_viewer_e2e.py runs it against a live Breather.)
"""

from __future__ import annotations

import http.client
import json
import socket
import time
from urllib.parse import urlsplit

import pytest
from commands import breather
from viewing import (
    Tool,
    bundle,
    chromium,
    frame,
    group,
    message,
    state,
    viewer_constant,
    viewer_lips,
    viewer_page,
    wait_until,
)
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect
from websockets.typing import Origin

from breather.protocol import MIRROR_FRAME, VISEMES, State, mirror_address

FRAME_OF = "name => window.breather.frames[name] || null"


@pytest.fixture(scope="module")
def viewer():
    running = Tool("view", "--osc-port", "0", "--http-port", "0")
    yield running
    code, _, _ = running.stop()
    assert code == 0, "SIGTERM ends the viewer cleanly"


@pytest.fixture(scope="module")
def browser():
    with chromium() as launched:
        yield launched


@pytest.fixture
def page(browser, viewer):
    with viewer_page(browser, viewer.url) as opened:
        yield opened


def shown(page, name):
    return page.evaluate(FRAME_OF, name)


def counter_is(page, name, counter):
    return page.evaluate(f"name => (window.breather.frames[name] || {{}}).counter === {counter}", name)


def svg_attr(page, name, part, attr):
    return page.evaluate("([name, part, attr]) => document.querySelector(`section.character[data-name=\"${name}\"] "
                         ".${part}`).getAttribute(attr)", [name, part, attr])


@pytest.mark.browser
def test_a_plain_frame_is_drawn_at_once_and_a_tagged_one_at_its_tag(page, viewer):
    viewer.send(frame("hold", 1, 0.1))
    assert wait_until(lambda: counter_is(page, "hold", 1), 3)
    tag = time.time() + 0.6
    viewer.send(bundle(tag, frame("hold", 2, 0.3)))
    time.sleep(0.3)
    assert shown(page, "hold")["counter"] == 1, "held: its tag is still to come"
    assert wait_until(lambda: counter_is(page, "hold", 2), 3)
    drawn = shown(page, "hold")
    clock = page.evaluate("window.breather.clock")
    due = tag * 1000 - drawn["offset"]
    assert drawn["tag"] == pytest.approx(tag, abs=1e-6)
    assert clock["synced"] and drawn["due"] == pytest.approx(due, abs=1e-3), "the tag on the page's clock"
    # The offset is re-measured every PING_EVERY_MS: by now it may have moved, a little.
    assert drawn["offset"] == pytest.approx(clock["offset"], abs=50)
    # Shown at the first refresh after its tag: never before, within a few refreshes after.
    assert 0 <= drawn["shown"] - due < 100, drawn
    stats = page.evaluate("window.breather.stats.hold")
    assert stats["received"] == stats["shown"] == 2 and stats["held"] == 1


def test_the_lips_know_every_viseme_in_its_order():
    assert [name for name, _ in viewer_lips()] == list(VISEMES)


@pytest.mark.browser
def test_the_drawing_follows_the_frame(page, viewer):
    top = viewer_constant("LUNG_TOP")
    lips = dict(viewer_lips())
    for counter, lung, neck, mouth, nostril, st, jaw, shape in [(1, 0.0, 0.0, 0.0, 0.0, State.IDLE, 0.0, "sil"),
                                                                (2, 0.3, 4.5, 0.1, 0.8, State.INSPIRATION, 0.1, "sil"),
                                                                (3, 0.12, 1.8, 0.6, 0.0, State.EXPIRATION, 0.0, "PP"),
                                                                (4, 0.1, 1.5, 0.5, 0.0, State.EXPIRATION, 0.3, "ou")]:
        viewer.send(frame("draw", counter, lung, st, neck=neck, mouth=mouth, nostril=nostril, jaw=jaw,
                          viseme=VISEMES.index(shape)))
        assert wait_until(lambda c=counter: counter_is(page, "draw", c), 3)
        f = shown(page, "draw")
        assert f["lung"] == pytest.approx(lung, abs=1e-6) and f["state"] == st.label
        assert float(svg_attr(page, "draw", "chest", "rx")) == pytest.approx(44 + 18 * f["thorax"], abs=0.01)
        assert float(svg_attr(page, "draw", "belly", "rx")) == pytest.approx(40 + 18 * f["abdomen"], abs=0.01)
        assert float(svg_attr(page, "draw", "lung-level", "height")) == pytest.approx(250 * lung / top, abs=0.01)
        angle, *pivot = svg_attr(page, "draw", "head", "transform").removeprefix("rotate(").rstrip(")").split()
        assert float(angle) == pytest.approx(-neck, abs=0.01) and pivot == ["150", "122"], "pitched up: anticlockwise"
        assert float(svg_attr(page, "draw", "mouth", "ry")) == pytest.approx(0.8 + 10 * jaw, abs=0.01), "as the jaw"
        assert float(svg_attr(page, "draw", "mouth", "rx")) == pytest.approx(lips[shape], abs=0.01), "as the viseme"
        assert f["viseme"] == shape and f["jaw"] == pytest.approx(jaw, abs=1e-6)
        assert float(svg_attr(page, "draw", "nostril", "rx")) == pytest.approx(1.5 + 4 * nostril, abs=0.01)
        assert svg_attr(page, "draw", "figure", "data-state") == st.label
        assert page.text_content('section.character[data-name="draw"] .state') == st.label


@pytest.mark.browser
def test_events_are_shown_at_their_tags_and_the_subtitle_is_the_group(page, viewer):
    viewer.send(frame("talk", 1, 0.1))
    tag = time.time() + 0.4
    viewer.send(bundle(tag, state("talk", "expiration", 3.0), group("talk", "Then he made a pot of coffee.", 3.0, 1.0)))
    time.sleep(0.2)
    assert page.evaluate("window.breather.subtitles.talk") == ""
    assert wait_until(lambda: page.evaluate("window.breather.subtitles.talk") == "Then he made a pot of coffee.", 3)
    assert page.text_content('section.character[data-name="talk"] .subtitle') == "Then he made a pot of coffee."
    assert page.evaluate("window.breather.states.talk.state") == "expiration"
    timing = [t for t in page.evaluate("window.breather.timing") if t["name"] == "talk"]
    assert [t["kind"] for t in timing] == ["state", "group"]
    assert all(0 <= t["shown"] - t["due"] < 100 for t in timing), timing
    # The subtitle goes when the group's speech is over (duration + 0.6 s).
    assert wait_until(lambda: page.evaluate("window.breather.subtitles.talk") == "", 4)


@pytest.mark.browser
def test_bad_input_is_ignored_and_never_run(page, viewer):
    page.evaluate("window.pwned = false")
    viewer.send(b"\x00\x01garbage", b"#bundle\x00broken", message("/breather/bad/explode", 1),
                message(mirror_address("x" * 5000, "frame"), 1), message(mirror_address("bad", "frame"), "a", "b"),
                message(mirror_address("<img src=x onerror=window.pwned=true>", "state"), "idle", 1.0),
                frame("bad", 1, float("nan")))
    viewer.send(frame("bad", 2, 0.2),
                group("bad", "<img src=x onerror=\"window.pwned=true\"> and <b>bold</b>", 0.0, 5.0))
    assert wait_until(lambda: counter_is(page, "bad", 2), 3), "the viewer goes on after bad input"
    assert wait_until(lambda: "onerror" in page.evaluate("window.breather.subtitles.bad"), 3)
    assert page.text_content('section.character[data-name="bad"] .subtitle').startswith("<img src=x")
    assert page.evaluate("document.querySelectorAll('.subtitle img, .subtitle b').length") == 0
    assert page.evaluate("window.pwned") is False
    log = viewer.stderr()
    # One line for the first problem of each kind (then at most one every 5 s).
    arguments = f"takes {len(MIRROR_FRAME)} arguments"
    for expected in ("not OSC", "no such address", "a character's name must be", arguments):
        assert expected in log, log
    assert page.evaluate("window.breather.stats.bad.received") == 1, "the frame with a NaN did not get through"
    assert viewer.proc.poll() is None


@pytest.mark.browser
def test_a_name_like_proto_is_only_a_name(page, viewer):
    viewer.send(frame("__proto__", 1, 0.2), frame("constructor", 1, 0.3))
    assert wait_until(lambda: page.evaluate("Object.keys(window.breather.frames).includes('__proto__')"), 3)
    assert page.evaluate("window.breather.frames['__proto__'].lung") == pytest.approx(0.2, abs=1e-6)
    assert page.evaluate("({}).lung === undefined && typeof ({}).constructor === 'function'")


@pytest.mark.browser
def test_a_page_that_joins_late_gets_the_latest_of_each_character(browser, viewer):
    viewer.send(frame("late", 41, 0.25), group("late", "Already said.", 0.0, 30.0))
    time.sleep(0.3)
    with viewer_page(browser, viewer.url) as late_page:
        assert wait_until(lambda: counter_is(late_page, "late", 41), 3)
        assert late_page.evaluate("window.breather.subtitles.late") == "Already said."


def get(viewer, path, host=None):
    parts = urlsplit(viewer.url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=5)
    connection.putrequest("GET", path, skip_host=host is not None)
    if host is not None:
        connection.putheader("Host", host)
    connection.endheaders()
    response = connection.getresponse()
    body = response.read()
    connection.close()
    return response.status, dict(response.getheaders()), body


def test_it_serves_its_own_page_and_nothing_else(viewer):
    status, headers, body = get(viewer, "/")
    assert status == 200 and headers["Content-Type"].startswith("text/html") and b"viewer.js" in body
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    for path in ("/viewer.js", "/viewer.css", "/index.html?x=1"):
        assert get(viewer, path)[0] == 200, path
    for path in ("/etc/passwd", "/../viewer.py", "/web/viewer.js", "/viewer.py", "/%2e%2e/viewer.py", "//etc/passwd"):
        assert get(viewer, path)[0] == 404, path
    assert get(viewer, "/", host="attacker.example")[0] == 403, "a rebound DNS name gets nothing"


def test_a_websocket_from_another_origin_is_refused_and_junk_from_a_page_ignored(viewer):
    ws_url = viewer.url.replace("http://", "ws://") + "ws"
    with pytest.raises(InvalidStatus) as refused:
        connect(ws_url, origin=Origin("http://attacker.example")).close()
    assert refused.value.response.status_code == 403
    with connect(ws_url) as ws:  # no Origin: a script, not a web page
        hello = json.loads(ws.recv(timeout=5))
        assert hello["kind"] == "hello" and hello["osc"] == f"127.0.0.1:{viewer.osc_port}"
        ws.send("eval(alert(1))")
        ws.send(json.dumps({"kind": "ping", "t": "soon"}))
        ws.send(json.dumps({"kind": "ping", "t": 12.5}))
        while (reply := json.loads(ws.recv(timeout=5)))["kind"] != "pong":
            pass
        assert reply["t"] == 12.5 and reply["server"] == pytest.approx(time.time(), abs=5)
    assert "a page sent something other than a ping" in viewer.stderr()


@pytest.mark.parametrize("args, message", [
    (["--http-port", "99999"], "port number"),
    (["--osc-port", "nine"], "not a whole number"),
    (["--osc-port", "0", "--http-host", "no.such.host.invalid", "--http-port", "0"], "cannot listen"),
])
def test_bad_options_get_status_2_and_a_message(args, message):
    result = breather("view", *args, timeout=30)
    assert (result.returncode, result.stdout) == (2, "")
    assert result.stderr.startswith("breather: ") and message in result.stderr, result.stderr


def test_an_http_port_in_use_gets_status_2():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        result = breather("view", "--osc-port", "0", "--http-port", str(taken.getsockname()[1]), timeout=30)
    assert result.returncode == 2 and "cannot listen" in result.stderr, result.stderr
