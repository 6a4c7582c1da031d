"""Take reports from what SuperCollider writes: frames.tsv and info.tsv, one CSV format."""

import json
import time

import numpy as np
import pytest
import soundfile

from breather import protocol
from breather.offline import plot, report, stats, takefiles
from breather.offline.takefiles import FRAME_COLUMNS, Frame, ReportError

TEXT = "Hello there. Bye."
TIMELINE = ("index\tstart\tend\tinspiration_start\tinspiration_end\tspeech_start\tspeech_end\tvolume\tstatus\n"
            "0\t0\t13\t0.5\t1.0\t1.0\t1.75\t0.2\tok\n"
            "1\t13\t17\t1.75\t2.0\t2.0\t2.5\t0.1\tok\n")
FRAMES_TSV = ("frame\ttime\tlung\tthorax\tabdomen\tneck\tnostril\tmouth\tstate\tjaw\tviseme\tvisemeNext\tvisemeBlend\n"
              "118\t0.0166666666666667\t0.123456789\t0.5\t0.25\t3.14159265\t0\t1\t2\t0.5\t10\t14\t0.25\n"
              "119\t0.0333333333333333\t0.2\t0.5\t0.25\t3\t0.75\t0\t1\t0\t0\t0\t0\n")


def write_demo_work(work, frames=FRAMES_TSV):
    soundfile.write(str(work / "demo.wav"), np.zeros((4800, 2)), 48000, subtype="PCM_16")
    (work / "frames.tsv").write_text(frames)
    (work / "timeline.tsv").write_text(TIMELINE)


def render_frames(seconds: float) -> np.ndarray:
    values = np.zeros((int(30 * seconds) + 5, len(protocol.MIRROR_VALUES)), dtype=np.float32)
    values[:, 0] = np.arange(values.shape[0]) / 100  # lung
    values[:, 6] = 1  # inspiration
    return values


def frames_of(values: np.ndarray, rate: float) -> list[Frame]:
    """The frames of rows of control values, `rate` a second: what FramesFile must read."""
    frames = []
    for k, (lung, thorax, abdomen, neck, nostril, mouth, state, jaw, viseme, following, blend) in enumerate(
            values.tolist()):
        frames.append(Frame(k / rate, protocol.state_label(state), lung, thorax, abdomen, neck, nostril, mouth, k + 1,
                            jaw, round(viseme), round(following), blend))
    return frames


def write_render_work(work, info="frameRate\t30\nsampleRate\t48000\n", seconds=1.0, rate=48000):
    soundfile.write(str(work / "take.wav"), np.zeros((int(rate * seconds), 2)), rate, subtype="PCM_16")
    values = render_frames(seconds)
    # As BreatherFrameFiles writes them: chunks of frames, each interleaved in one channel (here
    # two full chunks and a last one partly filled, its rest zeros).
    chunk = len(values) // 2 - 1
    (work / "frames").mkdir()
    for k in range(3):
        part = np.zeros((chunk, len(protocol.MIRROR_VALUES)), dtype=np.float32)
        piece = values[k * chunk:(k + 1) * chunk]
        part[:len(piece)] = piece
        soundfile.write(str(work / "frames" / f"{k:04d}.wav"), part.reshape(-1), 48000, subtype="FLOAT")
    (work / "timeline.tsv").write_text(TIMELINE)
    if info is not None:
        (work / "info.tsv").write_text(info)


def test_the_demo_frames_become_the_offline_csv_format(tmp_path):
    write_demo_work(tmp_path)
    take = report.take_from_demo("demo", TEXT, tmp_path)
    assert take.frames[0] == Frame(0.0166666666666667, "expiration", 0.123456789, 0.5, 0.25, 3.14159265, 0, 1, 118,
                                   0.5, 10, 14, 0.25)
    assert takefiles.frames_csv(take.frames) == (
        "time,state,lung,thorax,abdomen,neck,nostril,mouth,frame,jaw,viseme,visemeNext,visemeBlend\n"
        "0.016667,expiration,0.123457,0.500000,0.250000,3.141593,0.000000,1.000000,118,0.500000,10,14,0.250000\n"
        "0.033333,inspiration,0.200000,0.500000,0.250000,3.000000,0.750000,0.000000,119,0.000000,0,0,0.000000\n")
    assert [b["text"] for b in take.breaths] == ["Hello there. ", "Bye."]


