"""Unit tests of the sidecar's parts: the cache, the measurement, the texts and inbox, the TTS pool, the log."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
import time
import tracemalloc

import numpy as np
import pytest
import soundfile
from hypothesis import given, settings
from hypothesis import strategies as st

from breather.protocol import ErrorCode, RequestError
from breather.sidecar import measure as measure_module
from breather.sidecar.cache import RenderCache, default_cache_dir, render_key
from breather.sidecar.measure import measure
from breather.sidecar.speech import SpeechRenderer
from breather.sidecar.texts import CHECKPOINT_CHARS, HeldText, Inbox, TextStore
from breather.sidecar.tts import TTSError, TTSPool, VoiceSettings, estimate_duration


def write_wav(path, silence_before: int, voiced: int, silence_after: int, rate: int = 22050):
    tone = 0.5 * np.sin(np.arange(voiced) * 0.3)
    tone[0] = 0.5  # the first and last voiced samples are loud enough for sure
    tone[-1] = -0.5
    soundfile.write(str(path), np.concatenate([np.zeros(silence_before), tone, np.zeros(silence_after)]), rate,
                    subtype="PCM_16")


def test_measure_finds_the_first_and_last_voiced_samples(tmp_path):
    path = tmp_path / "a.wav"
    write_wav(path, 1000, 5000, 3000)
    m = measure(path)
    assert (m.first_voiced, m.last_voiced, m.frames, m.sample_rate) == (1000, 5999, 9000, 22050)
    assert m.speech_start == pytest.approx(1000 / 22050) and m.speech_end == pytest.approx(6000 / 22050)
    assert m.duration == pytest.approx(9000 / 22050)


def test_measure_of_silence_and_of_an_empty_file(tmp_path):
    soundfile.write(str(tmp_path / "s.wav"), np.zeros(100), 22050)
    soundfile.write(str(tmp_path / "e.wav"), np.zeros(0), 22050)
    for name in ("s.wav", "e.wav"):
        m = measure(tmp_path / name)
        assert m.speech_start == m.speech_end == 0.0


@pytest.mark.parametrize("threshold_db", [-40.0, -20.0, -90.3, -6.02])
def test_a_16_bit_file_is_measured_as_its_floats_would_be(tmp_path, threshold_db):
    # The integer path and the float path find the same samples, at the threshold's edge too.
    rng = np.random.default_rng(3)
    edge = round(10 ** (threshold_db / 20) * 32768)
    samples = np.zeros((5000, 2), np.int16)
    samples[1000:4000] = rng.integers(-edge - 2, edge + 3, size=(3000, 2))
    samples[700, 1], samples[4500, 0] = -32768, 32767
    soundfile.write(str(tmp_path / "i.wav"), samples, 22050, subtype="PCM_16")
    soundfile.write(str(tmp_path / "f.wav"), samples.astype(np.float32) / 32768, 22050, subtype="FLOAT")
    assert soundfile.info(str(tmp_path / "f.wav")).subtype == "FLOAT"
    as_int, as_float = measure(tmp_path / "i.wav", threshold_db), measure(tmp_path / "f.wav", threshold_db)
    assert as_int == as_float
    assert (as_int.first_voiced, as_int.last_voiced) == (700, 4500)
    # Magnitudes rising to the edge and falling from it: a threshold one off moves first or last.
    quiet = np.zeros((5000, 1), np.int16)
    quiet[1000:1004, 0] = [edge - 2, -(edge - 1), edge, edge + 1]
    quiet[3997:4001, 0] = [edge + 1, -edge, edge - 1, -(edge - 2)]
    soundfile.write(str(tmp_path / "q.wav"), quiet, 22050, subtype="PCM_16")
    soundfile.write(str(tmp_path / "qf.wav"), quiet.astype(np.float32) / 32768, 22050, subtype="FLOAT")
    assert measure(tmp_path / "q.wav", threshold_db) == measure(tmp_path / "qf.wav", threshold_db)


@pytest.mark.parametrize("channels", [1, 2])
def test_a_worker_measures_a_16_bit_file_as_the_sidecar_would(tmp_path, channels):
    # measure_wav (no numpy, for the TTS workers) against measure, at the threshold's edge and
    # with voiced samples near both ends, in the middle only, and none.
    edge = measure_module.voiced_int16()
    cases = {"edges": [(3, edge), (4000, -edge), (2, edge - 1)], "middle": [(1500, edge + 5), (2600, -32768)],
             "none": [(100, edge - 1), (200, -(edge - 1))], "first-and-last": [(0, 32767), (4999, -edge)]}
    for name, voiced in cases.items():
        samples = np.zeros((5000, channels), np.int16)
        for at, value in voiced:
            samples[at, channels - 1] = value
        path = tmp_path / f"{name}-{channels}.wav"
        soundfile.write(str(path), samples, 22050, subtype="PCM_16")
        assert measure_module.measure_wav(path) == measure(path), name
    soundfile.write(str(tmp_path / "empty.wav"), np.zeros((0, channels), np.int16), 22050, subtype="PCM_16")
    assert measure_module.measure_wav(tmp_path / "empty.wav") == measure(tmp_path / "empty.wav")
    soundfile.write(str(tmp_path / "float.wav"), np.zeros((10, channels), np.float32), 22050, subtype="FLOAT")
    assert measure_module.measure_wav(tmp_path / "float.wav") is None
    (tmp_path / "broken.wav").write_bytes(b"RIFF")
    assert measure_module.measure_wav(tmp_path / "broken.wav") is None


def test_cache_is_private_bounded_and_evicts_the_oldest(tmp_path):
    cache = RenderCache(tmp_path / "c", max_bytes=25_000)
    assert stat.S_IMODE(os.stat(cache.directory).st_mode) == 0o700
    keys = [render_key(text=str(i)) for i in range(4)]
    for i, key in enumerate(keys):
        temp = cache.temp_path_for(key)
        temp.write_bytes(b"x" * 10_000)
        path = cache.commit(key, temp)
        assert path.parent == cache.directory
        os.utime(path, ns=(i * 10**9, i * 10**9))  # distinct ages, oldest first
    present = [cache.lookup(k) is not None for k in keys]
    assert present == [False, False, True, True]


def test_cache_refuses_keys_that_are_not_hashes(tmp_path):
    cache = RenderCache(tmp_path / "c")
    for bad in ["../../etc/passwd", "", "A" * 64, "0" * 63]:
        with pytest.raises(ValueError):
            cache.path_for(bad)


def test_render_keys_depend_on_every_field():
    base = {"text": "hi", "rate": 175.0, "volume": 1.0, "voice": "", "engine": "e"}
    keys = {render_key(**base)} | {render_key(**{**base, k: v}) for k, v in
                                   [("text", "ho"), ("rate", 176.0), ("volume", 0.5), ("voice", "x"), ("engine", "f")]}
    assert len(keys) == 6


def test_byte_and_character_offsets():
    held = HeldText.from_bytes("aé😀b".encode())
    assert [held.byte_offset(i) for i in range(5)] == [0, 1, 3, 7, 8]
    assert [held.char_offset(b) for b in (0, 1, 3, 7, 8)] == [0, 1, 2, 3, 4]
    for inside in (2, 4, 5, 6):
        with pytest.raises(RequestError, match=f"byte offset {inside} falls inside") as error:
            held.char_offset(inside)
        assert error.value.code == ErrorCode.BAD_OFFSET


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet=st.sampled_from("a é😀\u0800\n."), max_size=3 * CHECKPOINT_CHARS))
def test_offsets_agree_with_encoding_every_character(text):
    """The sparse table gives what a table of every character would."""
    held = HeldText.from_bytes(text.encode())
    every = [0]
    for char in text:
        every.append(every[-1] + len(char.encode()))
    assert [held.byte_offset(i) for i in range(len(text) + 1)] == every
    assert [held.char_offset(b) for b in every] == list(range(len(text) + 1))


def test_texts_that_are_not_utf8_or_hold_a_nul_are_refused():
    for data in (b"caf\xe9", "naïve".encode()[:3], b"a\0b"):
        with pytest.raises(RequestError) as error:
            HeldText.from_bytes(data)
        assert error.value.code == ErrorCode.BAD_TEXT


def test_the_store_keeps_the_most_recent_texts_and_says_which_left():
    released: list[str] = []
    store = TextStore(max_texts=2, on_release=released.append)
    for name in "abc":
        store.put(name, HeldText.from_bytes(b"x"))
    store.get("b")
    store.get("c")
    with pytest.raises(RequestError) as error:
        store.get("a")
    assert error.value.code == ErrorCode.UNKNOWN_TEXT
    store.put("b", HeldText.from_bytes(b"y"))  # replaced
    assert store.forget("c") and not store.forget("c")
    assert released == ["a", "b", "c"]


def test_the_store_is_bounded_by_the_bytes_it_holds():
    released: list[str] = []
    one = HeldText.from_bytes("é".encode() * 100_000)
    store = TextStore(max_bytes=int(2.5 * one.held_bytes), on_release=released.append)
    for name in "abcd":
        store.put(name, HeldText.from_bytes("é".encode() * 100_000))
    assert released == ["a", "b"] and store.held_bytes() <= store.max_bytes
    store.put("huge", HeldText.from_bytes("é".encode() * 1_000_000))
    store.get("huge")  # the newest text stays, even over the bound
    assert released == ["a", "b", "c", "d"]


def large_non_ascii_text(size: int) -> bytes:
    line = "Le café était naïve_ et très calme 😀. Übermäßig schön, sagte Zoë. "
    return (line * (size // len(line.encode()) + 1)).encode()[:size].decode("utf-8", "ignore").encode()


def test_a_large_non_ascii_text_takes_what_the_store_counts_and_little_more_than_itself():
    data = large_non_ascii_text(4_000_000)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        held = HeldText.from_bytes(data)
        for offset in range(0, len(held.text), 9973):  # conversions need no more memory
            held.char_offset(held.byte_offset(offset))
        taken = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert taken < 6 * len(data), f"{taken / len(data):.1f} bytes per byte of text"
    assert held.held_bytes == pytest.approx(taken, rel=0.05), "the store counts what the text really takes"


def test_a_built_index_is_counted_as_it_really_takes():
    data = large_non_ascii_text(300_000)
    warm = HeldText.from_bytes(data)
    warm.index((".", "_"), "en")  # the syllable counts of its words are cached now, for all texts
    held = HeldText.from_bytes(data)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        held.index((".", "_"), "en")
        taken = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    own = sys.getsizeof(held.text)
    assert held.held_bytes - own == pytest.approx(taken, rel=0.2)


def test_the_inbox_is_private_and_takes_files_once(tmp_path):
    folder = tmp_path / "inbox"
    inbox = Inbox(folder)
    try:
        assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700 and inbox.path == str(folder.resolve())
        (folder / "t.txt").write_bytes(b"hello")
        assert inbox.take("t.txt", 5) == b"hello"
        assert not (folder / "t.txt").exists()
        with pytest.raises(RequestError) as error:
            inbox.take("t.txt", 5)
        assert error.value.code == ErrorCode.BAD_TEXT
        for bad in ["", ".", "..", "../t.txt", "a/b", ".hidden", "x\0y", "x" * 256]:
            with pytest.raises(RequestError) as error:
                inbox.take(bad, 1)
            assert error.value.code == ErrorCode.BAD_REQUEST
    finally:
        inbox.close()


def test_an_inbox_others_may_enter_is_refused_and_left_alone(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o755)
    with pytest.raises(PermissionError, match="mode 0700"):
        Inbox(shared)
    assert stat.S_IMODE(shared.stat().st_mode) == 0o755


def test_an_inbox_given_as_a_link_is_its_folder(tmp_path):
    (tmp_path / "real").mkdir(mode=0o700)
    (tmp_path / "link").symlink_to(tmp_path / "real")
    inbox = Inbox(tmp_path / "link")  # a link given as the folder is resolved first
    assert inbox.path == str((tmp_path / "real").resolve())
    inbox.close()


def test_pinned_renders_are_not_evicted_until_released(tmp_path):
    cache = RenderCache(tmp_path / "c", max_bytes=25_000)
    keys = [render_key(text=str(i)) for i in range(4)]
    paths = []
    for i, key in enumerate(keys):
        temp = cache.temp_path_for(key)
        temp.write_bytes(b"x" * 10_000)
        paths.append(cache.commit(key, temp, pin="text"))
        os.utime(paths[-1], ns=(i * 10**9, i * 10**9))  # distinct ages, oldest first
    assert all(p.exists() for p in paths), "pinned files stay, over the bound"
    assert cache.pinned() == {str(p) for p in paths}
    assert cache.lookup(keys[0], pin="other") == paths[0]  # the oldest, used by another text too
    os.utime(paths[0], ns=(0, 0))
    assert cache.unpin("text"), "over the bound once released"
    assert cache.pinned() == {str(paths[0])}
    cache.evict()
    assert [p.exists() for p in paths] == [True, False, False, True]  # pinned, evicted, evicted, newest
    assert not cache.unpin("never-pinned")


def test_the_default_cache_is_in_the_users_cache_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "breather" / "renders"


def test_the_sidecar_log_is_rotated_private_and_keeps_taking_stderr(tmp_path):
    """In a process of its own: the log takes over that process's stderr."""
    script = f"""
import logging, sys
import breather.sidecar.service as service
service.LOG_BYTES = 2000
service.start_log(__import__("pathlib").Path({str(tmp_path / "logs" / "s.log")!r}), private_folder=True)
for i in range(100):
    logging.getLogger("t").info("line %d of the log, long enough to fill it soon", i)
print("written to stderr after the rollovers", file=sys.stderr, flush=True)
"""
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    folder = tmp_path / "logs"
    assert sorted(p.name for p in folder.iterdir()) == ["s.log", "s.log.1", "s.log.2", "s.log.3"]
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in folder.iterdir())
    assert "written to stderr after the rollovers" in (folder / "s.log").read_text()
    assert "line 99 " in (folder / "s.log").read_text()


