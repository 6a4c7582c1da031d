"""The in-breath takes in sounds/breaths/ measured: their long-term spectrum falls, with weak
peaks below 3 kHz near a central vowel /ə/ (Werner et al. 2023; the mouth's F1 a little higher,
Werner et al. 2021); all share one RMS; each loops seamlessly; no two are copies; and they are
what sounds/make_breath_sounds.py makes now. The targets come from that script, loaded from
its path, so the two cannot disagree silently; the tolerances are this file's.

The spectrum: a Welch-style long-term average (Hann-windowed frames of FFT_SIZE, half
overlapping, power averaged), as spectral density (white noise is flat), smoothed in bands of
BAND_OCTAVES centred every GRID_OCTAVES."""

from __future__ import annotations

import importlib.util
import itertools
from collections.abc import Callable
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import soundfile

ROOT = Path(__file__).parents[2]
SCRIPT = ROOT / "sounds" / "make_breath_sounds.py"
BREATHS = ROOT / "sounds" / "breaths"

FFT_SIZE = 8192  # 5.9 Hz bins at 48 kHz; 34 frames in 3 s
BAND_OCTAVES = 1 / 6  # narrow enough for resonances 100-350 Hz wide, wide enough to calm the noise
GRID_OCTAVES = 1 / 24
LOWEST_HZ, HIGHEST_HZ = 50.0, 16000.0

# The slope: least squares of band level (dB) against log2(frequency) over FIT_HZ. It must fall
# faster than pink noise (-3 dB/oct: flatter is a hiss, not a breath) and not faster than
# -12 dB/oct (steeper leaves no highs, a muffled rumble).
FIT_HZ = (300.0, 10000.0)
SLOPE_RANGE_DB_PER_OCT = (-12.0, -3.0)
# A target is found when a local maximum of the smoothed level is centred within ±1/6 octave
# (±12%) of it: room for a take's jitter (±4%, 0.06 octave) and for the slope pulling a wide
# peak down (0.07 octave for the mouth's F1, measured on the noiseless target). It must
# stand PROMINENCE_DB above its surroundings within PROMINENCE_OCTAVES (the ripples of 3 s of
# noise, measured over 40 seeds, stay under 1 dB above 250 Hz) and, being weak, less than WEAK_DB
# (a voiced vowel's formants stand 20-30 dB).
PEAK_TOLERANCE_OCTAVES = 1 / 6
PROMINENCE_DB = 1.25
WEAK_DB = 10.0
PROMINENCE_OCTAVES = 1 / 2
# The mouth's targets lie near /ə/'s: each within 25% of it, F1 not below schwa's.
SCHWA_TOLERANCE = 0.25
# Little rumble: under RUMBLE_SHARE of the power lies below RUMBLE_HZ.
RUMBLE_HZ = 100.0
RUMBLE_SHARE = 0.01
# Takes differ: the normalised cross-correlation of two takes, at every circular lag, stays
# under this (independent noise of this colour gives ~0.03; a copy, or a shifted one, 1).
MAX_CORRELATION = 0.2
# Loop seams: the level of SEAM_WINDOW_S around the seam (the end, then the beginning) lies
# within SEAM_QUIET_DB of the take's RMS (a swell moves it ±4 dB, a fade by 20 dB or more).
SEAM_WINDOW_S = 0.02
SEAM_QUIET_DB = 10.0


def load_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_breath_sounds", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = load_script()
FILES = sorted(BREATHS.glob("*.wav"))


@cache
def read(path: Path) -> tuple[np.ndarray, int, int]:
    """Samples (float, mono), rate and channels."""
    data, rate = soundfile.read(str(path), dtype="float64", always_2d=True)
    return data[:, 0], rate, data.shape[1]


def samples(path: Path) -> np.ndarray:
    return read(path)[0]


def kind_of(path: Path) -> str:
    return path.stem.split("-")[0]


