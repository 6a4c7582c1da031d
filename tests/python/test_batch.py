"""`breather batch`: lines checked one by one, an index of every line, resumable, a bad line kept apart."""

import json
import os
import socket
import subprocess
import time

import psutil
import pytest
from commands import breather

from breather.offline import batch, takes


def write_csv(path, rows):
    path.write_text("id,text,speaker,preset,seed,capacityLung\n" + "".join(rows))
    return path


def lines_of(tmp_path, rows, speakers=None):
    source = write_csv(tmp_path / "lines.csv", rows)
    speakers_file = None
    if speakers is not None:
        speakers_file = tmp_path / "speakers.json"
        speakers_file.write_text(json.dumps(speakers))
    return batch.read_lines(source, speakers_file)


@pytest.mark.parametrize("row, message", [
    ('../up,"Hi."\n', "not a safe file name"),
    ('.hidden,"Hi."\n', "not a safe file name"),
    (',"Hi."\n', "not a safe file name"),
    ('a,"  "\n', "the text is empty"),
    ('a,"Hi.",,,x1\n', "seed 'x1' is not a whole number"),
    ('a,"Hi.",,,,lots\n', "capacityLung: 'lots' is not a number"),
    ('a,"Hi.",,,,nan\n', "not a finite number"),
    ('a,"Hi.",,bad preset\n', "not a preset name"),
])
def test_a_bad_line_says_why(tmp_path, row, message):
    [line] = lines_of(tmp_path, [row])
    assert message in line.error


def test_a_speaker_gives_defaults_that_the_line_overrides(tmp_path):
    speakers = {"maria": {"preset": "calm", "seed": 7, "prosodyRate": 1.2}}
    lines = lines_of(tmp_path, ['a,"Hi.",maria,,\n', 'b,"Ho.",maria,loud,3\n', 'c,"Who?",nobody\n'], speakers)
    assert (lines[0].preset, lines[0].seed, lines[0].settings) == ("calm", 7, [("prosodyRate", 1.2)])
    assert (lines[1].preset, lines[1].seed) == ("loud", 3)
    assert "not in the speakers file" in lines[2].error


@pytest.mark.parametrize("rows, message", [
    (['a,"Hi."\n', 'b,"Ho."\n', 'a,"Again."\n'], r"lines.csv, line 4: id 'a', as on line 2"),
    (['a,"Hi."\n', ',"No id."\n', 'b,"Ho."\n', ',"None again."\n'], r"lines.csv, line 5: no id, as on line 3"),
])
def test_an_id_given_twice_refuses_the_file_naming_both_lines(tmp_path, rows, message):
    """Two lines of one id would write one take's files and two rows of one id in the index."""
    with pytest.raises(batch.BatchError, match=message):
        lines_of(tmp_path, rows)


def test_errors_name_the_file_and_its_own_line_numbers(tmp_path):
    """The header is line 1, a blank line and a text of two lines count; a row of more cells than
    columns is a bad line of its own, not a parameter named None."""
    source = tmp_path / "lines.csv"
    source.write_text('id,text\na,"Hello."\n\nb,"Two\nlines."\nc,Hello, how are you?\n,,\nd,\n')
    lines = batch.read_lines(source)
    assert [(line.id, line.number) for line in lines] == [("a", 2), ("b", 4), ("c", 6), ("d", 8)]
    assert lines[1].text == "Two\nlines." and not lines[1].error
    assert lines[2].problem() == (f"{source}, line 6: 1 more cells than the header has columns, from ' how are you?' "
                                  "(a text with a comma needs quotes)")
    assert lines[3].problem() == f"{source}, line 8: the text is empty"
    summary = batch.run(lines, tmp_path / "out", plot=False, renderer=FakeRenderer())
    assert (summary.rendered, summary.failed) == (2, 2)
    index = [json.loads(r) for r in (tmp_path / "out" / batch.INDEX_NAME).read_text().splitlines()]
    assert index[2]["error"] == lines[2].problem()

    jsonl = tmp_path / "lines.jsonl"
    jsonl.write_text('\n{"id": "a", "text": "Hi."}\n\n{"id": "b", "text": "Ho.", "seed": "x"}\n')
    lines = batch.read_lines(jsonl)
    assert [line.number for line in lines] == [2, 4]
    assert lines[1].problem().startswith(f"{jsonl}, line 4: seed 'x'")


