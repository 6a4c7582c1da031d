"""End to end: a real character (sclang, scsynth on JACK, the sidecar) publishes its address
space over OSCQuery (``b.publish``), and an independent client finds it by ``_oscjson._tcp``
over mDNS on loopback (zeroconf's ServiceBrowser), reads the tree over HTTP, checks it
against the protocol's facts, and sees each VALUE change while the character speaks, over
HTTP and over the WebSocket's LISTEN. Also: bad ports and formats refused in sclang, a port
in use refused by the process, bad requests answered 404 and 400. Needs JACK (``make test``
runs pytest inside tests/harness/with-jack.sh).
"""

from __future__ import annotations

import http.client
import json
import socket
import threading
import time

import pytest
from pythonosc.osc_message_builder import OscMessageBuilder
from sclang import ROOT, read_lines, start_sclang
from websockets.sync.client import connect
from zeroconf import IPVersion, ServiceBrowser, ServiceListener, Zeroconf

from breather.clients.mirror import timed_messages
from breather.clients.oscquery import SERVICE_TYPE
from breather.offline.takes import free_port
from breather.protocol import MIRROR_FORMAT_EVENTS, MIRROR_VALUES, State, mirror_address

pytestmark = [pytest.mark.realtime, pytest.mark.sclang, pytest.mark.tts]

TEXT = "The lighthouse keeper woke before dawn. He climbed the narrow stairs and wiped the lenses."
NAME = "e2e"