def density(x: np.ndarray, rate: int) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and the long-term average power spectral density (Welch, Hann, 50% overlap)."""
    window = np.hanning(FFT_SIZE)
    hop = FFT_SIZE // 2
    frames = np.stack([x[i:i + FFT_SIZE] for i in range(0, len(x) - FFT_SIZE + 1, hop)])
    power = np.abs(np.fft.rfft(frames * window, axis=1)) ** 2
    return np.fft.rfftfreq(FFT_SIZE, 1 / rate), power.mean(axis=0) / (rate * np.sum(window**2))


def bands(x: np.ndarray, rate: int) -> tuple[np.ndarray, np.ndarray]:
    """Band centres (Hz) and the smoothed level (dB) in fractional-octave bands around them."""
    freqs, psd = density(x, rate)
    centres = LOWEST_HZ * 2 ** np.arange(0, np.log2(HIGHEST_HZ / LOWEST_HZ) + 1e-9, GRID_OCTAVES)
    half = 2 ** (BAND_OCTAVES / 2)
    level = np.array([10 * np.log10(psd[(freqs >= c / half) & (freqs < c * half)].mean()) for c in centres])
    return centres, level


def slope(centres: np.ndarray, level: np.ndarray) -> float:
    """dB per octave: the least-squares line of level against log2(frequency) over FIT_HZ."""
    inside = (centres >= FIT_HZ[0]) & (centres <= FIT_HZ[1])
    return float(np.polyfit(np.log2(centres[inside]), level[inside], 1)[0])


def peaks(centres: np.ndarray, level: np.ndarray) -> list[tuple[float, float]]:
    """The local maxima of the smoothed level as (centre Hz, prominence dB).

    The prominence is how far a maximum stands above the higher of its two grounds, the lowest
    level on each side before the level rises above the maximum again, looking no further than
    PROMINENCE_OCTAVES. The centre is midway (in octaves) between where the level has fallen by
    half the prominence on either side: a weak, wide peak has a flat top whose highest band
    noise decides, its flanks hardly move."""
    found = []
    reach = round(PROMINENCE_OCTAVES / GRID_OCTAVES)
    octaves = np.log2(centres)
    for i in range(1, len(level) - 1):
        if not (level[i] > level[i - 1] and level[i] >= level[i + 1]):
            continue
        grounds = []
        for side in (level[max(0, i - reach):i][::-1], level[i + 1:i + 1 + reach]):
            higher = np.flatnonzero(side > level[i])
            grounds.append(side[:higher[0] if len(higher) else len(side)].min())
        prominence = float(level[i] - max(grounds))
        if prominence <= 0:  # a flat top: bands below ~100 Hz can hold the same FFT bin
            continue
        half = level[i] - prominence / 2
        edges = []
        for step in (-1, 1):
            j = i
            while level[j + step] >= half:
                j += step
            # the ground lies below half, so this stops inside the reach; interpolate in octaves
            share = (level[j] - half) / (level[j] - level[j + step])
            edges.append(octaves[j] + share * (octaves[j + step] - octaves[j]))
        found.append((float(2 ** np.mean(edges)), prominence))
    return found


def near(found: list[tuple[float, float]], target: float) -> list[tuple[float, float]]:
    return [(f, p) for f, p in found if abs(np.log2(f / target)) <= PEAK_TOLERANCE_OCTAVES]


def db(value: float) -> float:
    return float(20 * np.log10(value))


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def spectrum_of(path: Path) -> tuple[np.ndarray, np.ndarray]:
    x, rate, _ = read(path)
    return bands(x, rate)


def test_there_are_eight_takes_of_each_kind():
    names = [p.name for p in FILES]
    assert names == sorted(f"{kind}-{take:02d}.wav" for kind in GEN.KINDS for take in range(1, GEN.TAKES + 1))
    assert GEN.TAKES == 8 and set(GEN.KINDS) == {"nose", "mouth"}


def test_the_takes_are_what_the_script_makes_now():
    # Made again from the same seeds (numpy's Generator keeps its streams across versions so
    # far; should one change them, this says so): within two 16-bit steps, for the rounding
    # and an FFT that may differ in its last bits elsewhere.
    for path in FILES:
        kind, take = kind_of(path), int(path.stem.split("-")[1])
        assert np.max(np.abs(samples(path) - GEN.make(kind, take))) <= 2 / 32768, f"{path.name}: run the script"


# The measuring itself, on noise whose spectrum is known.

def noise(level_db_of_freq: Callable[[np.ndarray], np.ndarray], seconds: float = 3.0, rate: int = 48000,
          seed: int = 7) -> np.ndarray:
    """Noise whose spectral density follows level_db_of_freq (dB at each frequency, Hz)."""
    n = int(seconds * rate)
    freqs = np.fft.rfftfreq(n, 1 / rate)
    rng = np.random.default_rng(seed)
    bins = (rng.standard_normal(len(freqs)) + 1j * rng.standard_normal(len(freqs))) * 10 ** (
        level_db_of_freq(np.maximum(freqs, 1.0)) / 20)
    bins[0] = 0
    return np.fft.irfft(bins, n)


@pytest.mark.parametrize("dB_per_octave", [0.0, -3.0, -8.0])
def test_the_slope_measured_of_noise_with_a_known_slope(dB_per_octave):
    centres, level = bands(noise(lambda f: dB_per_octave * np.log2(f / 1000)), 48000)
    assert slope(centres, level) == pytest.approx(dB_per_octave, abs=0.3)


def test_a_peak_measured_of_noise_with_a_known_peak():
    bump = bands(noise(lambda f: -5 * np.log2(f / 1000) + 6 * np.exp(-0.5 * ((f - 1200) / 100) ** 2)), 48000)
    centre, prominence = max(near(peaks(*bump), 1200), key=lambda peak: peak[1])
    assert abs(np.log2(centre / 1200)) < 0.05 and PROMINENCE_DB <= prominence < WEAK_DB
    for seed in range(5):
        flat = bands(noise(lambda f: -5 * np.log2(f / 1000), seed=seed), 48000)
        ripples = [(f, p) for f, p in peaks(*flat) if f >= FIT_HZ[0] and p >= PROMINENCE_DB]
        assert not ripples, "noise ripples are no peaks"


# Every take.

@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_the_format(path):
    x, rate, channels = read(path)
    info = soundfile.info(str(path))
    assert (rate, channels, len(x), info.subtype) == (48000, 1, int(48000 * 3.0), "PCM_16")
    assert (GEN.RATE, GEN.SECONDS) == (48000, 3.0)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_the_level(path):
    x = samples(path)
    assert db(rms(x)) == pytest.approx(GEN.TAKE_RMS_DBFS, abs=0.5)
    assert db(np.max(np.abs(x))) < GEN.PEAK_LIMIT_DBFS <= -1.0


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_the_spectrum_falls(path):
    measured = slope(*spectrum_of(path))
    low, high = SLOPE_RANGE_DB_PER_OCT
    assert low <= measured <= high, f"{path.name}: {measured:.1f} dB/octave"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_the_spectrum_is_highest_below_3_khz_with_little_rumble(path):
    centres, level = spectrum_of(path)
    top = centres[np.argmax(level)]
    assert GEN.PEAKS_BELOW_HZ == 3000.0, "Werner et al. 2023: below 3 kHz"
    assert top < GEN.PEAKS_BELOW_HZ, f"{path.name}: the maximum at {top:.0f} Hz"
    x, rate, _ = read(path)
    freqs, psd = density(x, rate)
    share = psd[freqs < RUMBLE_HZ].sum() / psd.sum()
    assert share < RUMBLE_SHARE, f"{path.name}: {share:.1%} of the power below {RUMBLE_HZ:.0f} Hz"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_the_peaks_lie_near_the_targets(path):
    resonances, _ = GEN.design(kind_of(path))
    found = peaks(*spectrum_of(path))
    for target, _, _ in resonances:
        assert target < GEN.PEAKS_BELOW_HZ
        prominent = [(f, p) for f, p in near(found, target) if p >= PROMINENCE_DB]
        assert prominent, f"{path.name}: no peak near {target:.0f} Hz in {found}"
        assert all(p < WEAK_DB for _, p in prominent), f"{path.name}: a strong peak near {target:.0f} Hz"
    strong_high = [(f, p) for f, p in found if f >= GEN.PEAKS_BELOW_HZ and p >= PROMINENCE_DB]
    assert not strong_high, f"{path.name}: peaks above {GEN.PEAKS_BELOW_HZ:.0f} Hz: {strong_high}"


def test_the_mouth_targets_are_a_schwa_with_the_jaw_more_open():
    mouth, _ = GEN.design("mouth")
    formants = [f for f, _, _ in mouth]
    assert len(formants) == 3
    for formant, schwa in zip(formants, GEN.SCHWA_HZ, strict=True):
        assert abs(formant / schwa - 1) <= SCHWA_TOLERANCE
    assert formants[0] > GEN.SCHWA_HZ[0], "F1 higher than schwa's"
    nose, _ = GEN.design("nose")
    assert len(nose) < len(mouth) and max(h for _, h, _ in nose) <= max(h for _, h, _ in mouth), "fewer, weaker"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_each_take_loops_seamlessly(path):
    x, rate, _ = read(path)
    # The step from the last sample to the first is like the steps inside: under their 99.9th
    # percentile. For a seamless loop the seam is one step among 144000, so this fails by chance
    # 1 in 1000 (the 99th percentile would fail one set of 16 takes in 7). Noise cut from a
    # longer stretch jumps at the seam by about its RMS, over the line in about half of the takes
    # (noise this flat hides some cuts, as the ear does): over 16 takes, a cut is caught.
    assert abs(x[0] - x[-1]) <= np.percentile(np.abs(np.diff(x)), 99.9), f"{path.name}: a click at the seam"
    # No fade: the SEAM_WINDOW_S around the seam is within SEAM_QUIET_DB of the take's RMS.
    half = int(SEAM_WINDOW_S * rate / 2)
    seam = db(rms(np.concatenate([x[-half:], x[:half]])))
    assert seam > db(rms(x)) - SEAM_QUIET_DB, f"{path.name}: {seam - db(rms(x)):.0f} dB at the seam, faded"


def test_the_swell_is_periodic_over_a_take():
    # The files are what the script makes (above), so its swell is checked where it is made:
    # from the last sample to the first it moves no more than from any sample to the next.
    for seed in range(20):
        swell = GEN.swell(np.random.default_rng(seed), max(GEN.SWELL_DEPTH.values()))
        assert len(swell) == GEN.FRAMES and swell.min() > 0
        assert abs(swell[0] - swell[-1]) <= np.abs(np.diff(swell)).max() * 1.01


@pytest.mark.slow
def test_the_takes_differ():
    for a, b in itertools.combinations(FILES, 2):
        x, y = samples(a), samples(b)
        circular = np.fft.irfft(np.fft.rfft(x) * np.conj(np.fft.rfft(y)), len(x))
        worst = float(np.max(np.abs(circular)) / (np.linalg.norm(x) * np.linalg.norm(y)))
        assert worst < MAX_CORRELATION, f"{a.name} and {b.name} correlate at {worst:.2f}"


def test_the_takes_of_a_kind_differ_in_their_design():
    for kind in GEN.KINDS:
        designs = [GEN.take_design(kind, take) for take in range(1, GEN.TAKES + 1)]
        assert len(set(designs)) == GEN.TAKES
        base_resonances, base_slope = GEN.design(kind)
        for resonances, take_slope in designs:
            assert abs(take_slope - base_slope) <= 1.0
            for (f, _, _), (target, _, _) in zip(resonances, base_resonances, strict=True):
                assert abs(f / target - 1) <= 0.05