@pytest.mark.parametrize("frames, message", [
    ("time,state,lung\n", "does not start with the header"),
    (FRAMES_TSV + "120\t0.05\tx\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\n", "line 4: not 13 numbers"),
    (FRAMES_TSV + "121\t0.05\t0\n", "line 4: not 13 numbers"),
])
def test_malformed_frames_tsv_is_named(tmp_path, frames, message):
    write_demo_work(tmp_path, frames)
    with pytest.raises(ReportError, match=message):
        report.take_from_demo("demo", TEXT, tmp_path)


def test_offline_frames_follow_the_frame_rate_of_info_tsv(tmp_path):
    write_render_work(tmp_path)
    take = report.take_from_render("line", TEXT, tmp_path, stems=False)
    assert len(take.frames) == 30, "one second at 30 frames a second"
    assert [f.time for f in take.frames[:3]] == [0, 1 / 30, 2 / 30]
    assert [f.frame for f in take.frames[:3]] == [1, 2, 3]
    assert {f.state for f in take.frames} == {"inspiration"}
    header = takefiles.frames_csv(take.frames).splitlines()[0]
    assert header.split(",") == FRAME_COLUMNS == list(protocol.FRAME_COLUMNS) == [
        "time", "state", "lung", "thorax", "abdomen", "neck", "nostril", "mouth", "frame",
        "jaw", "viseme", "visemeNext", "visemeBlend"]


@pytest.mark.parametrize("info, message", [
    (None, "cannot read .*info.tsv"),
    ("sampleRate\t48000\n", "info.tsv gives no frameRate"),
    ("frameRate\tfast\n", "frameRate 'fast' is not a positive number"),
    ("frameRate\t0\n", "frameRate '0' is not a positive number"),
    ("frameRate 60\n", "line 1: not key<TAB>value"),
])
def test_a_missing_or_bad_frame_rate_is_a_clear_error(tmp_path, info, message):
    write_render_work(tmp_path, info)
    with pytest.raises(ReportError, match=message):
        report.take_from_render("line", TEXT, tmp_path, stems=False)


def test_write_take_writes_the_files_of_a_take(tmp_path):
    write_demo_work(tmp_path)
    take = report.take_from_demo("live", TEXT, tmp_path)
    paths = report.write_take(tmp_path, take, sound=tmp_path / "demo.wav")
    assert [p.name for p in paths] == ["live.wav", "live-frames.csv", "live-breaths.json", "live-stats.json",
                                       "live.png"]
    assert all(p.stat().st_size > 0 for p in paths)
    assert (tmp_path / "live-frames.csv").read_text() == takefiles.frames_csv(take.frames)
    assert json.loads((tmp_path / "live-breaths.json").read_text())[1]["speech_end"] == 2.5
    assert json.loads((tmp_path / "live-stats.json").read_text())["groups"] == len(take.breaths)
    assert not (tmp_path / "demo.wav").exists(), "the recording was moved, not copied"


@pytest.mark.parametrize("subtype, channels", [("PCM_16", 2), ("FLOAT", 4)])
def test_a_windows_mean_square_is_that_of_its_float_samples_exactly(tmp_path, subtype, channels):
    """Sound.mean_square reads a 16-bit take as integers: the same figure, to the last bit, as the
    float samples' (a stems file is float, and only its first two channels count)."""
    rng = np.random.default_rng(7)
    path = tmp_path / "take.wav"
    soundfile.write(str(path), rng.uniform(-1, 1, (48000, channels)).astype(np.float32), 8000, subtype=subtype)
    sound = takefiles.Sound(path=path, channels=2)
    in_memory = takefiles.Sound(sound[0:len(sound)], 8000)
    for start, stop in [(0, 1), (0, 48000), (123, 4567), (47000, 48000)]:
        window = np.asarray(sound[start:stop], dtype=np.float64)
        assert window.shape[1] == 2
        expected = float(np.mean(window * window))
        assert sound.mean_square(start, stop) == expected
        assert in_memory.mean_square(start, stop) == expected


