"""Takes from the shell: where the class library is found, what is needed, Ctrl-C."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from commands import BREATHER

from breather.offline import takes

ROOT = Path(__file__).parents[2]
PACKAGE = ROOT / "python" / "src" / "breather"


def make_library(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "Breather.quark").write_text("(name: \"Breather\")\n")
    return folder


def test_the_checkout_is_found_from_an_editable_install():
    assert takes.find_sc_dir({}) == ROOT / "sc" / "Breather"


def test_the_demo_passage_is_the_checkouts():
    assert takes.default_passage() == ROOT / "examples" / "passage.txt"
    assert takes.default_passage().is_file()


def test_breather_sc_dir_comes_first_and_is_checked(tmp_path):
    library = make_library(tmp_path / "mine")
    assert takes.find_sc_dir({"BREATHER_SC_DIR": str(library)}) == library
    with pytest.raises(takes.TakeError, match="BREATHER_SC_DIR=.* holds no Breather class library"):
        takes.find_sc_dir({"BREATHER_SC_DIR": str(tmp_path)})


def locate_from_an_installed_copy(tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    """find_sc_dir in a copy of the package outside the checkout, as pip installs it, with
    SuperCollider's folders under tmp_path."""
    site = tmp_path / "site"
    if not site.exists():
        shutil.copytree(PACKAGE, site / "breather", ignore=shutil.ignore_patterns("__pycache__"))
    code = ("from breather.offline import takes\n"
            f"assert takes.__file__.startswith({str(site)!r}), takes.__file__\n"
            "try:\n    print(takes.find_sc_dir())\nexcept takes.TakeError as e:\n    print('error:', e)\n")
    full_env = {key: value for key, value in os.environ.items() if key != "BREATHER_SC_DIR"}
    full_env.update(PYTHONPATH=str(site), XDG_DATA_HOME=str(tmp_path / "data"),
                    XDG_CONFIG_HOME=str(tmp_path / "config"), **env)
    return subprocess.run([sys.executable, "-c", code], env=full_env, capture_output=True, text=True, timeout=60)


def test_an_installed_package_finds_the_quark(tmp_path):
    result = locate_from_an_installed_copy(tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("error: cannot find Breather's SuperCollider class library")
    assert "set BREATHER_SC_DIR" in result.stdout
    # Where Quarks.install clones a quark from git: downloaded-quarks/Breather, the library in sc/Breather.
    quark = make_library(tmp_path / "data" / "SuperCollider" / "downloaded-quarks" / "Breather" / "sc" / "Breather")
    assert locate_from_an_installed_copy(tmp_path).stdout.strip() == str(quark)
    # $BREATHER_SC_DIR still comes first.
    mine = make_library(tmp_path / "mine")
    assert locate_from_an_installed_copy(tmp_path, BREATHER_SC_DIR=str(mine)).stdout.strip() == str(mine)


def test_an_installed_package_finds_a_quark_linked_in_sclang_conf(tmp_path):
    """Quarks.install of a local folder adds it to the includePaths of sclang_conf.yaml."""
    linked = make_library(tmp_path / "work" / "breather" / "sc" / "Breather")
    conf = tmp_path / "config" / "SuperCollider" / "sclang_conf.yaml"
    conf.parent.mkdir(parents=True)
    conf.write_text(f"includePaths:\n    - /no/such/folder\n    - {linked}\nexcludePaths:\n    []\n"
                    "postInlineWarnings: false\n")
    assert locate_from_an_installed_copy(tmp_path).stdout.strip() == str(linked)
    conf.write_text(f"includePaths:\n    - '{linked.parent.parent}'\nexcludePaths: []\n")  # the checkout's root
    assert locate_from_an_installed_copy(tmp_path).stdout.strip() == str(linked)


def test_the_sidecar_and_the_command_line_import_neither_matplotlib_nor_numpy():
    """Not at start: a render's own process and its sidecar hold none of these while sclang
    compiles its class library (the render's peak of memory)."""
    code = ("import sys, breather.sidecar.service, breather.cli\n"
            "print([m for m in ('matplotlib', 'numpy', 'soundfile', 'num2words', 'pyphen') if m in sys.modules])")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


@pytest.mark.sclang
@pytest.mark.parametrize("offline", [False, True])
def test_an_offline_takes_sclang_builds_none_of_a_servers_synthdefs(tmp_path, offline):
    """takes.OFFLINE_START_UP: SystemSynthDefs builds nothing at start-up, the class library
    is whole, and sclang warns of no overwrite; without it (the demo), all is as sclang has it."""
    script = tmp_path / "probe.scd"
    script.write_text('"PROBE % %".format(SynthDescLib.global.at(\\system_link_audio_1).isNil, '
                      'BreatherRender.notNil).postln;\n0.exit;\n')
    command = takes.sclang_command(script, tmp_path, offline=offline)
    result = subprocess.run(["timeout", "60", *command], env=takes.sclang_env({}), stdin=subprocess.DEVNULL,
                            capture_output=True, text=True)
    assert f"PROBE {str(offline).lower()} true" in result.stdout, result.stdout[-2000:]
    assert "WARNING: Extension in" not in result.stdout


def test_a_render_without_matplotlib_says_what_to_install(tmp_path):
    (tmp_path / "line.txt").write_text("Hello there.")
    code = ("import sys; sys.modules['matplotlib'] = None\n"  # as if it were not installed
            "from breather.cli import main\n"
            f"sys.exit(main(['render', {str(tmp_path / 'line.txt')!r}, '--out', {str(tmp_path / 'out')!r}]))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr.splitlines() == ["breather: the take's plot needs matplotlib: install the plot extra "
                                          "(pip install 'breather[plot]')"]
    assert not (tmp_path / "out").exists()


def children(pid: int) -> list[int]:
    """The processes whose parent is `pid`, from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


@pytest.mark.sclang
@pytest.mark.tts
def test_ctrl_c_during_a_render_is_one_line_and_status_130(tmp_path):
    (tmp_path / "line.txt").write_text("Hello there. I was wondering whether you could help me. " * 20)
    proc = subprocess.Popen([BREATHER, "render", str(tmp_path / "line.txt"), "--out", str(tmp_path / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    started: list[int] = []
    deadline = time.monotonic() + 30
    while not started and time.monotonic() < deadline:  # until sclang runs, under `timeout`
        started = [pid for pid in children(proc.pid)
                   if Path(f"/proc/{pid}/cmdline").read_bytes().startswith(b"timeout\0")]
        time.sleep(0.05)
    assert started, "sclang never started"
    sclang = children(started[0])
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    assert stderr.splitlines() == ["breather: interrupted"] and stdout == ""
    assert not (tmp_path / "out").exists(), "no partial files, no work folder, no folder made for them"
    time.sleep(0.5)
    assert not [pid for pid in started + sclang if Path(f"/proc/{pid}").exists()], "sclang was stopped"
