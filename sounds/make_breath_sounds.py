"""Makes sounds/nose.wav and sounds/mouth.wav: synthetic in-breaths, 5 s, mono, normalized.

The paper recorded a nasal and an oral in-breath and stretched them to five seconds
(Paulstretch); Breather shapes each with a trapezoid envelope whose length and loudness
follow the parameters, so a sample is a steady stretch of breath noise. Here the noise is
made: white noise shaped in the frequency domain by the resonances of each tract, with a
slow, irregular swell of turbulence.

- nose: narrow, hissy: a nasal resonance near 250 Hz and 1 kHz, most energy 2-5 kHz,
  little below 150 Hz.
- mouth: broad and breathy, like a soft "ha" breathed in: resonances near 700, 1200 and
  2600 Hz over a gentle tilt, more low-mid energy than the nose.

Run: .venv/bin/python sounds/make_breath_sounds.py   (deterministic: fixed seeds)
"""

from pathlib import Path

import numpy as np
import soundfile

RATE = 48000
SECONDS = 5.0


def shaped_noise(seed: int, bands: list[tuple[float, float, float]], tilt_db_per_octave: float) -> np.ndarray:
    """Noise whose spectrum is a sum of Gaussian bands (centre Hz, width in octaves, gain)."""
    rng = np.random.default_rng(seed)
    n = int(RATE * SECONDS)
    spectrum = np.fft.rfft(rng.standard_normal(n))
    freqs = np.fft.rfftfreq(n, 1 / RATE)
    octaves = np.log2(np.maximum(freqs, 20.0) / 1000.0)
    shape = np.zeros_like(freqs)
    for centre, width, gain in bands:
        shape += gain * np.exp(-0.5 * ((octaves - np.log2(centre / 1000.0)) / width) ** 2)
    shape *= 10 ** (tilt_db_per_octave * octaves / 20)
    shape[freqs < 80] *= (freqs[freqs < 80] / 80) ** 2  # no rumble
    return np.fft.irfft(spectrum * shape, n)


def swell(seed: int, depth: float) -> np.ndarray:
    """A slow random amplitude movement (0.5 to 3 Hz), as turbulence rises and falls."""
    rng = np.random.default_rng(seed)
    n = int(RATE * SECONDS)
    t = np.arange(n) / RATE
    motion = sum(rng.uniform(0.3, 1.0) * np.sin(2 * np.pi * rng.uniform(0.5, 3.0) * t + rng.uniform(0, 6.3))
                 for _ in range(4))
    return 1.0 + depth * motion / 4


def finish(signal: np.ndarray) -> np.ndarray:
    fade = int(0.05 * RATE)
    ramp = np.sin(np.linspace(0, np.pi / 2, fade)) ** 2
    signal[:fade] *= ramp
    signal[-fade:] *= ramp[::-1]
    return 0.89 * signal / np.max(np.abs(signal))  # peak at -1 dBFS


def main() -> None:
    here = Path(__file__).parent
    nose = shaped_noise(1, [(250, 0.3, 0.25), (1000, 0.35, 0.35), (3200, 0.6, 1.0), (5500, 0.4, 0.5)], -1.0)
    mouth = shaped_noise(2, [(700, 0.35, 0.9), (1200, 0.3, 0.8), (2600, 0.4, 0.6), (4500, 0.6, 0.25)], -2.0)
    soundfile.write(str(here / "nose.wav"), finish(nose * swell(3, 0.35)), RATE, subtype="PCM_16")
    soundfile.write(str(here / "mouth.wav"), finish(mouth * swell(4, 0.45)), RATE, subtype="PCM_16")
    print(f"wrote {here / 'nose.wav'} and {here / 'mouth.wav'}")


if __name__ == "__main__":
    main()
