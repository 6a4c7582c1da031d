"""End to end: a live Breather (sclang, scsynth on JACK, the sidecar) mirrors at once to a
Python receiver here, to `breather view` drawn by a headless Chromium, and to `breather
record`; the page's drawing and the recording are held against what the receiver saw.

Needs a JACK server: ``make test`` runs pytest inside tests/harness/with-jack.sh. Set
BREATHER_SCREENSHOT=path to keep the screenshot it takes (docs/viewer.png was made so).
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import threading
import time
from pathlib import Path

import pytest
from commands import breather
from sclang import run_mirrored
from viewing import chromium, tool, viewer_constant, viewer_page

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts, pytest.mark.browser]

TEXT = "The lighthouse keeper woke before dawn. He climbed the narrow stairs_ and wiped the lenses."
NAME = "e2e"
SAMPLE = """name => {
  const f = window.breather.frames[name];
  if (!f) return null;
  const part = (c) => document.querySelector(`section.character[data-name="${name}"] .${c}`);
  return {...f, chestRx: +part("chest").getAttribute("rx"), level: +part("lung-level").getAttribute("height"),
          subtitle: window.breather.subtitles[name]};
}"""


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """One live run, sampled every 40 ms from the page while it goes on."""
    work = tmp_path_factory.mktemp("viewer-e2e")
    take = work / "take.jsonl"
    with tool("view", "--osc-port", "0", "--http-port", "0") as viewer, \
         tool("record", "--osc-port", "0", "--out", str(take)) as recorder, \
         chromium() as browser, viewer_page(browser, viewer.url, {"width": 440, "height": 600}) as page:
        result: dict = {}

        def run() -> None:
            result["received"], result["handshake"], result["output"] = run_mirrored(
                TEXT, extra_clients=(viewer.osc_port, recorder.osc_port))

        started = time.monotonic()
        thread = threading.Thread(target=run)
        thread.start()
        samples, screenshot = [], work / "viewer.png"
        while thread.is_alive():
            sample = page.evaluate(SAMPLE, NAME)
            if sample is not None:
                samples.append((time.monotonic(), sample))
                if (not screenshot.exists() and sample["subtitle"] and sample["state"] == "expiration"
                        and sample["lung"] > 0.1):
                    page.screenshot(path=str(screenshot))
            time.sleep(0.04)
        thread.join()
        seconds = time.monotonic() - started
        received = result["received"]
        last = max(p[0] for _, address, p in received if address.endswith("/frame"))
        # The page catches up with the last frame (held at most until its tag).
        page.wait_for_function("([name, last]) => window.breather.frames[name].counter === last",
                                           arg=[NAME, last], timeout=5000)
        stats = page.evaluate(f"window.breather.stats.{NAME}")
        timing = page.evaluate("window.breather.timing")
        code, _, _ = recorder.stop()
    keep = os.environ.get("BREATHER_SCREENSHOT")
    if keep and screenshot.exists():
        shutil.copyfile(screenshot, keep)
    return {"received": received, "output": result["output"], "samples": samples, "stats": stats, "timing": timing,
            "take": take, "record_status": code, "seconds": seconds, "screenshot": screenshot}


def python_frames(live):
    return {p[0]: p for _, address, p in live["received"] if address == f"/breather/{NAME}/frame"}


def test_the_run_happened(live):
    assert "E2E DONE" in live["output"], live["output"][-3000:]
    assert len(python_frames(live)) > 60 * 8


def test_the_page_shows_the_frames_the_receiver_saw(live):
    """Each sampled frame on the page is the receiver's frame of that counter, value for value."""
    frames = python_frames(live)
    samples = [s for _, s in live["samples"]]
    assert len({s["counter"] for s in samples}) > 100, "the drawing moved on through the run"
    for s in samples:
        p = frames[s["counter"]]  # counter, time, lung, thorax, abdomen, neck, nostril, mouth, state
        assert [s[k] for k in ("lung", "thorax", "abdomen", "neck", "nostril", "mouth")] == pytest.approx(
            p[2:8], abs=1e-6), s
    counters = [s["counter"] for s in samples]
    assert counters == sorted(counters), "never a frame older than one drawn before"
    assert {s["state"] for s in samples} >= {"inspiration", "expiration"}