def test_a_file_that_is_not_a_table_is_refused(tmp_path):
    (tmp_path / "lines.txt").write_text("hello")
    with pytest.raises(batch.BatchError, match="give a .csv or a .jsonl"):
        batch.read_lines(tmp_path / "lines.txt")
    (tmp_path / "lines.csv").write_text("name,words\nx,y\n")
    with pytest.raises(batch.BatchError, match="must name the columns id and text"):
        batch.read_lines(tmp_path / "lines.csv")
    (tmp_path / "lines.csv").write_text("id,text,seed,seed\na,Hi.,1,2\n")
    with pytest.raises(batch.BatchError, match="lines.csv, line 1: the header names 'seed' twice"):
        batch.read_lines(tmp_path / "lines.csv")
    (tmp_path / "lines.csv").write_text('id,text\na,"Hi."\nb,"' + "x" * 140_000 + '"\n')
    with pytest.raises(batch.BatchError, match="lines.csv, line 3: not CSV: field larger than field limit"):
        batch.read_lines(tmp_path / "lines.csv")
    (tmp_path / "lines.jsonl").write_text('{"id": "a", "text": "Hi."}\n[1]\n')
    with pytest.raises(batch.BatchError, match="line 2: not a JSON object"):
        batch.read_lines(tmp_path / "lines.jsonl")


class FakeRenderer:
    """Writes a take's files as takes.render would, and fails a session that holds a line whose text says so."""

    def __init__(self):
        self.sessions = []

    def __call__(self, lines, out, plot):
        self.sessions.append([line.id for line in lines])
        if any("FAIL" in line.text for line in lines):
            raise takes.TakeError("the sidecar refused a group", 1)
        for line in lines:
            for name in batch.output_names(line.id, plot):
                (out / name).write_text(json.dumps({"groups": 1}) if name.endswith("-stats.json") else "x")


def test_run_indexes_every_line_resumes_and_keeps_a_failure_to_its_line(tmp_path):
    rows = ['a,"One."\n', 'b,"Two FAIL."\n', 'c/d,"Bad id."\n', 'e,"Four."\n']
    lines = lines_of(tmp_path, rows)
    out = tmp_path / "out"
    fake = FakeRenderer()
    summary = batch.run(lines, out, workers=1, plot=False, renderer=fake)
    assert (summary.total, summary.rendered, summary.skipped, summary.failed) == (4, 2, 0, 2)
    assert fake.sessions[0] == ["a", "b", "e"], "lines of the same settings share a session"
    assert sorted(fake.sessions[1:]) == [["a"], ["b"], ["e"]], "a failed session is retried a line at a time"
    index = [json.loads(r) for r in (out / batch.INDEX_NAME).read_text().splitlines()]
    assert [r["id"] for r in index] == ["a", "b", "c/d", "e"], "in the input's order"
    assert all(list(r) == list(batch.INDEX_KEYS) for r in index)
    assert [r["status"] for r in index] == ["ok", "error", "error", "ok"]
    assert index[1]["error"] == "the sidecar refused a group"
    assert index[0]["outputs"] == ["a.wav", "a-frames.csv", "a-breaths.json", "a-stats.json"]
    assert index[0]["stats"] == {"groups": 1}

    again = FakeRenderer()
    summary = batch.run(lines_of(tmp_path, rows), out, plot=False, renderer=again)
    assert (summary.rendered, summary.skipped, summary.failed) == (0, 2, 2)
    assert again.sessions == [["b"]], "only the line that failed is tried again"

    changed = FakeRenderer()
    (out / "e.wav").unlink()
    batch.run(lines_of(tmp_path, ['a,"One, changed."\n', 'e,"Four."\n']), out, plot=False, renderer=changed)
    assert changed.sessions == [["a", "e"]], "a changed input, a missing output: rendered again"