def free_tcp_and_udp_port() -> int:
    """A port free for both TCP and UDP on 127.0.0.1."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as tcp:
            tcp.bind(("127.0.0.1", 0))
            port = tcp.getsockname()[1]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
                try:
                    udp.bind(("127.0.0.1", port))
                except OSError:
                    continue
                return int(port)
    raise RuntimeError("no port free for both TCP and UDP")


class Found(ServiceListener):
    def __init__(self) -> None:
        self.added: dict[str, object] = {}
        self.removed: list[str] = []
        self.event = threading.Event()

    def add_service(self, zc: Zeroconf, type_: str, name: str) -> None:
        self.added[name] = zc.get_service_info(type_, name, timeout=3000)
        self.event.set()

    def update_service(self, zc: Zeroconf, type_: str, name: str) -> None:
        pass

    def remove_service(self, zc: Zeroconf, type_: str, name: str) -> None:
        self.removed.append(name)


def get(port: int, target: str, host: str | None = None) -> tuple[int, str]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        connection.request("GET", target, headers={"Host": host or f"127.0.0.1:{port}"})
        answer = connection.getresponse()
        return answer.status, answer.read().decode()
    finally:
        connection.close()


def wait_for(lines: list[str], marker: str, seconds: float) -> str:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = [line for line in lines if marker in line]
        if found:
            return found[0]
        time.sleep(0.05)
    raise AssertionError(f"sclang did not print {marker!r}:\n{''.join(lines)[-3000:]}")


def browse_with_python_oscquery(zc: Zeroconf) -> None:
    """A client of another make (python-oscquery) finds the character, reads its host info and
    parses its whole tree (it refuses a readable method without a VALUE)."""
    from pythonoscquery.osc_query_browser import OSCQueryListener
    from pythonoscquery.osc_query_client import OSCQueryClient
    from pythonoscquery.shared.osc_access import OSCAccess

    listener = OSCQueryListener()
    browser = ServiceBrowser(zc, SERVICE_TYPE, listener)
    try:
        deadline = time.monotonic() + 10
        while f"Breather {NAME}.{SERVICE_TYPE}" not in listener.oscjson_services and time.monotonic() < deadline:
            time.sleep(0.1)
        info = listener.oscjson_services.get(f"Breather {NAME}.{SERVICE_TYPE}")
        assert info is not None, f"python-oscquery saw: {list(listener.oscjson_services)}"
        client = OSCQueryClient(info)
        host = client.get_host_info()
        assert host is not None and host.name == f"Breather {NAME}" and host.osc_ip == "127.0.0.1"
        root = client.query_node("/")
        assert root is not None
        paths = {node.full_path for node in root}
        assert {mirror_address(NAME, value) for value in MIRROR_VALUES} <= paths
        lung = root.find_subnode(mirror_address(NAME, "lung"))
        assert lung is not None and lung.access is OSCAccess.READONLY_VALUE, "the idle character sends frames"
        assert lung.value is not None and isinstance(lung.value[0], float)
    finally:
        browser.cancel()


@pytest.fixture(scope="module")
def published():
    port = free_tcp_and_udp_port()
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # held: publishing here must fail
    busy.bind(("127.0.0.1", 0))
    zc = Zeroconf(interfaces=["127.0.0.1"], ip_version=IPVersion.V4Only)
    found = Found()
    browser = ServiceBrowser(zc, SERVICE_TYPE, found)
    env = {"BREATHER_SERVER_PORT": str(free_port()), "BREATHER_SIDECAR_PORT": str(free_port()),
           "BREATHER_OSCQUERY_PORT": str(port), "BREATHER_BUSY_PORT": str(busy.getsockname()[1]),
           "BREATHER_OSCQUERY_FORMAT": "values", "BREATHER_TEXT": TEXT}
    proc, tmp = start_sclang(ROOT / "tests" / "e2e" / "oscquery.scd", env)
    lines, reader = read_lines(proc)
    try:
        yield {"port": port, "lines": lines, "found": found, "proc": proc, "zeroconf": zc}
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        reader.join(5)
        browser.cancel()
        zc.close()
        busy.close()
        tmp.cleanup()


def test_a_client_finds_reads_and_follows_a_published_character(published):
    port, lines, found = published["port"], published["lines"], published["found"]
    language_port = int(wait_for(lines, "E2E LANGPORT", 90).split()[-1])

    # Found over mDNS, by its service type alone.
    assert found.event.wait(20), f"no {SERVICE_TYPE} service seen:\n{''.join(lines)[-3000:]}"
    deadline = time.monotonic() + 10
    while f"Breather {NAME}.{SERVICE_TYPE}" not in found.added and time.monotonic() < deadline:
        time.sleep(0.1)
    info = found.added.get(f"Breather {NAME}.{SERVICE_TYPE}")
    assert info is not None, f"services seen: {list(found.added)}"
    assert info.port == port and "127.0.0.1" in info.parsed_addresses()

    status, body = get(info.port, "/?HOST_INFO")
    assert status == 200
    host = json.loads(body)
    assert host["NAME"] == f"Breather {NAME}" and host["OSC_PORT"] == language_port
    assert host["OSC_TRANSPORT"] == "UDP" and host["EXTENSIONS"]["VALUE"]

    status, body = get(port, "/")
    assert status == 200
    tree = json.loads(body)
    character = tree["CONTENTS"]["breather"]["CONTENTS"][NAME]
    assert character["FULL_PATH"] == f"/breather/{NAME}"
    names = set(character["CONTENTS"])
    assert names == set(MIRROR_VALUES) | set(MIRROR_FORMAT_EVENTS["values"])
    for value in MIRROR_VALUES:
        node = character["CONTENTS"][value]
        assert node["FULL_PATH"] == mirror_address(NAME, value) and node["TYPE"] == "f" and node["ACCESS"] == 1
        low, high = node["RANGE"][0]["MIN"], node["RANGE"][0]["MAX"]
        assert low < high and len(node["UNIT"]) == 1
    assert character["CONTENTS"]["neck"]["UNIT"] == ["angle.degree"]
    assert character["CONTENTS"]["state"]["RANGE"] == [{"MIN": 0, "MAX": 3}]
    assert character["CONTENTS"]["lung"]["RANGE"][0]["MIN"] < 0 < character["CONTENTS"]["lung"]["RANGE"][0]["MAX"]
    ranges = {v: character["CONTENTS"][v]["RANGE"][0] for v in MIRROR_VALUES}

    browse_with_python_oscquery(published["zeroconf"])

    # Bad requests: a clear answer, and the server goes on.
    status, message = get(port, f"/breather/{NAME}/liver")
    assert status == 404 and "liver" in message
    status, message = get(port, f"/breather/{NAME}/lung?COLOUR")
    assert status == 400 and "COLOUR" in message
    assert get(port, "/", host="evil.example:80")[0] == 403

    # Speak, and follow: HTTP VALUE polls, and a LISTEN on the WebSocket.
    with connect(f"ws://127.0.0.1:{port}/", open_timeout=5) as ws:
        ws.send(json.dumps({"COMMAND": "LISTEN", "DATA": mirror_address(NAME, "lung")}))
        go = OscMessageBuilder(f"/breather/{NAME}/go").build().dgram
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(go, ("127.0.0.1", language_port))
        polled: dict[str, list[float]] = {v: [] for v in MIRROR_VALUES}
        streamed: list[tuple[float | None, float]] = []
        deadline = time.monotonic() + 60
        while not any("E2E SPOKEN" in line for line in lines) and time.monotonic() < deadline:
            for value in MIRROR_VALUES:
                status, body = get(port, f"{mirror_address(NAME, value)}?VALUE")
                if status == 200:
                    polled[value].append(json.loads(body)["VALUE"][0])
            try:
                while True:
                    data = ws.recv(timeout=0.01)
                    assert isinstance(data, bytes), "LISTEN sends binary OSC"
                    for tag, osc in timed_messages(data):
                        streamed.append((tag, osc.params[0]))
            except TimeoutError:
                pass
    assert any("E2E SPOKEN" in line for line in lines), "".join(lines)[-3000:]
    for value in ("lung", "thorax", "abdomen", "mouth"):
        assert len(set(polled[value])) > 5, f"VALUE of {value} changes while the character speaks: {polled[value][:20]}"
    assert {State.INSPIRATION, State.EXPIRATION} <= set(polled["state"]), "the state breathes in and speaks"
    for value, seen in polled.items():
        assert all(ranges[value]["MIN"] - 1e-6 <= x <= ranges[value]["MAX"] + 1e-6 for x in seen), \
            f"{value} stays within its RANGE {ranges[value]}: {min(seen)} .. {max(seen)}"
    assert len(streamed) > 60 and all(tag is not None for tag, _ in streamed), "LISTEN streams time-tagged frames"
    assert len({x for _, x in streamed}) > 10

    wait_for(lines, "E2E DONE", 30)
    published["proc"].wait(10)
    output = "".join(lines)
    refused = [line for line in lines if "E2E REFUSED" in line]
    assert len(refused) == 4 and sum("1..65535" in line for line in refused) == 3, refused
    assert "nonsense" in refused[3] and "output format" in refused[3]
    assert "E2E CLIENTS AFTER REFUSALS 0" in output
    assert "cannot serve OSCQuery" in output and "Address already in use" in output
    assert "E2E BUSY running false clients 0" in output
    assert "E2E UNPUBLISHED clients 0" in output
    with pytest.raises(OSError):
        get(port, "/")  # the process is gone
    deadline = time.monotonic() + 5
    while f"Breather {NAME}.{SERVICE_TYPE}" not in found.removed and time.monotonic() < deadline:
        time.sleep(0.1)
    assert f"Breather {NAME}.{SERVICE_TYPE}" in found.removed, "the service is withdrawn"
