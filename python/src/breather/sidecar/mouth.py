"""A rendered utterance's mouth track: its phones as visemes and a jaw, sampled at MOUTH_RATE.

``track(phones, duration)`` is a pure function: the phones an engine gave (start, end, IPA, in
seconds from the start of the speech WAV) and the WAV's duration give a float32 array of
``ceil(duration * MOUTH_RATE)`` rows and the channels of ``protocol.MOUTH_CHANNELS``: ``viseme``,
``visemeNext``, ``visemeBlend``, ``jaw``. ``write`` saves it as a float WAV beside the speech.

How the phones become a mouth:

1. **Shapes.** Each phone is its visemes (``visemes.visemes_of``; a diphthong's phone is split
   evenly among its vowels); time without phones is ``sil``; neighbours of one shape are one.
2. **No flicker.** A shape shorter than ``MIN_SHAPE`` would show on one video frame or none: it
   is given to its longer neighbour, except a lip contact (PP, FF: a mouth that never closes on
   "b" looks wrong) or a vowel, which is widened to MIN_SHAPE from its neighbours instead.
3. **Lips lead.** Lips and jaw move ahead of the sound they shape (avatar-protocols.md,
   "Coarticulation"): the change to each shape is centred ``LIP_LEAD`` before its phone starts,
   but never by more than ``LEAD_SHARE`` of the shape before it (it is still sounding), and not
   at all out of a lip contact: lips open at the burst they make, so a closure lasts its phone.
4. **Blends.** Each change is a ramp of ``visemeBlend`` from 0 to 1 (smoothstep) over ``BLEND``,
   centred where step 3 puts it, at most ``RAMP_SHARE`` of either shape it joins; ``visemeNext``
   names the coming shape; at the ramp's end ``viseme`` becomes it and the blend is 0 again, so
   ``(1 - blend) * table[viseme] + blend * table[visemeNext]`` is continuous for any table. The
   shares keep every shape whole for a part of its phone, and its phone's middle in it. An
   output of one shape at a time takes ``visemeNext`` once the blend passes 0.5.
5. **Jaw.** Each shape's opening (``visemes.JAW``) is a target at the middle of the time it
   leads, interpolated linearly between; a silence's and a contact's is held while the lips
   hold it: the jaw is smooth, and shut in pauses, on closures, before and after the speech.

Without phones there is no track (``speech`` then gives no mouth file).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import soundfile

from breather.protocol import MOUTH_CHANNELS, MOUTH_RATE
from breather.sidecar.tts import Phone
from breather.sidecar.visemes import FF, JAW, PP, SIL, VOWELS, visemes_of

# Lips lead their sound by tens of milliseconds; 30 ms is within what viewers accept of picture
# ahead of sound (BT.1359: +45 ms detectable), so the lead never reads as out of sync.
LIP_LEAD = 0.03
# A lead takes at most this share of the shape before it: that sound is still being made.
LEAD_SHARE = 0.4
# The time one shape takes to become the next: about four frames at 60 Hz, a quick lip movement.
BLEND = 0.06
# A blend takes at most this share of either shape it joins: with LEAD_SHARE, each shape is held
# whole for at least a fifth of it, its phone's middle included.
RAMP_SHARE = 0.4
# Shorter than this, a shape shows on at most two frames at 60 Hz: flicker, not speech.
MIN_SHAPE = 0.04
CONTACTS = frozenset((PP, FF))  # lips closed or on the teeth: too telling to drop, and released at the sound
KEPT = CONTACTS | VOWELS  # shapes widened, not dropped, when short

CHANNELS = len(MOUTH_CHANNELS)
VISEME, NEXT, WEIGHT, JAW_CHANNEL = range(CHANNELS)

Segment = list  # [start s, end s, viseme]


def samples_for(duration: float) -> int:
    """The track's length for a speech WAV of ``duration`` s: rounded up to a whole sample."""
    return max(0, math.ceil(round(duration * MOUTH_RATE, 6)))


def shapes(phones: Sequence[Phone], duration: float) -> list[tuple[float, float, int]]:
    """Steps 1 and 2: the shapes (start, end, viseme) in the sound's time, tiling 0..duration."""
    segments: list[Segment] = []
    cursor = 0.0
    for start, end, phoneme in phones:
        start, end = max(start, cursor), min(end, duration)
        if end <= start:
            continue
        if start > cursor:
            segments.append([cursor, start, SIL])
        found = visemes_of(phoneme)
        step = (end - start) / len(found)
        for i, viseme in enumerate(found):
            segments.append([start + i * step, end if i == len(found) - 1 else start + (i + 1) * step, viseme])
        cursor = end
    if cursor < duration:
        segments.append([cursor, duration, SIL])
    return [(a, b, v) for a, b, v in _without_flicker(_joined(segments))]


def changes(found: Sequence[tuple[float, float, int]]) -> list[tuple[float, float]]:
    """Steps 3 and 4: for each shape after the first, its ramp (start, end) in the track's time."""
    ramps = []
    for (start, end, viseme), (_, after_end, _) in zip(found, found[1:], strict=False):
        length, after = end - start, after_end - end
        lead = 0.0 if viseme in CONTACTS else min(LIP_LEAD, LEAD_SHARE * length)
        ramp = min(BLEND, RAMP_SHARE * length, RAMP_SHARE * after)
        centre = end - lead
        ramps.append((centre - ramp / 2, centre + ramp / 2))
    return ramps


