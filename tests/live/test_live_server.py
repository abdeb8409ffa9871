"""The live page's server over real loopback sockets: the page and its files, the event stream's
rate and increments, the buttons behind the per-run token, and every refusal (400, 403, 413,
501, 503) while a feeder thread keeps feeding the model as the runner's flight loop would."""

from __future__ import annotations

import http.client
import json
import socket
import threading
import time
from collections.abc import Iterator
from urllib.parse import urlparse

import pytest

from swarmot.live.controls import NOT_AVAILABLE, ControlRefused, Controls
from swarmot.live.model import LiveModel
from swarmot.live.server import MAX_BODY, TOKEN_HEADER, LiveError, LiveServer, parse_live
from swarmot.live.shared import SharedModel
from swarmot.mission import load_mission
from swarmot.runner.bundled import resolve_mission

KEY = bytes(range(32))
MISSION = load_mission(resolve_mission("default"))


class RecordingControls:
    """A stand-in for the runner's operator module: records what the buttons asked."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def return_all(self) -> str:
        self.calls.append(("return_all",))
        return "return to launch sent to 3 drones"

    def land(self, drone: int) -> str:
        self.calls.append(("land", drone))
        if drone == 3:
            raise ControlRefused("UAV 3 is not in the air")
        return f"land sent to UAV {drone}"


class Feeder:
    """Feeds the model from another thread at 10 Hz, as the runner's loop does, and records how
    late each turn was (the flight must not be slowed by the page)."""

    def __init__(self, shared: SharedModel) -> None:
        self.shared = shared
        self.late: list[float] = []
        self.turns = 0
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        k = 0
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self.shared.feeding() as m:
                for d in m.drones:
                    m.on_position(d, time.time(), float(k % 100), float(d), 20.0, in_air=True)
            k += 1
            self.turns += 1
            next_t += 0.1
            time.sleep(max(0.0, next_t - time.monotonic()))
            self.late.append(time.monotonic() - next_t)

    def __enter__(self) -> Feeder:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self.thread.join(2)


@pytest.fixture
def served() -> Iterator[tuple[LiveServer, RecordingControls]]:
    controls = RecordingControls()
    server = LiveServer(SharedModel(LiveModel(MISSION, key=KEY)), controls, max_streams=3, max_requests=12,
                        max_connections=40)
    server.start()
    try:
        yield server, controls
    finally:
        server.stop()


def request(server: LiveServer, method: str, path: str, body: bytes | None = None,
            headers: dict | None = None) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


def post(server: LiveServer, path: str, body: bytes = b"{}", token: str | None = "ok") -> tuple[int, dict]:
    headers = {"Content-Type": "application/json"}
    if token is not None:
        headers[TOKEN_HEADER] = server.token if token == "ok" else token
    status, raw = request(server, "POST", path, body, headers)
    return status, json.loads(raw)


def test_the_page_carries_this_runs_token_and_its_files_are_served(served):
    server, _ = served
    status, page = request(server, "GET", "/")
    assert status == 200 and server.token.encode() in page and b"__SWARMOT_TOKEN__" not in page
    for name in ("/app.js", "/style.css"):
        status, body = request(server, "GET", name)
        assert status == 200 and len(body) > 500
    assert request(server, "GET", "/nothing")[0] == 404
    status, raw = request(server, "GET", "/state")
    snap = json.loads(raw)
    assert status == 200 and snap["full"] and snap["mission"]["name"] == MISSION.name
    assert LiveServer(SharedModel(LiveModel(MISSION, key=KEY))).token != server.token  # per run


@pytest.mark.realtime  # a rate in real time: on a host loaded far beyond its cores it slips
def test_the_stream_sends_a_full_snapshot_then_increments_at_two_hertz(served):
    server, _ = served
    with Feeder(server.shared):
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        conn.request("GET", "/events")
        r = conn.getresponse()
        assert r.status == 200 and r.getheader("Content-Type") == "text/event-stream"
        start = time.monotonic()
        messages = []
        while len(messages) < 5:
            line = r.fp.readline()
            if line.startswith(b"data: "):
                messages.append(json.loads(line[6:]))
        elapsed = time.monotonic() - start
        conn.close()
    assert messages[0]["full"] and "mission" in messages[0]
    assert not any(m["full"] for m in messages[1:]) and all("mission" not in m for m in messages[1:])
    assert 4 / elapsed >= 1.8  # four periods after the first message: at least ~2 Hz
    # an increment carries only the track points added since the last message (a few per drone)
    assert all(len(d["track"]) <= 8 for m in messages[1:] for d in m["drones"])
    assert any(d["track"] for d in messages[-1]["drones"])


def test_buttons_need_the_token(served):
    server, controls = served
    for token in (None, "", "forged", server.token[:-1]):
        for path, body in (("/control/return_all", b"{}"), ("/control/land", b'{"drone": 1}')):
            status, reply = post(server, path, body, token=token)
            assert status == 403 and not reply["ok"] and TOKEN_HEADER in reply["text"]
    assert controls.calls == []


def test_buttons_reach_the_controls_and_show_their_answer(served):
    server, controls = served
    assert post(server, "/control/return_all") == (200, {"ok": True, "text": "return to launch sent to 3 drones"})
    assert post(server, "/control/return_all", b"") == (200, {"ok": True, "text": "return to launch sent to 3 drones"})
    assert post(server, "/control/land", b'{"drone": 2}') == (200, {"ok": True, "text": "land sent to UAV 2"})
    assert post(server, "/control/land", b'{"drone": 3}') == (502, {"ok": False, "text": "UAV 3 is not in the air"})
    assert controls.calls == [("return_all",), ("return_all",), ("land", 2), ("land", 3)]
    assert isinstance(controls, Controls)


@pytest.mark.parametrize(("path", "body", "reason"), [
    ("/control/land", b"{", "not JSON"),
    ("/control/land", b"\xff\xfe", "not JSON"),
    ("/control/land", b"[1]", "JSON object"),
    ("/control/land", b"{}", '{"drone": N}'),
    ("/control/land", b'{"drone": "2"}', '{"drone": N}'),
    ("/control/land", b'{"drone": true}', '{"drone": N}'),
    ("/control/land", b'{"drone": 2, "now": 1}', '{"drone": N}'),
    ("/control/land", b'{"drone": 77}', "not in the mission"),
    ("/control/return_all", b'{"drone": 1}', "no arguments"),
])
def test_malformed_commands_get_400_with_the_reason(served, path, body, reason):
    server, controls = served
    status, reply = post(server, path, body)
    assert status == 400 and not reply["ok"] and reason in reply["text"]
    assert controls.calls == []


def test_a_body_over_the_cap_gets_413_and_a_wrong_method_405(served):
    server, controls = served
    status, _ = request(server, "POST", "/control/land", b"{" + b" " * (MAX_BODY + 10) + b'"drone": 1}',
                        {TOKEN_HEADER: server.token, "Content-Type": "application/json"})
    assert status == 413 and controls.calls == []
    assert request(server, "GET", "/control/land")[0] == 405
    assert request(server, "POST", "/state")[0] == 405


def test_without_an_operator_module_the_buttons_say_so_and_never_succeed():
    server = LiveServer(SharedModel(LiveModel(MISSION, key=KEY)), None)
    with server:
        for path, body in (("/control/return_all", b"{}"), ("/control/land", b'{"drone": 1}')):
            assert post(server, path, body) == (501, {"ok": False, "text": NOT_AVAILABLE})


def test_garbage_on_the_socket_gets_400_and_the_server_stays_up(served):
    server, _ = served
    for junk in (b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03" + b"\x00" * 40 + b"\r\n\r\n",
                 b"GET / HTTP/9.9\r\n\r\n", b"POST /control/land HTTP/1.1\r\nContent-Length: -5\r\n\r\n"):
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
            s.sendall(junk)
            reply = s.recv(200)
        assert reply.startswith(b"HTTP/1.") and b" 400 " in reply.split(b"\r\n")[0], reply
    assert request(server, "GET", "/state")[0] == 200


@pytest.mark.realtime  # the feeder's timing in real time
def test_a_flood_of_viewers_and_connections_is_refused_with_503_and_the_feed_goes_on(served):
    server, _ = served
    with Feeder(server.shared) as feeder:
        streams = []
        for _ in range(server.max_streams):  # the viewers the server allows
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
            conn.request("GET", "/events")
            r = conn.getresponse()
            assert r.status == 200
            r.fp.readline()
            streams.append(conn)
        assert request(server, "GET", "/events")[0] == 503  # one more viewer
        slow = []
        for _ in range(20):  # requests that never finish their body hold a slot each
            s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
            s.sendall(b"POST /control/land HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n"
                      + f"{TOKEN_HEADER}: {server.token}\r\n\r\n".encode())
            slow.append(s)
        time.sleep(0.5)
        status, raw = request(server, "GET", "/state")
        assert status == 503 and b"too many requests" in raw
        idle = [socket.create_connection(("127.0.0.1", server.port), timeout=5) for _ in range(300)]
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:  # beyond max_connections
            s.sendall(b"GET /state HTTP/1.1\r\nHost: x\r\n\r\n")
            assert s.recv(100).startswith(b"HTTP/1.1 503")
        assert server.refused >= 200  # most of the 300 (how many got in first depends on timing)
        for s in idle + slow:
            s.close()
        for c in streams:
            c.close()
        deadline = time.monotonic() + 5
        while request(server, "GET", "/state")[0] != 200:
            assert time.monotonic() < deadline, "the server did not recover after the flood"
            time.sleep(0.1)
        turns = feeder.turns
        time.sleep(0.5)
        assert feeder.turns > turns  # the run's feeding never stopped
    late = sorted(feeder.late)
    p95 = late[int(0.95 * (len(late) - 1))]
    assert p95 < 0.25, f"the feeding loop was held up: p95 {p95:.3f} s late (a 0.1 s loop)"


def test_a_taken_address_is_one_line_and_port_zero_picks_a_free_one(served):
    server, _ = served
    assert urlparse(server.url).port == server.port != 0 and server.url.startswith("http://127.0.0.1:")
    clash = LiveServer(SharedModel(LiveModel(MISSION, key=KEY)), host="127.0.0.1", port=server.port)
    with pytest.raises(LiveError, match=f"cannot serve the live page on 127.0.0.1:{server.port}"):
        clash.start()


@pytest.mark.parametrize(("text", "expected"), [("127.0.0.1:8080", ("127.0.0.1", 8080)), ("0.0.0.0:0", ("0.0.0.0", 0)),
                                                 ("[::1]:9000", ("::1", 9000)), ("localhost:1", ("localhost", 1))])
def test_parse_live(text, expected):
    assert parse_live(text) == expected


@pytest.mark.parametrize(("text", "message"), [("8080", "HOST:PORT"), (":8080", "HOST:PORT"), ("h:x", "not a number"),
                                                ("h:70000", "outside 0..65535"), ("h:-1", "outside")])
def test_parse_live_refuses(text, message):
    with pytest.raises(ValueError, match=message):
        parse_live(text)