def test_voice_settings_are_checked():
    VoiceSettings().check()
    for bad in [VoiceSettings(rate=10), VoiceSettings(volume=2), VoiceSettings(voice="a b"),
                VoiceSettings(voice="x;y")]:
        with pytest.raises(ValueError):
            bad.check()


def test_estimates_scale_with_syllables_and_rate():
    assert estimate_duration(10) == pytest.approx(2 * estimate_duration(5))
    assert estimate_duration(10, 350) == pytest.approx(estimate_duration(10) / 2)


@pytest.fixture
def scripted_pool():
    pool = TTSPool(2, "fake_engines:ScriptedEngine", timeout=1.0)
    yield pool
    pool.close()


def test_a_hung_render_is_cut_off_and_its_worker_replaced(scripted_pool, tmp_path):
    started = time.monotonic()
    with pytest.raises(TTSError, match="did not answer"):
        scripted_pool.render("HANG", str(tmp_path / "h.wav"), VoiceSettings())
    assert time.monotonic() - started < 3
    for i in range(4):  # both slots serve again, one of them by a new worker
        scripted_pool.render("fine", str(tmp_path / f"{i}.wav"), VoiceSettings())
        assert (tmp_path / f"{i}.wav").exists()


def test_a_stuck_render_does_not_block_others(scripted_pool, tmp_path):
    hung = threading.Thread(target=lambda: pytest.raises(TTSError, scripted_pool.render, "HANG",
                                                         str(tmp_path / "h.wav"), VoiceSettings()))
    hung.start()
    time.sleep(0.1)
    started = time.monotonic()
    scripted_pool.render("fine", str(tmp_path / "ok.wav"), VoiceSettings())
    assert time.monotonic() - started < 0.9, "the other worker answered while one hung"
    hung.join()


