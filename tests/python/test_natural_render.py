"""The natural breathing of real offline renders: seeds, levels, air debt, presets, recordings.

Each render here is a real `breather render` (sclang, scsynth in NRT mode, the sidecar with
espeak-ng, and the neural Piper voice where it says) of the demo passage, and the figures are
those of the take's NAME-stats.json:

- the same seed gives the same take, byte for byte; another seed another take;
- amplitudeBreathingSound moves the breaths in dB steps (half of it: -6 dB against the speech);
- the lung stays within the 35-60 % VC band (-maxDebt..maxOnset around the rest level) in
  the natural styles, and never below rest in the paper's;
- every preset moves the figures the way BreathParams' help says it does;
- a folder of the user's own recordings, at other sample rates and levels, is brought to the
  same loudness: the breaths sit as far below the speech as with the default set.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
import soundfile
from commands import breather

from breather import protocol

PASSAGE = Path(__file__).parents[2] / "examples" / "passage.txt"


def render(out: Path, *options: str, name: str = "passage") -> dict:
    """Render the passage into `out` with the options; the take's statistics."""
    out.mkdir(parents=True, exist_ok=True)
    result = breather("render", str(PASSAGE), "--out", str(out), *options)
    assert result.returncode == 0, result.stderr + result.stdout
    figures: dict = json.loads((out / f"{name}-stats.json").read_text())
    return figures