@pytest.mark.sclang
@pytest.mark.tts
def test_the_batch_command_renders_skips_and_reports_a_bad_line(tmp_path):
    source = tmp_path / "lines.jsonl"
    source.write_text("\n".join(json.dumps(r) for r in [
        {"id": "greeting", "text": "Hello there. How are you?", "speaker": "maria"},
        {"id": "answer", "text": "Fine, thanks.", "seed": 3},
        {"id": "odd", "text": "No such preset.", "preset": "nosuch"},
        {"id": "no/good", "text": "A bad id."},
    ]) + "\n")
    out = tmp_path / "out"
    result = breather("batch", str(source), "--out", str(out), "--workers", "2", "--no-plot", timeout=600)
    assert result.returncode == 1, result.stderr
    assert "2 of 4 lines failed" in result.stderr
    index = {r["id"]: r for r in map(json.loads, (out / batch.INDEX_NAME).read_text().splitlines())}
    assert index["greeting"]["status"] == index["answer"]["status"] == "ok"
    assert index["greeting"]["stats"]["groups"] >= 1
    assert "unknown preset" in index["odd"]["error"]
    assert "not a safe file name" in index["no/good"]["error"]
    assert (out / "greeting.wav").is_file() and not (out / "greeting.png").exists()
    stamp = (out / "greeting.wav").stat().st_mtime_ns
    again = breather("batch", str(source), "--out", str(out), "--no-plot", "--quiet", timeout=600)
    assert "0 rendered, 2 done before, 2 failed" in again.stderr
    assert (out / "greeting.wav").stat().st_mtime_ns == stamp, "a line done before is not rendered again"


