"""PROTOCOL.md's tables and ``protocol`` say the same; the messages parse and build as they say."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from oscclient import message
from pythonosc.osc_message import OscMessage

from breather import protocol
from breather.protocol import (
    ErrorCode,
    ErrorReply,
    GroupReply,
    GroupRequest,
    Ping,
    Pong,
    RequestError,
    TextLoad,
    parse_request,
)
from breather.sidecar import service, texts

PROTOCOL_MD = Path(__file__).parents[2] / "python" / "PROTOCOL.md"


def table(heading: str) -> list[list[str]]:
    """The rows of the table under a '## heading' of PROTOCOL.md, cells without their backquotes."""
    section = PROTOCOL_MD.read_text().split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    assert len(rows) > 2, f"no table under {heading}"
    return [[cell.strip().strip("`") for cell in row.strip("|").split("|")] for row in rows[2:]]


def fields(cell: str) -> list[list[str]]:
    return [name_type.split(":") for name_type in cell.split()]


def test_the_requests_table_is_the_protocol():
    rows = table("Requests")
    assert {address: fields(args) for address, args, _ in rows} == protocol.describe()["requests"]
    replies = protocol.describe()["replies"]
    assert all(reply in replies for _, _, reply in rows)


def test_the_replies_table_is_the_protocol():
    assert {address: fields(args) for address, args in table("Replies")} == protocol.describe()["replies"]


def test_the_error_codes_and_statuses_are_the_protocol():
    assert [row[0] for row in table("Errors")] == protocol.describe()["errors"]
    assert [row[0] for row in table("Statuses")] == protocol.describe()["statuses"]


def test_the_limits_in_the_text_are_the_codes():
    text = PROTOCOL_MD.read_text()
    assert f"({protocol.MAX_TEXT_BYTES} bytes)" in text
    assert f"at most {service.MAX_PENDING_GROUPS} group requests" in text
    assert f"{service.MAX_PENDING_GROUPS} group requests are pending" in text
    assert f"At most {service.MAX_QUEUED_REQUESTS} requests wait" in text
    assert f"at most {texts.MAX_TEXTS} texts and {texts.MAX_HELD_BYTES // 2**20} MiB" in text
    assert f"1 to {texts.MAX_TEXT_ID} letters" in text


def test_every_request_starts_with_its_id_and_reply_port():
    for address, request_fields in protocol.describe()["requests"].items():
        assert request_fields[:2] == [["id", "i"], ["replyPort", "i"]], address
    for address, reply_fields in protocol.describe()["replies"].items():
        assert reply_fields[0] == ["id", "i"], address


def test_the_description_is_plain_json():
    described = protocol.describe()
    assert json.loads(json.dumps(described)) == described
    assert described["states"] == {"idle": 0, "inspiration": 1, "expiration": 2, "hold": 3}


def test_wire_names_are_camel_case():
    assert [protocol.wire_name(n) for n in ("id", "reply_port", "speech_start", "break_", "max_text_bytes")] == [
        "id", "replyPort", "speechStart", "break", "maxTextBytes"]
    assert re.fullmatch(r"[a-z][a-zA-Z]*", "".join(n for kind in protocol.REPLIES.values() for n, _ in kind.FIELDS))


def test_a_message_builds_and_parses_back():
    reply = GroupReply(7, "t", "ok", 0, 12, 3, "word", "Hello there", "/x.wav", 1.5, 0.25, 1.25, "", "/x.mouth.wav")
    built = reply.to_message()
    assert built.address == "/breather/group/reply"
    assert OscMessage(built.dgram).params[6] == "word"
    assert GroupReply.parse(OscMessage(built.dgram)) == reply
    assert reply.as_dict()["break"] == "word" and reply.as_dict()["speechStart"] == 0.25
    pong = Pong(1, "0.1", 42, "/inbox", protocol.MAX_TEXT_BYTES)
    assert [t for t in pong.to_message().dgram.split(b"\0") if t.startswith(b",")] == [b",isisi"]


def test_parsing_checks_count_and_types():
    assert parse_request("/breather/ping", (1, 0)) == Ping(1, 0)
    group = parse_request("/breather/group", (1, 0, "t", 0, 14, 28, "", "", 175, 1, "", "", 7))
    assert isinstance(group, GroupRequest) and group.length_utterance == 14.0 and group.seed == 7
    bad = [("/breather/ping", (1,)), ("/breather/ping", (1, 0, 2)), ("/breather/ping", (1.0, 0)),
           ("/breather/ping", (True, 0)), ("/breather/ping", (1, 65536)), ("/breather/ping", (1, -1)),
           ("/breather/text/load", (1, 0, "t", "f", "3")), ("/breather/text/load", (1, 0, "t", b"f", 3)),
           ("/breather/group", (1, 0, "t", 0, float("nan"), 28.0, "", "", 175.0, 1.0, "", "", 1)),
           ("/breather/group", (1, 0, "t", 0, "14", 28.0, "", "", 175.0, 1.0, "", "", 1)),
           ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "")),
           ("/breather/group", (1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "", 1.0))]
    for address, args in bad:
        with pytest.raises(RequestError) as error:
            parse_request(address, args)
        assert error.value.code == ErrorCode.BAD_REQUEST, (address, args)
    with pytest.raises(RequestError) as error:
        parse_request("/breather/p*ng", (1, 0))
    assert error.value.code == ErrorCode.UNKNOWN_ADDRESS
    with pytest.raises(RequestError, match="expected /breather/pong"):
        Pong.parse(ErrorReply(1, "busy", "x").to_message())


def test_the_test_clients_datagrams_are_the_protocols():
    assert message("/breather/text/load", 1, 0, "t", "f.txt", 5) == TextLoad(1, 0, "t", "f.txt", 5).to_message().dgram
    request = GroupRequest(1, 0, "t", 0, 14.0, 28.0, "", "", 175.0, 1.0, "", "", 1)
    assert message(GroupRequest.ADDRESS, *request.args()) == request.to_message().dgram
