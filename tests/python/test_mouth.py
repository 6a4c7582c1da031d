"""The mouth: the viseme table, the track made from phones, the phones each engine gives, the
cache's mouth files, and a real sidecar's mouth track.

The unmarked tests need no TTS; the `tts` ones speak with espeak-ng and Piper, in worker
processes as the sidecar does, and print the figures (mouthing.py) they assert.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import soundfile
from mouthing import figures, pooled
from oscclient import OscClient, expect, group_reply

from breather.protocol import MOUTH_CHANNELS, MOUTH_RATE, VISEMES, TextOk
from breather.sidecar import mouth, piper_engine, piper_voices
from breather.sidecar.cache import RenderCache, mouth_path
from breather.sidecar.measure import measure
from breather.sidecar.piper_phones import sentence_phones
from breather.sidecar.tts import ESPEAK_ENGINE, SAMPLE_RATE, TTSWorker, VoiceSettings, espeak_phones
from breather.sidecar.visemes import (
    AA,
    CH,
    DD,
    FF,
    IH,
    JAW,
    KK,
    NN,
    OH,
    OU,
    PP,
    RR,
    SIL,
    SS,
    TH,
    E,
    is_known,
    viseme_of,
    visemes_of,
)

ROOT = Path(__file__).parent.parent.parent
LAZY_ENGINE = "breather.sidecar.engines:LazyVoiceEngines"
JOE = piper_voices.SHIPPED_ID


def passage_sentences() -> list[str]:
    text = (ROOT / "examples" / "passage.txt").read_text().replace("_", "")
    return [s.strip() for s in re.split(r"(?<=[.!?])\s+", text) if s.strip()]


# --- the table --------------------------------------------------------------------------------

def test_visemes_are_oculus_fifteen_in_order_each_with_a_jaw():
    assert VISEMES == ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")
    assert sorted(JAW) == list(range(15)) and all(0.0 <= v <= 1.0 for v in JAW.values())
    assert JAW[SIL] == JAW[PP] == 0.0 and 0.7 <= JAW[AA] <= 0.8
    assert JAW[AA] > JAW[E] >= JAW[OH] > JAW[IH] > JAW[OU] > max(JAW[v] for v in (FF, TH, DD, CH, SS, NN, RR))


@pytest.mark.parametrize(("phoneme", "shapes"), [
    ("p", (PP,)), ("b", (PP,)), ("m", (PP,)), ("f", (FF,)), ("v", (FF,)), ("θ", (TH,)), ("ð", (TH,)),
    ("t", (DD,)), ("d", (DD,)), ("ɾ", (DD,)), ("k", (KK,)), ("ɡ", (KK,)), ("ŋ", (KK,)), ("tʃ", (CH,)),
    ("dʒ", (CH,)), ("ʃ", (CH,)), ("ʒ", (CH,)), ("s", (SS,)), ("z", (SS,)), ("n", (NN,)), ("l", (NN,)),
    ("ɹ", (RR,)), ("r", (RR,)), ("ɚ", (RR,)), ("ɑː", (AA,)), ("æ", (AA,)), ("ʌ", (AA,)), ("ɛ", (E,)), ("ə", (E,)),
    ("iː", (IH,)), ("ɪ", (IH,)), ("ɔː", (OH,)), ("oʊ", (OH, OU)), ("uː", (OU,)), ("ʊ", (OU,)), ("w", (OU,)),
    ("eɪ", (E, IH)), ("aɪ", (AA, IH)), ("aʊ", (AA, OU)), ("ɔɪ", (OH, IH)), ("aɪə", (AA, IH, E)),
    ("ˈa", (AA,)), ("ˌe", (E,)), ("", (SIL,)), (",", (SIL,)), (".", (SIL,)), (" ", (SIL,)),
    ("ã", (AA,)), ("ɔ̃", (OH,)), ("ç", (CH,)), ("ʁ", (RR,)), ("y", (OU,)), ("ø", (OH,)), ("tʰ", (DD,)),
    ("a˥˩", (AA,)), ("ts", (SS,)),
])
def test_phonemes_read_as_their_visemes_without_stress_length_or_diacritics(phoneme, shapes):
    assert visemes_of(phoneme) == shapes
    assert viseme_of(phoneme) == shapes[0]


def test_an_unknown_letter_is_a_neutral_consonant_never_shut_or_wide():
    assert not is_known("☃") and visemes_of("☃") == (DD,)


def test_every_letter_of_the_shipped_piper_voice_has_a_shape():
    config = piper_voices.read_config(piper_voices.find_voice(JOE))
    letters = [s for s in config["phoneme_id_map"] if s not in "_^$" and (s.isalpha() or not s.isascii())]
    unknown = [s for s in letters if not is_known(s)]
    assert not unknown, f"no shape for {unknown}"


# --- the track --------------------------------------------------------------------------------

PHONES = [(0.10, 0.16, "h"), (0.16, 0.26, "ə"), (0.26, 0.31, "l"), (0.31, 0.48, "əʊ"), (0.48, 0.70, ""),
          (0.70, 0.74, "b"), (0.74, 0.76, "ɪ"), (0.76, 0.77, "t"), (0.77, 0.90, "ɑː"), (0.90, 0.95, "m")]


def runs(channel: np.ndarray) -> list[tuple[int, int, float]]:
    edges = np.flatnonzero(np.diff(channel)) + 1
    bounds = [0, *edges.tolist(), len(channel)]
    return [(a, b, float(channel[a])) for a, b in zip(bounds, bounds[1:], strict=False)]


def test_the_track_has_four_channels_at_the_mouth_rate_as_long_as_the_speech():
    assert MOUTH_CHANNELS == ("viseme", "visemeNext", "visemeBlend", "jaw") and MOUTH_RATE == 1000
    track = mouth.track(PHONES, 1.2345)
    assert track.dtype == np.float32 and track.shape == (1235, 4)
    assert mouth.track(PHONES, 0.0015).shape == (2, 4) and mouth.track([], 0.0).shape == (0, 4)
    assert mouth.samples_for(1.0) == 1000  # a duration of whole samples is not rounded up


def test_outside_speech_the_mouth_is_silent_and_shut():
    track = mouth.track(PHONES, 1.2)
    first_ramp, last_ramp = mouth.changes(mouth.shapes(PHONES, 1.2))[0], mouth.changes(mouth.shapes(PHONES, 1.2))[-1]
    before, after = track[:int(first_ramp[0] * MOUTH_RATE)], track[int(last_ramp[1] * MOUTH_RATE) + 1:]
    assert len(before) > 40 and len(after) > 200
    for part in (before, after):
        assert (part[:, mouth.VISEME] == SIL).all() and (part[:, mouth.WEIGHT] == 0).all()
        assert np.abs(part[:, mouth.JAW_CHANNEL]).max() == 0
    assert (mouth.track([], 0.5) == 0).all()


def test_a_track_of_one_shape_holds_it_without_a_blend():
    track = mouth.track([(0.0, 0.5, "a")], 0.5)
    assert (track[:, mouth.VISEME] == track[0, mouth.VISEME]).all() and track[0, mouth.VISEME] != SIL
    assert (track[:, mouth.WEIGHT] == 0).all() and (track[:, mouth.JAW_CHANNEL] > 0).all()


def test_lips_lead_and_blend_into_each_shape():
    track = mouth.track(PHONES, 1.2)
    # The blend into "h" (kk) is centred LIP_LEAD before it, its shape whole by the phone's start.
    ramp = np.flatnonzero(track[:120, mouth.WEIGHT] > 0)
    assert ramp.size and (ramp[0] + ramp[-1]) / 2 / MOUTH_RATE == pytest.approx(0.10 - mouth.LIP_LEAD, abs=0.002)
    assert track[100, mouth.VISEME] == KK and track[ramp[0], mouth.NEXT] == KK
    # Out of a lip contact there is no lead: the closure of "b" lasts its phone.
    assert (track[702:739, mouth.VISEME] == PP).all() and (track[702:739, mouth.WEIGHT] < 0.5).all()


def test_weighted_outputs_are_continuous_for_any_table():
    track = mouth.track(PHONES, 1.2)
    shortest = min(b - a for a, b in mouth.changes(mouth.shapes(PHONES, 1.2))) * MOUTH_RATE
    assert shortest >= mouth.RAMP_SHARE * mouth.MIN_SHAPE * MOUTH_RATE - 1e-6
    rng = np.random.default_rng(5)
    for _ in range(20):
        table = rng.random(15)
        out = (1 - track[:, 2]) * table[track[:, 0].astype(int)] + track[:, 2] * table[track[:, 1].astype(int)]
        # No step but a ramp's: the steepest smoothstep of the shortest ramp is 1.5 / its ms a ms.
        assert np.abs(np.diff(out)).max() <= 1.5 / shortest * 1.05
    assert np.abs(np.diff(track[:, mouth.JAW_CHANNEL])).max() < 0.05
    assert ((track[:, mouth.WEIGHT] >= 0) & (track[:, mouth.WEIGHT] <= 1)).all()


def test_no_shape_flickers_and_short_contacts_and_vowels_are_widened_not_lost():
    track = mouth.track(PHONES, 1.2)
    held = runs(track[:, mouth.VISEME])
    assert all(b - a >= mouth.MIN_SHAPE * MOUTH_RATE * 0.6 for a, b, _ in held[1:-1]), held
    shown = [v for _, _, v in held]
    assert PP in shown and IH in shown, "the 20 ms ɪ is widened, not dropped"
    assert shown.count(DD) == 0, "the 10 ms t goes to a neighbour"
    # Many tiny phones: no flicker, whatever they are.
    tiny = [(0.1 + 0.005 * i, 0.105 + 0.005 * i, "tks"[i % 3]) for i in range(60)]
    held = runs(mouth.track(tiny, 0.6)[:, mouth.VISEME])
    assert all(b - a >= mouth.MIN_SHAPE * MOUTH_RATE * 0.6 for a, b, _ in held[1:-1]), held


def test_the_jaw_follows_the_shapes_and_closes_for_lips():
    track = mouth.track(PHONES, 1.2)
    jaw = track[:, mouth.JAW_CHANNEL]
    assert jaw[705:730].max() == 0, "shut on b"
    assert jaw[770:900].max() > 0.6, "open on ɑː"
    assert jaw[540:650].max() == 0, "shut in a long pause"


# --- the engines' phones ----------------------------------------------------------------------

def test_espeak_phones_end_where_the_next_starts_and_the_last_at_the_end():
    marks = [(264, "h"), (1384, "ə"), (1384, "l"), (4000, ""), (5000, "p")]
    assert espeak_phones(marks, 6000) == [(264 / SAMPLE_RATE, 1384 / SAMPLE_RATE, "h"),
                                          (1384 / SAMPLE_RATE, 4000 / SAMPLE_RATE, "l"),
                                          (4000 / SAMPLE_RATE, 5000 / SAMPLE_RATE, ""),
                                          (5000 / SAMPLE_RATE, 6000 / SAMPLE_RATE, "p")]


ID_MAP = {"_": [0], "^": [1], "$": [2], " ": [3], ",": [8], "a": [14], "t": [32], "ʃ": [96], "ˈ": [120],
          "ː": [122], "m": [25], "ɪ": [74]}


def test_piper_phones_split_pads_carry_stress_forward_join_marks_and_affricates():
    # ^ _ ˈ _ m _ a _ ː _ ␠ _ t _ ʃ _ ɪ _ , _ $
    symbols = ["^", "_", "ˈ", "_", "m", "_", "a", "_", "ː", "_", " ", "_", "t", "_", "ʃ", "_", "ɪ", "_", ",", "_",
               "$"]
    frames = [5, 2, 1, 1, 6, 3, 9, 1, 4, 2, 2, 1, 3, 2, 4, 1, 5, 1, 8, 2, 7]
    ids = [ID_MAP[s][0] for s in symbols]
    phones = sentence_phones(ids, frames, ID_MAP, 256, 22050, offset=1000)
    assert phones is not None
    names = [name for _, _, name in phones]
    assert names == ["m", "aː", "tʃ", "ɪ", ","]
    hop = 256 / 22050
    # The silence before: BOS and half the first PAD (the odd frame to the left). The stress mark's
    # frames (its own and its pads' halves) go to "m"; each pad is split, the odd frame leftwards;
    # the space is a join, as a pad is.
    assert phones[0][0] == pytest.approx((1000 + 6 * 256) / 22050)
    stress, m, a, length = 1 + 1 + 1, 6 + 2, 1 + 9 + 1, 4 + (1 + 1 + 1)
    t, sh = 1 + 1 + 3 + 1, 1 + 4 + 1
    assert [round((e - s) / hop) for s, e, _ in phones] == [stress + m, a + length, t + sh, 5 + 1, 8 + 1]
    tiles = all(a[1] == pytest.approx(b[0]) for a, b in zip(phones, phones[1:], strict=False))
    assert tiles and phones[-1][1] == pytest.approx((1000 + (sum(frames) - 7 - 1) * 256) / 22050)


def test_piper_phones_refuse_ids_they_cannot_read():
    assert sentence_phones([1, 0, 999, 0, 2], [1, 1, 1, 1, 1], ID_MAP, 256, 22050) is None
    assert sentence_phones([1, 0, 2], [1, 1], ID_MAP, 256, 22050) is None


def test_a_graph_without_durations_is_not_refused():
    from onnx import TensorProto, helper

    graph = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    assert not piper_engine.add_durations_output(helper.make_model(graph))
    lone = helper.make_graph([helper.make_node("Ceil", ["x"], ["c"]), helper.make_node("Identity", ["c"], ["y"])],
                             "g", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                             [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    model = helper.make_model(lone)
    assert piper_engine.add_durations_output(model)
    assert model.graph.output[-1].name == piper_engine.DURATIONS_OUTPUT


# --- the cache --------------------------------------------------------------------------------

def test_the_mouth_file_is_committed_touched_pinned_and_evicted_with_its_speech(tmp_path):
    cache = RenderCache(tmp_path, max_bytes=3000)
    keys = [f"{n:064x}" for n in range(3)]
    for key in keys:
        temp, mouth_temp = cache.temp_path_for(key), cache.mouth_temp_path_for(key)
        temp.write_bytes(b"w" * 1000)
        mouth_temp.write_bytes(b"m" * 500)
        path = cache.commit(key, temp, pin="text" if key == keys[0] else None, mouth_temp=mouth_temp)
        assert mouth_path(path).read_bytes() == b"m" * 500
    # 4500 bytes over a bound of 3000: the oldest unpinned render goes, its mouth with it.
    assert not cache.path_for(keys[1]).exists() and not mouth_path(cache.path_for(keys[1])).exists()
    assert mouth_path(cache.path_for(keys[0])).exists() and mouth_path(cache.path_for(keys[2])).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"{keys[0]}.wav", f"{keys[0]}.mouth.wav", f"{keys[2]}.wav", f"{keys[2]}.mouth.wav"])
    assert RenderCache(tmp_path)._total == 3000  # a render's size counts both files
    # A render with no mouth leaves none from an earlier one under its key.
    temp = cache.temp_path_for(keys[2])
    temp.write_bytes(b"w")
    cache.commit(keys[2], temp)
    assert not mouth_path(cache.path_for(keys[2])).exists()


# --- real speech ------------------------------------------------------------------------------

def speak(engine: str, voice: str, texts: list[str], folder: Path) -> list[tuple[list, np.ndarray, str]]:
    """Each text rendered by a worker as the sidecar renders it: (phones, track, wav path)."""
    worker = TTSWorker(engine, start_timeout=60)
    said = []
    try:
        for i, text in enumerate(texts):
            path = str(folder / f"{i}.wav")
            phones = worker.render(text, path, VoiceSettings(voice=voice), 60)
            assert phones is not None, "the engine gave its phones"
            said.append((phones, mouth.track(phones, soundfile.info(path).duration), path))
    finally:
        worker.close()
    return said


def check_figures(name: str, said: list[tuple[list, np.ndarray, str]]) -> None:
    found = pooled([figures(phones, track, wav) for phones, track, wav in said])
    print(f"{name}: {found}")
    assert found["lip_phones"] >= 10 and found["vowel_parts"] >= 50
    assert found["closed"] >= 0.9, "the mouth is closed at the middle of /p b m/"
    assert found["vowels"] >= 0.8, "a vowel's middle shows its shape"
    assert found["jaw_r"] > 0, "the jaw opens with the sound"


@pytest.mark.tts
def test_espeak_gives_phones_and_its_mouth_fits_its_speech(tmp_path):
    said = speak(ESPEAK_ENGINE, "en", passage_sentences(), tmp_path)
    for phones, _, wav in said:
        duration = soundfile.info(wav).duration
        assert all(0 <= s < e <= duration + 1e-9 for s, e, _ in phones)
        assert all(a[1] <= b[0] + 1e-9 for a, b in zip(phones, phones[1:], strict=False))
        unknown = {name for _, _, name in phones if not is_known(name)}
        assert not unknown, f"espeak-ng phonemes with no shape: {unknown}"
    check_figures("espeak-ng", said)


@pytest.mark.tts
@pytest.mark.parametrize("engine, voice", [(ESPEAK_ENGINE, "en"), (LAZY_ENGINE, JOE)])
def test_a_worker_measures_what_it_wrote_as_the_sidecar_would(tmp_path, engine, voice):
    worker = TTSWorker(engine, start_timeout=60)
    try:
        for i, text in enumerate(["Hello there.", "A longer sentence, with a comma and more words."]):
            path = tmp_path / f"{i}.wav"
            spoken = worker.speak(text, str(path), VoiceSettings(voice=voice), 60)
            assert spoken.measurement == measure(path) and spoken.measurement.last_voiced > 0
    finally:
        worker.close()


@pytest.mark.tts
def test_espeak_phonemes_of_other_languages_have_shapes(tmp_path):
    texts = {"de": "Guten Morgen, wie geht es dir? Schön, dich zu sehen.", "fr": "Bonjour, je m'appelle Marie.",
             "es": "Buenos días, ¿cómo estás?", "ru": "Доброе утро, как дела?", "cmn": "你好，今天天气很好。",
             "ar": "صباح الخير", "hi": "नमस्ते, आप कैसे हैं?", "pl": "Dzień dobry, jak się masz?"}
    worker = TTSWorker(ESPEAK_ENGINE, start_timeout=60)
    unknown: dict[str, set[str]] = {}
    try:
        for lang, text in texts.items():
            phones = worker.render(text, str(tmp_path / f"{lang}.wav"), VoiceSettings(voice=lang), 60)
            assert phones
            missing = {name for _, _, name in phones if not is_known(name)}
            if missing:
                unknown[lang] = missing
    finally:
        worker.close()
    assert not unknown, f"phonemes read as the unknown shape: {unknown}"


@pytest.mark.tts
def test_piper_gives_phones_from_its_durations_and_its_mouth_fits_its_speech(tmp_path):
    said = speak(LAZY_ENGINE, JOE, passage_sentences(), tmp_path)
    for phones, _, wav in said:
        assert phones[-1][1] <= soundfile.info(wav).duration + 1e-9
    check_figures("Piper", said)


@pytest.mark.tts
def test_piper_durations_sum_to_each_sentence_exactly():
    engine = piper_engine.PiperEngine()
    voice = engine.load(JOE)
    assert voice.has_durations
    hop = voice.config.hop_length
    for text in ["Hello there.", "The lighthouse keeper woke before dawn. Then he made a pot of coffee!",
                 "Some mornings he wondered whether anyone still needed the light, at all?"]:
        voice.rng = np.random.default_rng(1)
        for chunk in voice.synthesize(text):
            assert voice.frames is not None and len(voice.frames) == len(chunk.phoneme_ids)
            assert sum(voice.frames) * hop == chunk.audio_int16_array.size
        voice.rng = None


@pytest.mark.tts
def test_piper_phones_offset_each_sentence_by_the_sound_before_it(tmp_path):
    engine = piper_engine.PiperEngine()
    text = "Mum bought a map. Bob, stop!"
    phones = engine.render(text, str(tmp_path / "a.wav"), 175.0, 1.0, JOE, 3)
    first = engine.render("Mum bought a map.", str(tmp_path / "b.wav"), 175.0, 1.0, JOE, 3)
    assert phones is not None and first is not None
    names = [n for _, _, n in phones]
    assert names[:len(first)] == [n for _, _, n in first] and "b" in names[len(first):]
    assert phones[len(first)][0] >= first[-1][1] - 1e-9
    assert phones[-1][1] <= soundfile.info(str(tmp_path / "a.wav")).duration + 1e-9


@pytest.mark.tts
def test_espeak_sound_is_byte_identical_with_phoneme_events(tmp_path):
    """The same texts, in the same order, from espeak-ng with and without its phoneme events."""
    texts = ["Hello there, how are you today?", "Peter Piper picked a peck of pickled peppers.",
             *passage_sentences()[:2]]
    sounds = {}
    for engine in (ESPEAK_ENGINE, "fake_engines:PlainEspeakEngine"):
        worker = TTSWorker(engine, start_timeout=60)
        try:
            phones = [worker.render(t, str(tmp_path / f"{i}.wav"), VoiceSettings(voice="en"), 60)
                      for i, t in enumerate(texts)]
            sounds[engine] = [(tmp_path / f"{i}.wav").read_bytes() for i in range(len(texts))]
        finally:
            worker.close()
        assert all(p is None for p in phones) == (engine != ESPEAK_ENGINE)
    assert sounds[ESPEAK_ENGINE] == sounds["fake_engines:PlainEspeakEngine"]


@pytest.mark.tts
def test_piper_sound_is_byte_identical_with_its_durations_output(tmp_path, monkeypatch):
    text = "Hello there, how are you today? Peter Piper picked a peck."
    plain_engine = None
    with monkeypatch.context() as patched:
        patched.setattr(piper_engine, "add_durations_output", lambda model: False)
        patched.setenv("XDG_CACHE_HOME", str(tmp_path / "plain"))  # its graph kept apart from the others
        plain_engine = piper_engine.PiperEngine()
        assert plain_engine.render(text, str(tmp_path / "plain.wav"), 175.0, 1.0, JOE, 7) is None
    assert piper_engine.PiperEngine().render(text, str(tmp_path / "phones.wav"), 175.0, 1.0, JOE, 7)
    assert (tmp_path / "plain.wav").read_bytes() == (tmp_path / "phones.wav").read_bytes()


@pytest.mark.tts
@pytest.mark.parametrize("voice", ["en", JOE])
def test_a_sidecar_answers_a_group_with_its_mouth_track(sidecar_factory, voice):
    car = sidecar_factory("--tts-workers", "1", "--tts-timeout", "30")
    client = OscClient(car.port)
    try:
        expect(TextOk, client.load_text("t", b"Peter picked a map, and then he went home."))
        reply = group_reply(client.group("t", 0, voice=voice, timeout=60))
    finally:
        client.close()
    assert reply.status == "ok" and reply.mouth == str(mouth_path(Path(reply.path)))
    info, speech = soundfile.info(reply.mouth), soundfile.info(reply.path)
    assert info.channels == 4 and info.samplerate == MOUTH_RATE and info.subtype == "FLOAT"
    assert info.frames == math.ceil(round(speech.duration * MOUTH_RATE, 6))
    data, _ = soundfile.read(reply.mouth, dtype="float32")
    assert set(np.unique(data[:, 0])) <= set(range(15)) and PP in data[:, 0]