def test_engine_errors_and_unknown_voices_keep_the_worker(scripted_pool, tmp_path):
    with pytest.raises(TTSError, match="scripted failure"):
        scripted_pool.render("FAIL", str(tmp_path / "f.wav"), VoiceSettings())
    with pytest.raises(TTSError, match="unknown voice"):
        scripted_pool.render("x", str(tmp_path / "v.wav"), VoiceSettings(voice="nobody"))
    scripted_pool.render("x", str(tmp_path / "x.wav"), VoiceSettings(voice="fake/one"))


def test_concurrent_requests_for_one_text_render_once(tmp_path):
    pool = TTSPool(2, "fake_engines:ScriptedEngine", timeout=5.0)
    renderer = SpeechRenderer(RenderCache(tmp_path / "c"), pool)
    results = []
    threads = [threading.Thread(target=lambda: results.append(renderer.render("same words", 2, VoiceSettings())))
               for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    pool.close()
    assert len({r.path for r in results}) == 1 and all(r.status == "ok" for r in results)
    assert len(list((tmp_path / "c").iterdir())) == 1, "one file, no temporary left behind"


@pytest.mark.tts
def test_real_tts_renders_are_measured(tmp_path):
    pool = TTSPool(1)
    renderer = SpeechRenderer(RenderCache(tmp_path / "c"), pool)
    try:
        short = renderer.render("Hello.", 2, VoiceSettings())
        long = renderer.render("Hello there, I was wondering whether you could help me.", 15, VoiceSettings())
        slow = renderer.render("Hello there, I was wondering whether you could help me.", 15, VoiceSettings(rate=100))
        empty = renderer.render(" ", 0, VoiceSettings())
    finally:
        pool.close()
    assert short.status == long.status == slow.status == "ok"
    assert 0 < short.speech_start < short.speech_end <= short.duration
    assert long.speech_end - long.speech_start > short.speech_end - short.speech_start
    assert slow.speech_end - slow.speech_start > 1.4 * (long.speech_end - long.speech_start)
    assert empty.status == "empty" and empty.path == ""
    # The estimate used when TTS fails is near what espeak-ng really takes.
    assert long.speech_end - long.speech_start == pytest.approx(estimate_duration(15), rel=0.35)


@pytest.mark.tts
def test_the_engine_writes_the_bytes_soundfile_would(tmp_path):
    """16-bit mono WAV at SAMPLE_RATE, byte for byte as soundfile writes the same samples (it
    did until the worker wrote them with the standard library's wave): cached files and the
    renders made from them stay the same."""
    from breather.sidecar.tts import SAMPLE_RATE, Pyttsx3Engine

    path, again = tmp_path / "hello.wav", tmp_path / "again.wav"
    Pyttsx3Engine().render("Hello there, this is a test.", str(path), 175, 1.0, "")
    samples, rate = soundfile.read(str(path), dtype="int16")
    assert rate == SAMPLE_RATE and samples.ndim == 1 and samples.size > 0
    soundfile.write(str(again), samples, SAMPLE_RATE, subtype="PCM_16", format="WAV")
    assert path.read_bytes() == again.read_bytes()
