"""For the tests of the tools that read a mirror: OSC datagrams as a mirror sends them, a
``breather view`` or ``breather record`` process on free ports, and a headless Chromium.

The browser is Debian's ``chromium`` (``make setup`` installs it), driven by playwright with
``executable_path``: playwright's own browser downloads are not used. A missing chromium is
a failure, not a skip.
"""

from __future__ import annotations

import json
import re
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from commands import BREATHER
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from breather.clients import viewer
from breather.protocol import MIRROR_VALUES, State, mirror_address

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def viewer_constant(name: str) -> float:
    """A number the viewer's page defines (``const NAME = 0.4;`` in viewer.js)."""
    script = viewer.load_assets()["viewer.js"].decode("utf-8")
    found = re.search(rf"^\s*const {name} = ([-+0-9.e]+);", script, flags=re.MULTILINE)
    assert found, f"viewer.js defines no number {name}"
    return float(found.group(1))


def viewer_lips() -> list[tuple[str, float]]:
    """The viewer's lips table (``const LIPS = [["sil", 10], ...];`` in viewer.js): viseme, width."""
    script = viewer.load_assets()["viewer.js"].decode("utf-8")
    found = re.search(r"^\s*const LIPS = (\[.*?\]);", script, flags=re.MULTILINE | re.DOTALL)
    assert found, "viewer.js defines no LIPS"
    return [(name, float(width)) for name, width in json.loads(found.group(1))]


def message(address: str, *args: Any) -> bytes:
    """One OSC message; ints as i, floats as f, strings as s (as sclang sends them)."""
    builder = OscMessageBuilder(address)
    for value in args:
        builder.add_arg(value, "i" if isinstance(value, int) else "f" if isinstance(value, float) else "s")
    return builder.build().dgram


def bundle(tag: float | None, *messages: bytes) -> bytes:
    """A bundle of datagrams (messages or bundles) with a time tag in Unix seconds (None: immediately)."""
    stamp: Any = IMMEDIATELY if tag is None else tag  # python-osc takes a float, though it says int
    builder = OscBundleBuilder(stamp)
    for dgram in messages:
        builder.add_content(_content(dgram))
    return builder.build().dgram


def _content(dgram: bytes) -> Any:
    from pythonosc.osc_bundle import OscBundle
    from pythonosc.osc_message import OscMessage
    return OscBundle(dgram) if OscBundle.dgram_is_bundle(dgram) else OscMessage(dgram)


def frame(name: str, counter: int, lung: float, state: State = State.IDLE, rate: float = 60.0,
          neck: float | None = None, nostril: float = 0.0, mouth: float = 0.0, jaw: float = 0.0,
          viseme: int = 0) -> bytes:
    """``/breather/<name>/frame``: thorax and abdomen follow the lung as the rig's defaults do; the
    mouth holds `viseme` (blending into nothing)."""
    values = {"lung": lung, "thorax": lung / 0.2 * 0.3, "abdomen": lung / 0.2 * 0.3,
              "neck": lung / 0.2 * 3 if neck is None else neck, "nostril": nostril, "mouth": mouth,
              "state": float(state), "jaw": jaw, "viseme": float(viseme), "visemeNext": 0.0, "visemeBlend": 0.0}
    return message(mirror_address(name, "frame"), counter, (counter - 1) / rate,
                   *(float(values[v]) for v in MIRROR_VALUES))


def group(name: str, spoken: str, time_: float = 1.0, duration: float = 2.0) -> bytes:
    return message(mirror_address(name, "group"), "t1", 0, len(spoken.encode()), spoken, time_, duration,
                   len(spoken.split()))


def state(name: str, label: str, time_: float = 1.0) -> bytes:
    return message(mirror_address(name, "state"), label, time_)


class Tool:
    """``breather view`` or ``breather record`` on free ports, stopped by its own handle."""

    def __init__(self, *args: str):
        # Its log goes to a file, which never fills up as a pipe nobody reads would.
        self.log = tempfile.TemporaryFile("w+", encoding="utf-8")
        self.proc = subprocess.Popen([BREATHER, *args], stdout=subprocess.PIPE, stderr=self.log, text=True)
        assert self.proc.stdout is not None
        self.first_line = self.proc.stdout.readline()
        if not self.first_line:
            self.proc.wait(10)
            raise AssertionError(f"breather {args[0]} did not start: {self.stderr()}")
        port = re.search(r"127\.0\.0\.1:(\d+)", self.first_line)
        osc = re.search(r'NetAddr\("127\.0\.0\.1", (\d+)\)', self.first_line)
        url = re.search(r"viewing at (\S+)", self.first_line)
        self.osc_port = int(osc.group(1) if osc else port.group(1) if port else 0)
        self.url = url.group(1) if url else ""
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))

    def stderr(self) -> str:
        """What it logged so far."""
        self.log.seek(0)
        return self.log.read()

    def send(self, *datagrams: bytes) -> None:
        for dgram in datagrams:
            self.sock.sendto(dgram, ("127.0.0.1", self.osc_port))

    def stop(self, signal_: int | None = None) -> tuple[int, str, str]:
        """Stop it (SIGTERM, or `signal_`); its exit status and what it printed after its first line."""
        if self.proc.poll() is None:
            if signal_ is None:
                self.proc.terminate()
            else:
                self.proc.send_signal(signal_)
        try:
            out, _ = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        self.sock.close()
        return self.proc.returncode, out, self.stderr()


@contextmanager
def tool(*args: str) -> Iterator[Tool]:
    running = Tool(*args)
    try:
        yield running
    finally:
        running.stop()


@contextmanager
def chromium() -> Iterator[Any]:
    """A headless Debian chromium under playwright."""
    assert CHROMIUM, "Debian's chromium is not installed: make setup installs it (apt-get install chromium)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            yield browser
        finally:
            browser.close()


@contextmanager
def viewer_page(browser: Any, url: str, viewport: Any = None) -> Iterator[Any]:
    """A page of the viewer at `url`, its clock matched to the viewer's; it must throw nothing."""
    size: Any = viewport or {"width": 900, "height": 640}
    page = browser.new_page(viewport=size)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    try:
        page.goto(url)
        page.wait_for_function("() => window.breather && window.breather.connected && window.breather.clock.synced")
        yield page
        assert not errors, f"the page threw: {errors}"
    finally:
        page.close()


def wait_until(predicate: Any, timeout: float = 5.0, every: float = 0.02) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        result = predicate()
        if result:
            return result
        time.sleep(every)
    return predicate()