def test_a_missing_lines_file_is_bad_input(tmp_path):
    result = breather("batch", str(tmp_path / "none.csv"), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.startswith("breather: cannot read") and result.stderr.count("\n") == 1


@pytest.mark.sclang
@pytest.mark.tts
def test_a_batch_on_a_dask_cluster_of_worker_processes(tmp_path):
    distributed = pytest.importorskip("distributed")
    source = write_csv(tmp_path / "lines.csv", ['one,"First line, on one worker."\n', 'two,"Second line.",,calm\n',
                                                'three,"Third line.",,,5\n', 'bad,"Bad seed.",,,-1\n'])
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            pids = set(client.run(lambda: __import__("os").getpid()).values())
        result = breather("batch", str(source), "--out", str(out), "--scheduler", cluster.scheduler_address,
                          "--no-plot", timeout=600)
    assert len(pids) == 2, "separate worker processes"
    assert result.returncode == 1 and "1 of 4 lines failed" in result.stderr, result.stderr
    index = {r["id"]: r for r in map(json.loads, (out / batch.INDEX_NAME).read_text().splitlines())}
    assert [index[i]["status"] for i in ("one", "two", "three")] == ["ok", "ok", "ok"]
    assert all((out / name).is_file() for i in ("one", "two", "three") for name in index[i]["outputs"])
    assert not list(out.glob(".breather-batch-*")), "the marker of the shared folder is gone"


@pytest.mark.sclang
@pytest.mark.tts
def test_a_worker_that_cannot_see_the_folder_sends_the_takes_back(tmp_path):
    [line] = lines_of(tmp_path, ['solo,"Back as files."\n'])
    results = batch.render_chunk([line], str(tmp_path / "elsewhere"), False, ".no-marker")
    error, files = results["solo"]
    assert error == "" and sorted(files) == sorted(batch.output_names("solo", False))
    assert files["solo.wav"][:4] == b"RIFF"


def test_a_voice_comes_from_the_line_its_speaker_or_the_batch(tmp_path):
    """``--voice`` is every line's, a speaker's voice its lines', a line's own wins; lines of other
    voices go to sclang sessions of their own, and the voice is one of the inputs a rerun compares."""
    source = tmp_path / "lines.csv"
    source.write_text('id,text,speaker,voice\na,"Hi.",,\nb,"Ho.",maria,\nc,"Yo.",maria,en-gb\nd,"No.",,bad;voice\n')
    speakers = tmp_path / "speakers.json"
    speakers.write_text(json.dumps({"maria": {"voice": "en-us"}}))
    lines = batch.read_lines(source, speakers, voice="piper:en_US-joe-medium")
    assert [line.voice for line in lines[:3]] == ["piper:en_US-joe-medium", "en-us", "en-gb"]
    assert "is not a voice id" in lines[3].error
    assert lines[0].group_key() != lines[1].group_key()
    assert lines[0].inputs()["voice"] == "piper:en_US-joe-medium"
    assert batch.read_lines(source)[0].voice == "", "no --voice: the default voice of the language"


def test_the_command_refuses_an_id_given_twice_before_anything_renders(tmp_path, cli):
    source = write_csv(tmp_path / "lines.csv", ['a,"Hi."\n', 'a,"Again."\n'])
    result = cli("batch", str(source), "--out", str(tmp_path / "out"), "--no-plot")
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr == (f"breather: {source}, line 3: id 'a', as on line 2: each line needs an id of its own "
                             "(it names the take's files and its row of the index)\n")
    assert not (tmp_path / "out").exists()


def stale_work_folder(out, name, pid=None, started=0.0):
    """A work folder as a render leaves it, its owner `pid` (by default one that has exited)."""
    if pid is None:
        ended = subprocess.Popen(["true"])
        ended.wait()
        pid = ended.pid
    work = out / f"{takes.WORK_PREFIX}render-{name}"
    work.mkdir(parents=True)
    (work / takes.OWNER_FILE).write_text(json.dumps({"host": socket.gethostname(), "pid": pid, "started": started}))
    return work


def test_a_batch_uses_the_takes_a_killed_one_finished_and_removes_what_it_left(tmp_path):
    from test_report import TEXT, write_render_work

    out = tmp_path / "out"
    rows = [f'a,"{TEXT}"\n', 'b,"Two."\n']
    lines = lines_of(tmp_path, rows)
    stale = stale_work_folder(out, "killed")
    finished, unfinished = stale / "take-0", stale / "take-1"
    for folder, line in ((finished, lines[0]), (unfinished, lines[1])):
        folder.mkdir()
        (folder / "source.txt").write_text(line.text)
        (folder / takes.TAG_FILE).write_text(batch._tag(line, False))
    write_render_work(finished)
    write_render_work(unfinished, info=None)  # killed before its last file
    sound = (finished / "take.wav").read_bytes()
    live = stale_work_folder(out, "live", os.getpid(), psutil.Process().create_time())
    old = out / f"{takes.WORK_PREFIX}dialogue-old"  # of a version that named no owner
    new = out / f"{takes.WORK_PREFIX}demo-new"  # being made
    old.mkdir()
    new.mkdir()
    os.utime(old, (time.time() - 2 * takes.OWNERLESS_AGE,) * 2)
    fake = FakeRenderer()
    summary = batch.run(lines, out, plot=False, renderer=fake)
    assert fake.sessions == [["b"]], "only the line the killed batch had not finished is rendered"
    assert (summary.rendered, summary.failed) == (2, 0)
    assert (out / "a.wav").read_bytes() == sound, "the take it finished, as it would have written it"
    index = {r["id"]: r for r in map(json.loads, (out / batch.INDEX_NAME).read_text().splitlines())}
    assert index["a"]["status"] == "ok" and index["a"]["stats"]["groups"] == 2
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted([live.name, new.name]), (
        "the folders of dead processes went; a living one's, and one just made, stay")


def test_a_take_of_other_inputs_is_not_used(tmp_path):
    from test_report import TEXT, write_render_work

    out = tmp_path / "out"
    stale = stale_work_folder(out, "killed")
    folder = stale / "take-0"
    folder.mkdir()
    (folder / "source.txt").write_text(TEXT)
    (folder / takes.TAG_FILE).write_text(batch._tag(lines_of(tmp_path, [f'a,"{TEXT}"\n'])[0], False))
    write_render_work(folder)
    fake = FakeRenderer()
    batch.run(lines_of(tmp_path, [f'a,"{TEXT}",,calm\n']), out, plot=False, renderer=fake)
    assert fake.sessions == [["a"]], "another preset: rendered again"
    assert not stale.exists()
