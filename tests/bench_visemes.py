"""Benchmark: how well the mouth track fits the speech it goes with, for both voices.

Renders the breath groups of a passage (examples/passage.txt by default, placed as the sidecar
places them) with espeak-ng and with the shipped Piper voice, each in a TTS worker as the sidecar
does, makes each group's mouth track (breather.sidecar.mouth) and prints, per voice
(tests/python/mouthing.py says how each is measured):
- closed: the share of /p b m/ phones at whose middle the mouth is closed (viseme PP or jaw < 0.15),
- vowels: the share of vowel parts at whose middle the viseme is that vowel's,
- the same for the shape that weighs most (``*_dominant``),
- jaw r: the correlation of the jaw with the speech's envelope (10 ms RMS), at lag 0 and at the
  best lag (jaw ahead) within 100 ms,
- for Piper: the sentences whose phoneme durations sum exactly to their sound (frames x hop =
  samples), of all,
- the time to make a track, per second of speech.
No audio server is needed.
Run: .venv/bin/python tests/bench_visemes.py [TEXT_FILE]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import soundfile

sys.path.insert(0, str(Path(__file__).parent / "python"))
from mouthing import figures, pooled  # noqa: E402

from breather.sidecar import mouth, piper_engine, piper_voices  # noqa: E402
from breather.sidecar.groups import breath_groups  # noqa: E402
from breather.sidecar.tts import TTSWorker, VoiceSettings  # noqa: E402

ROOT = Path(__file__).parent.parent
ENGINE = "breather.sidecar.engines:LazyVoiceEngines"
VOICES = {"espeak-ng": "en", "Piper": piper_voices.SHIPPED_ID}


def piper_sums(texts: list[str]) -> tuple[int, int]:
    """(sentences whose frames x hop are their samples exactly, sentences)."""
    voice = piper_engine.PiperEngine().load(piper_voices.SHIPPED_ID)
    exact = total = 0
    for text in texts:
        voice.rng = np.random.default_rng(1)
        for chunk in voice.synthesize(text):
            total += 1
            frames = voice.frames
            exact += frames is not None and sum(frames) * voice.config.hop_length == chunk.audio_int16_array.size
    voice.rng = None
    return exact, total


def main() -> None:
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "examples" / "passage.txt"
    texts = [g.spoken for g in breath_groups(source.read_text()) if g.spoken.strip()]
    print(f"{len(texts)} breath groups of {source.name}")
    worker = TTSWorker(ENGINE, start_timeout=60)
    try:
        with tempfile.TemporaryDirectory() as folder:
            for name, voice in VOICES.items():
                results, making, speech = [], 0.0, 0.0
                for i, text in enumerate(texts):
                    wav = str(Path(folder) / f"{name}-{i}.wav")
                    phones = worker.render(text, wav, VoiceSettings(voice=voice), 120)
                    if phones is None:
                        print(f"{name}: no phones")
                        break
                    duration = soundfile.info(wav).duration
                    started = time.perf_counter()
                    track = mouth.track(phones, duration)
                    making += time.perf_counter() - started
                    speech += duration
                    results.append(figures(phones, track, wav))
                if not results:
                    continue
                f = pooled(results)
                print(f"{name:9s} closed {f['closed']:.1%} of {f['lip_phones']} /p b m/ (dominant "
                      f"{f['closed_dominant']:.1%}); vowels {f['vowels']:.1%} of {f['vowel_parts']} (dominant "
                      f"{f['vowels_dominant']:.1%}); jaw r {f['jaw_r']:.3f} at 0 ms, {f['jaw_r_best']:.3f} at "
                      f"{f['jaw_lag'] * 1000:.0f} ms ahead; a track takes {making / speech * 1000:.2f} ms a second "
                      f"of speech")
    finally:
        worker.close()
    exact, total = piper_sums(texts)
    print(f"Piper     durations sum exactly to the sound in {exact} of {total} sentences")


if __name__ == "__main__":
    main()