@pytest.mark.slow
def test_a_long_take_is_read_in_blocks_and_plotted_as_an_overview_and_pages(tmp_path, monkeypatch):
    monkeypatch.setattr(plot, "BLOCK_FRAMES", 1000)  # many blocks, as an hour-long take has
    seconds = plot.PAGE_SECONDS * 2 + 10
    write_render_work(tmp_path, seconds=seconds, rate=8000)
    rng = np.random.default_rng(1)
    sound = rng.uniform(-0.5, 0.5, (int(8000 * seconds), 2)).astype(np.float32)
    soundfile.write(str(tmp_path / "take.wav"), sound, 8000, subtype="PCM_16")
    take = report.take_from_render("long", TEXT, tmp_path, stems=False)
    assert isinstance(take.frames, takefiles.FramesFile) and len(take.frames) == int(30 * seconds)
    assert list(take.frames)[1234] == take.frames[1234] == take.frames[1234:1235][0]
    whole, _ = soundfile.read(str(tmp_path / "take.wav"), dtype="float32", always_2d=True)
    assert stats.take_stats(take.breaths, take.audio, 8000) == stats.take_stats(take.breaths, whole, 8000)
    expected_csv = takefiles.frames_csv(frames_of(render_frames(seconds)[:int(30 * seconds)], 30))
    out = tmp_path / "out"
    out.mkdir()
    paths = report.write_take(out, take)
    assert [p.name for p in paths] == ["long.wav", "long-frames.csv", "long-breaths.json", "long-stats.json",
                                       "long.png", "long-plot-001.png", "long-plot-002.png", "long-plot-003.png"]
    assert (out / "long-frames.csv").read_text() == expected_csv
    written, _ = soundfile.read(str(out / "long.wav"), dtype="float32", always_2d=True)
    assert np.array_equal(written, whole), "the WAV written a block at a time is the sound"


def test_no_plot_writes_no_png(tmp_path):
    write_render_work(tmp_path)
    take = report.take_from_render("line", TEXT, tmp_path, stems=False)
    paths = report.write_take(tmp_path, take, plot_it=False)
    assert [p.suffix for p in paths] == [".wav", ".csv", ".json", ".json"]
    assert not list(tmp_path.glob("*.png"))


def test_the_envelope_is_each_columns_minimum_and_maximum():
    audio = np.arange(40, dtype=np.float32).reshape(20, 2)  # channel mean: 0.5, 2.5, ...
    x, low, high = plot.envelope(takefiles.Sound(audio, 10), 0, 20, columns=4)
    assert list(low) == [0.5, 10.5, 20.5, 30.5] and list(high) == [8.5, 18.5, 28.5, 38.5]
    assert list(x) == [0.25, 0.75, 1.25, 1.75]


@pytest.mark.slow
def test_a_long_takes_plots_drawn_beside_a_helper_process_are_those_drawn_alone(tmp_path, monkeypatch):
    seconds = plot.PAGE_SECONDS * 3 + 10
    write_render_work(tmp_path, seconds=seconds, rate=8000)
    rng = np.random.default_rng(2)
    soundfile.write(str(tmp_path / "take.wav"), rng.uniform(-0.5, 0.5, (int(8000 * seconds), 2)).astype(np.float32),
                    8000, subtype="PCM_16")
    take = report.take_from_render("long", TEXT, tmp_path, stems=False)
    drawn = {}
    for helpers in (0, 1):
        monkeypatch.setattr(plot, "PLOT_HELPERS", helpers)
        out = tmp_path / f"out{helpers}"
        out.mkdir()
        called: list[bool] = []

        def meanwhile(helpers=helpers, out=out, called=called):
            # With a helper, the overview (the first plot) is drawn while this waits for it.
            deadline = time.monotonic() + (60 if helpers else 0)
            while not (out / "long.png").exists() and time.monotonic() < deadline:
                time.sleep(0.05)
            called.append((out / "long.png").exists())

        paths = plot.plot(out / "long.png", take, meanwhile=meanwhile)
        assert called == [bool(helpers)]
        assert [p.name for p in paths] == ["long.png"] + [f"long-plot-00{k}.png" for k in (1, 2, 3, 4)]
        drawn[helpers] = [p.read_bytes() for p in paths]
    assert drawn[0] == drawn[1]