def _joined(segments: list[Segment]) -> list[Segment]:
    joined: list[Segment] = []
    for segment in segments:
        if joined and joined[-1][2] == segment[2]:
            joined[-1][1] = segment[1]
        else:
            joined.append(list(segment))
    return joined


def _without_flicker(segments: list[Segment]) -> list[Segment]:
    """Step 2: no shape shorter than MIN_SHAPE, but for a contact that cannot be widened."""
    stuck: set[int] = set()  # ids of contacts already widened as far as they go
    while True:
        short = [s for s in segments if s[1] - s[0] < MIN_SHAPE - 1e-9 and id(s) not in stuck]
        if not short or len(segments) < 2:
            return segments
        segment = min(short, key=lambda s: s[1] - s[0])
        i = next(k for k, s in enumerate(segments) if s is segment)
        before = segments[i - 1] if i > 0 else None
        after = segments[i + 1] if i + 1 < len(segments) else None
        if segment[2] in KEPT:
            # Half the missing time from each side, then what one side could not give from the other.
            missing = MIN_SHAPE - (segment[1] - segment[0])
            sides = [n for n in (before, after) if n is not None]
            for share in (missing / len(sides), missing):
                for neighbour in sides:
                    spare = max(0.0, (neighbour[1] - neighbour[0]) - MIN_SHAPE)
                    take = min(share, spare, MIN_SHAPE - (segment[1] - segment[0]))
                    if neighbour is before:
                        neighbour[1] -= take
                        segment[0] -= take
                    else:
                        neighbour[0] += take
                        segment[1] += take
            stuck.add(id(segment))
            continue
        longer = max((n for n in (before, after) if n is not None), key=lambda n: n[1] - n[0])
        longer[0], longer[1] = min(longer[0], segment[0]), max(longer[1], segment[1])
        del segments[i]
        segments = _joined(segments)


def track(phones: Sequence[Phone], duration: float) -> np.ndarray:
    """The mouth track of an utterance (see the module's words): float32, samples x CHANNELS."""
    n = samples_for(duration)
    out = np.zeros((n, CHANNELS), dtype=np.float32)
    if n == 0:
        return out
    t = np.arange(n, dtype=np.float64) / MOUTH_RATE
    found = shapes(phones, n / MOUTH_RATE)
    if not found:
        return out
    ramps = changes(found)
    # Shape k is `viseme` from the end of the ramp into it to the end of the ramp out of it.
    switches = np.array([0.0] + [b for _, b in ramps])
    index = np.clip(np.searchsorted(switches, t, side="right") - 1, 0, len(found) - 1)
    current = np.array([v for _, _, v in found], dtype=np.float32)
    following = np.array([v for _, _, v in found[1:]] + [found[-1][2]], dtype=np.float32)
    out[:, VISEME] = current[index]
    out[:, NEXT] = following[index]
    # The ramps never overlap (each takes at most RAMP_SHARE of the shapes on either side of its
    # change, past its lead): a sample lies in the last ramp that starts at or before it, or in none.
    weight = np.zeros(n)
    if ramps:
        starts, ends = np.array([a for a, _ in ramps]), np.array([b for _, b in ramps])
        ramp = np.searchsorted(starts, t, side="right") - 1
        inside = np.flatnonzero((ramp >= 0) & (t < ends[np.maximum(ramp, 0)]))
        a, b = starts[ramp[inside]], ends[ramp[inside]]
        x = (t[inside] - a) / (b - a)
        weight[inside] = x * x * (3 - 2 * x)
    out[:, WEIGHT] = weight
    out[:, JAW_CHANNEL] = np.interp(t, *_jaw_knots(found, ramps))
    return out


def _jaw_knots(found: Sequence[tuple[float, float, int]],
               ramps: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Each shape's jaw target at the middle of the time it leads (between the middles of its
    ramps); a silence's and a contact's held from the end of the ramp into it to the start of the
    ramp out of it: the jaw moves when the lips do."""
    times: list[float] = []
    values: list[float] = []
    end_of_track = found[-1][1]
    for k, (_, _, viseme) in enumerate(found):
        into = ramps[k - 1] if k > 0 else (0.0, 0.0)
        out_of = ramps[k] if k < len(ramps) else (end_of_track, end_of_track)
        if viseme == SIL or viseme in CONTACTS:
            times += [into[1], out_of[0]]
            values += [JAW[viseme]] * 2
        else:
            times.append(((into[0] + into[1]) / 2 + (out_of[0] + out_of[1]) / 2) / 2)
            values.append(JAW[viseme])
    return np.array(times), np.array(values)


def write(path: str | Path, data: np.ndarray) -> None:
    """The track as a float WAV of CHANNELS channels at MOUTH_RATE."""
    # Made in memory and written at once: libsndfile syncs a file it closes to the disk, which
    # a cache (whose files are checked as they are read) does not need, and which takes longer
    # than the rest of the group's work on the track.
    made = io.BytesIO()
    soundfile.write(made, data, MOUTH_RATE, subtype="FLOAT", format="WAV")
    Path(path).write_bytes(made.getbuffer())
