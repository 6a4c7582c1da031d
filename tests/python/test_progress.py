"""The progress bar: drawn on a terminal only, one line, cleared at the end."""

import io

from breather.offline.progress import Progress


def test_the_bar_draws_on_its_stream_and_clears_its_line():
    stream = io.StringIO()
    bar = Progress(stream, unit="lines")
    bar.start(4, "batch")
    bar.update(2)
    bar.phase("writing")
    assert "writing [" + "#" * 15 + "." * 15 + "]  50% 2/4 lines" in stream.getvalue()
    bar.close()
    assert stream.getvalue().endswith("\r")


def test_a_bar_without_a_terminal_counts_and_draws_nothing(capsys):
    bar = Progress.for_terminal()  # pytest's stderr is not a terminal
    bar.start(10, "render")
    bar.advance(3)
    bar.close()
    assert bar.done == 3 and capsys.readouterr().err == ""
    assert Progress.for_terminal(quiet=True).stream is None


def test_the_bar_redraws_at_most_ten_times_a_second_and_shows_the_end():
    stream = io.StringIO()
    bar = Progress(stream)
    bar.start(1000, "render")
    for done in range(1, 1001):
        bar.update(done)
    drawn = stream.getvalue().split("\r")
    assert len(drawn) < 50, "a thousand updates in a moment are not a thousand redraws"
    assert drawn[-1].startswith("render [" + "#" * 30 + "] 100%")
    bar.close()