def test_the_chest_follows_the_lung(live):
    samples, top = [s for _, s in live["samples"]], viewer_constant("LUNG_TOP")
    for s in samples:
        assert s["chestRx"] == pytest.approx(44 + 18 * min(max(s["thorax"], 0), 4), abs=0.01)
        assert s["level"] == pytest.approx(250 * min(max(s["lung"] / top, 0), 1), abs=0.01)
    lungs, widths = [s["lung"] for s in samples], [s["chestRx"] for s in samples]
    thorax = [min(max(s["thorax"], 0), 4) for s in samples]
    # The chest is 18 px wider a unit of thorax: it spans what the thorax does, and the thorax
    # moves (a speech breath of this passage lifts it by about 0.17).
    assert max(thorax) - min(thorax) > 0.1, "the thorax moves"
    assert max(widths) - min(widths) == pytest.approx(18 * (max(thorax) - min(thorax)), abs=0.05), (
        "the chest grows and shrinks with it")
    assert statistics.correlation(lungs, widths) > 0.95


def test_the_subtitles_are_the_groups_spoken(live):
    spoken = [p[3] for _, address, p in live["received"] if address == f"/breather/{NAME}/group"]
    seen = {s["subtitle"] for _, s in live["samples"]}
    assert spoken and set(spoken) <= seen, (spoken, seen)


def test_events_are_held_until_their_tags(live):
    """State and group events come as bundles tagged ahead (the server's latency): the page holds them."""
    events = [t for t in live["timing"] if t["name"] == NAME and t["kind"] in ("state", "group")]
    assert len(events) >= 4
    assert all(t["tag"] is not None for t in events)
    lateness = [t["shown"] - t["due"] for t in events]
    holds = [t["due"] - t["arrived"] for t in events]
    assert min(lateness) >= 0 and max(lateness) < 150, lateness
    assert statistics.median(holds) > 50, f"held for {holds} ms"


def test_the_page_kept_up(live):
    stats = live["stats"]
    frames = len(python_frames(live))
    assert stats["received"] >= 0.98 * frames, (stats, frames)
    assert stats["drawn"] >= 0.5 * stats["shown"], stats
    print(f"\nviewer: {frames} frames seen by the receiver, {stats['received']} reached the page, {stats['shown']} "
          f"shown, {stats['drawn']} drawn ({stats['skipped']} superseded within a refresh), {stats['held']} held "
          f"(at most {stats['maxHoldMs']:.0f} ms), shown at most {stats['maxLateMs']:.0f} ms after the tag; "
          f"the run took {live['seconds']:.1f} s")


def test_the_recording_is_what_the_receiver_saw(live, tmp_path):
    assert live["record_status"] == 0
    records = [json.loads(line) for line in Path(live["take"]).read_text().splitlines()]
    recorded = [r for r in records if r["kind"] == "frame"]
    frames = python_frames(live)
    assert len(recorded) >= 0.98 * len(frames)
    for r in recorded:
        assert [r["lung"], r["mouth"]] == pytest.approx([frames[r["counter"]][2], frames[r["counter"]][7]], abs=1e-6)
    groups = [r["spoken"] for r in records if r["kind"] == "group"]
    assert " ".join(groups).split() == TEXT.replace("_", " ").split()
    assert any(r["kind"] == "character" and r["rate"] == 60 for r in records), "the handshake was answered"
    assert all(r["tag"] is not None for r in records if r["kind"] in ("state", "group"))
    # And keys from it, at 30 fps over the frames' span.
    keys_path = tmp_path / "keys.json"
    result = breather("keys", str(live["take"]), "--fps", "30", "--out", str(keys_path))
    assert result.returncode == 0, result.stderr
    keys = json.loads(keys_path.read_text())["characters"][NAME]["keys"]
    span = max(r["tag"] or r["arrived"] for r in recorded) - min(r["tag"] or r["arrived"] for r in recorded)
    assert abs(len(keys) - span * 30) <= 2
