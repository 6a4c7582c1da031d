"""End to end: a crowd of 16 characters on one real scsynth, speaking different texts at once.

Each is mirrored at 60 Hz (time-tagged frames) to this process, an independent receiver
(crowd.py). Nothing may be lost, late or held: every character's frame counters come
without a gap, no breath starts before its group is back, none is held, and every text's
words are spoken once, in order. Needs a JACK server: ``make test`` runs pytest inside
tests/harness/with-jack.sh. The benchmark of larger crowds is tests/bench_crowd.py.
"""

from __future__ import annotations

import pytest
from crowd import RATE, CrowdRun, crowd_texts, run_crowd

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts]

CHARACTERS = 16
WORDS = 24  # each text: about ten seconds of speech, two or three breath groups


@pytest.fixture(scope="module")
def crowd() -> CrowdRun:
    return run_crowd(crowd_texts(CHARACTERS, WORDS), limit=60, timeout=150)


def test_every_character_finished(crowd):
    assert crowd.seconds > 0, crowd.output[-3000:]
    assert len(crowd.counts) == CHARACTERS, crowd.output[-3000:]
    assert all(c["groups"] >= 2 for c in crowd.counts.values()), crowd.counts
    assert "speaking true" not in crowd.output


def test_no_frame_is_lost(crowd):
    assert sorted(crowd.characters) == sorted(f"c{i}" for i in range(CHARACTERS))
    for name, character in crowd.characters.items():
        assert len(character.counters) >= RATE * crowd.seconds * 0.9, f"{name}: frames all along"
        assert character.lost == 0, f"{name}: {character.lost} frames missing between its counters"
        assert character.untagged == 0, f"{name}: every frame in a time-tagged bundle"
    print(f"{CHARACTERS} characters, {sum(len(c.counters) for c in crowd.characters.values())} frames over "
          f"{crowd.seconds:.1f} s; sclang {crowd.sclang_cpu / crowd.seconds:.0%} of a core, "
          f"scsynth {crowd.server_cpu / crowd.seconds:.0%}; {crowd.sclang_drops} datagrams dropped at sclang; "
          f"{crowd.line('SIDECAR') and crowd.line('SIDECAR').group(1)}")


def test_no_group_is_late_and_no_breath_is_held(crowd):
    assert crowd.late_groups == 0, {n: c["late"] for n, c in crowd.counts.items() if c["late"]}
    assert crowd.holds == 0, "no hold among the state events"
    assert all(c["holds"] == 0 for c in crowd.counts.values()), "and none counted by sclang"


def test_every_word_is_spoken_once(crowd):
    assert crowd.misspoken() == []