@pytest.fixture(scope="module")
def default_take(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("default")
    return out, render(out)


def lung(out: Path) -> np.ndarray:
    with open(out / "passage-frames.csv", newline="") as file:
        return np.array([float(row["lung"]) for row in csv.DictReader(file)])


@pytest.mark.sclang
@pytest.mark.tts
def test_the_same_seed_gives_the_same_take_and_another_seed_another(default_take, tmp_path):
    out, _ = default_take
    render(tmp_path / "again", "--seed", "1")
    render(tmp_path / "other", "--seed", "2")
    same = (tmp_path / "again" / "passage.wav").read_bytes() == (out / "passage.wav").read_bytes()
    assert same, "the default seed is 1, and a seed's take is repeatable"
    assert (tmp_path / "again" / "passage-frames.csv").read_text() == (out / "passage-frames.csv").read_text()
    assert (tmp_path / "other" / "passage.wav").read_bytes() != (out / "passage.wav").read_bytes()


@pytest.mark.sclang
@pytest.mark.tts
@pytest.mark.parametrize("voice", ["", "en-us", protocol.NEURAL_VOICE])
def test_the_breaths_sit_as_far_below_the_speech_whichever_voice_speaks(default_take, tmp_path, facts, voice):
    """The default voice, espeak-ng's and the neural one: breaths within 2 dB of BreathPlanner's target."""
    figures = default_take[1] if not voice else render(tmp_path / "voice", "--voice", voice)
    assert figures["spoken_by"] == protocol.spoken_by(voice)
    assert figures["breath_to_speech_db"] == pytest.approx(facts["breathBelowSpeech"], abs=2.0)


@pytest.mark.parametrize("seed", ["-1", "2147483648", "one"])
def test_a_bad_seed_is_refused(seed, tmp_path):
    result = breather("render", str(PASSAGE), "--out", str(tmp_path), "--seed", seed)
    assert result.returncode == 2
    assert "--seed" in result.stderr


@pytest.mark.sclang
@pytest.mark.tts
def test_breath_sound_amplitude_moves_the_breaths_in_db_steps(default_take, tmp_path):
    _, base = default_take
    half = render(tmp_path / "half", "--set", "amplitudeBreathingSound=0.25")
    # Equation 1 scales both breath amplitudes by amplitudeBreathingSound: half is -6 dB.
    assert half["breath_to_speech_db"] - base["breath_to_speech_db"] == pytest.approx(-6.0, abs=1.0)


@pytest.mark.sclang
@pytest.mark.tts
def test_the_lung_keeps_within_the_speaking_range(default_take, tmp_path, facts):
    # BreathPlanner.maxOnset and maxDebt: the lung signal is VC above the rest level (40 % VC).
    out, _ = default_take
    natural = lung(out)
    assert natural.min() >= -facts["maxDebt"] - 1e-4, "never below 35 % VC"
    assert natural.max() <= facts["maxOnset"] + 1e-4, "never above 60 % VC"
    render(tmp_path / "paper", "--style", "paper")
    assert lung(tmp_path / "paper").min() >= -1e-4, "the paper's lung comes back to rest, never below"


PARAMS_HELP = Path(__file__).parents[2] / "sc" / "Breather" / "HelpSource" / "Classes" / "BreathParams.schelp"


def help_presets(help_text: str) -> list[str]:
    """The presets of the table in BreathParams' help, by their rows ("## \\name || ...")."""
    return re.findall(r"^## \\(\w+) \|\|", help_text, flags=re.MULTILINE)


# The directions BreathParams.schelp gives for each preset, against the neutral take.
PRESET_DIRECTIONS = {
    "calm": {"cycle_mean_s": +1, "breath_to_speech_db": -1},
    "anxious": {"cycle_mean_s": -1, "breath_to_speech_db": +1},
    "elderly": {"cycle_mean_s": -1},
    "asthmatic": {"cycle_mean_s": -1, "inspiration_share": +1},
    "loud": {"cycle_mean_s": -1, "breath_to_speech_db": +1},
    "tired": {"cycle_mean_s": +1, "breath_to_speech_db": +1},
    "trained": {"cycle_mean_s": +1, "breath_to_speech_db": -1},
}


@pytest.mark.sclang
@pytest.mark.tts
@pytest.mark.parametrize("preset", sorted(PRESET_DIRECTIONS))
def test_each_preset_moves_the_figures_the_way_its_help_says(preset, default_take, tmp_path):
    _, neutral = default_take
    figures = render(tmp_path, "--preset", preset)
    for key, sign in PRESET_DIRECTIONS[preset].items():
        change = figures[key] - neutral[key]
        expected = "up" if sign > 0 else "down"
        assert change * sign > 0, f"{preset}: {key} {neutral[key]} -> {figures[key]}, expected {expected}"


def test_the_presets_help_names_each_direction():
    help_text = PARAMS_HELP.read_text()
    assert set(help_presets(help_text)) == {"neutral", *PRESET_DIRECTIONS}, "a preset of the help has no direction here"
    for preset, directions in PRESET_DIRECTIONS.items():
        line = next(line for line in help_text.splitlines() if line.startswith(f"## \\{preset} ||"))
        for key in directions:
            assert key in line, f"the help of {preset} does not say how it moves {key}"


def write_take(path: Path, seconds: float, rate: int, rms_db: float, channels: int, seed: int) -> None:
    noise = np.random.default_rng(seed).standard_normal((int(seconds * rate), channels))
    noise *= 10 ** (rms_db / 20) / np.sqrt(np.mean(noise[:, 0] ** 2))
    soundfile.write(str(path), noise.astype(np.float32), rate, subtype="PCM_24")


@pytest.mark.sclang
@pytest.mark.tts
def test_own_recordings_at_any_rate_and_level_are_brought_to_one_loudness(default_take, tmp_path):
    _, base = default_take
    folder = tmp_path / "my breaths"
    folder.mkdir()
    write_take(folder / "nose-quiet.wav", 4.0, 22050, -38, 1, 1)
    write_take(folder / "Nose-loud.flac", 3.0, 44100, -8, 2, 2)
    write_take(folder / "mouth.wav", 5.0, 96000, -26, 1, 3)
    (folder / "notes.txt").write_text("not a take: ignored")
    figures = render(tmp_path / "out", "--breath-sounds", str(folder))
    assert figures["breath_to_speech_db"] == pytest.approx(base["breath_to_speech_db"], abs=3.0)


# The command line finds the folder; sclang (BreathSounds) reads what is in it.
@pytest.mark.parametrize("make, message", [
    (lambda folder: None, "not a folder"),
    pytest.param(lambda folder: folder.mkdir(), "no file named nose", marks=pytest.mark.sclang),
    pytest.param(lambda folder: (folder.mkdir(), (folder / "nose.wav").write_text("not sound")), "cannot read",
                 marks=pytest.mark.sclang),
])
def test_a_folder_of_recordings_that_will_not_do_is_refused(make, message, tmp_path):
    folder = tmp_path / "breaths"
    make(folder)
    result = breather("render", str(PASSAGE), "--out", str(tmp_path / "out"), "--breath-sounds", str(folder))
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr + result.stdout
