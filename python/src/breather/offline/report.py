"""A take's report: its files (``takefiles``) and its plot (``plot``), made from what a run
left in its work folder.

``take_from_render`` reads what an offline render (``BreatherRender``) wrote, ``take_from_demo``
what a real-time run (``demo.scd``) wrote; ``write_take`` writes the take's files and plot.
"""

from __future__ import annotations

import os
from pathlib import Path

from breather.offline import plot, takes
from breather.offline.takefiles import (
    FramesFile,
    Sound,
    Take,
    breaths,
    frame_rate,
    read_frames_tsv,
    read_timeline,
    write_files,
)
from breather.protocol import spoken_by


def write_take(out: Path, take: Take, sound: Path | None = None, plot_it: bool = True) -> list[Path]:
    """Write the files of a take (the four, its statistics, and the plot's pages) into `out`; returns their
    paths. `sound`, if given, is a finished 16-bit WAV of the take to use as it is (moved into place
    last: the take may be reading it). ``plot_it=False``: no plot."""
    if plot_it:
        # The other files are written while a helper process begins on a long take's plots.
        paths: list[Path] = []
        plots = plot.plot(out / f"{take.name}.png", take,
                          meanwhile=lambda: paths.extend(write_files(out, take, sound=sound is None)))
        paths += plots
    else:
        paths = write_files(out, take, sound=sound is None)
    if sound is not None:
        os.replace(sound, paths[0])
    return paths


def take_from_render(name: str, text: str, work: Path, stems: bool, voice: str = "") -> Take:
    """A take from what BreatherRender wrote into `work`: the sound, the frames at the frame
    rate of info.tsv, timeline.tsv, spoken by `voice` ("" for the default). The sound and the
    frames stay in their files."""
    audio = Sound(path=work / ("stems.wav" if stems else "take.wav"), channels=2)
    frames = FramesFile(work / "frames", audio.seconds, frame_rate(work / takes.INFO_FILE))
    return Take(name, audio, frames, breaths(text, read_timeline(work / "timeline.tsv")), spoken_by(voice))


def take_from_demo(name: str, text: str, work: Path, voice: str = "") -> Take:
    """A take from what demo.scd wrote into `work`: demo.wav, frames.tsv, timeline.tsv."""
    audio = Sound(path=work / "demo.wav", channels=2)
    frames = read_frames_tsv(work / "frames.tsv")
    return Take(name, audio, frames, breaths(text, read_timeline(work / "timeline.tsv")), spoken_by(voice))
