"""The live page's web shell: aiohttp in its own thread and event loop, beside the runner's
synchronous flight loop (`runner/mission_run.py` sleeps in `time.sleep`, so the page cannot
share its loop; a thread keeps the flight's timing its own, and the model's lock is held only to
read a snapshot, never while encoding or writing).

    GET  /                    the page (index.html with this run's token in a <meta> tag)
    GET  /app.js, /style.css  the page's script and style (package data, no CDN)
    GET  /state               one full snapshot (JSON)
    GET  /events              server-sent events: a full snapshot, then increments at `rate_hz`
    POST /control/return_all  body {} or empty        -> Controls.return_all()
    POST /control/land        body {"drone": N}        -> Controls.land(N)

Bounds: at most `max_connections` open sockets (idle ones too; beyond: 503 and closed at once),
`max_streams` event streams and `max_requests` requests in flight (beyond: 503, the run goes
on); request bodies over `max_body` bytes: 413; a malformed body or an unknown drone: 400 with
the reason; a POST without the header `X-Swarmot-Token` equal to this
run's random token: 403 (a cross-site page can make a browser POST, but cannot read our page
to learn the token, nor set a custom header without our CORS consent, which we never give).
"""

from __future__ import annotations

import asyncio
import json
import secrets
import threading
import time
from collections.abc import Awaitable, Callable
from importlib import resources
from typing import Any

from aiohttp import web

from swarmot.live.controls import NOT_AVAILABLE, ControlRefused, Controls
from swarmot.live.shared import SharedModel

DEFAULT_HOST = "127.0.0.1"
RATE_HZ = 2.0
MAX_STREAMS = 8
MAX_REQUESTS = 32
MAX_BODY = 1024  # the largest legal body is {"drone": 65535}
MAX_CONNECTIONS = 64  # open sockets, idle ones too: a flood must not take the runner's file descriptors
KEEPALIVE_S = 15.0
BUSY = (b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nConnection: close\r\n"
        b"Content-Length: 34\r\n\r\ntoo many connections to the page\r\n")
TOKEN_HEADER = "X-Swarmot-Token"
TOKEN_PLACEHOLDER = "__SWARMOT_TOKEN__"
STATIC = {"app.js": "application/javascript", "style.css": "text/css"}


class LiveError(RuntimeError):
    """The page cannot be served (the address is taken, not ours); one line for the user."""


def parse_live(text: str) -> tuple[str, int]:
    """`HOST:PORT` (`--live`): an address to bind; port 0 picks a free one."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"--live {text!r}: expected HOST:PORT, e.g. 127.0.0.1:8080 (port 0: any free port)")
    host = host.strip("[]")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--live {text!r}: port {port!r} is not a number") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"--live {text!r}: port {number} is outside 0..65535")
    return host, number


def _static(name: str) -> str:
    return resources.files("swarmot.live").joinpath("static", name).read_text(encoding="utf-8")


def _refuse(status: int, reason: str) -> web.Response:
    return web.json_response({"ok": False, "text": reason}, status=status)


class _Busy(asyncio.Protocol):
    """The answer to a connection beyond `max_connections`: 503, then closed."""

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.WriteTransport)
        transport.write(BUSY)
        transport.close()


class LiveServer:
    """Serves one run's page. `start()` binds and returns the URL; `stop()` ends it."""

    def __init__(self, shared: SharedModel, controls: Controls | None = None, *, host: str = DEFAULT_HOST,
                 port: int = 0, rate_hz: float = RATE_HZ, max_streams: int = MAX_STREAMS,
                 max_requests: int = MAX_REQUESTS, max_body: int = MAX_BODY,
                 max_connections: int = MAX_CONNECTIONS,
                 clock: Callable[[], float] = time.time) -> None:
        self.shared = shared
        self.controls = controls
        self.host, self.port = host, port
        self.rate_hz = rate_hz
        self.max_streams, self.max_requests, self.max_body = max_streams, max_requests, max_body
        self.max_connections = max_connections
        self.clock = clock
        self.token = secrets.token_urlsafe(24)
        self.streams = 0
        self.in_flight = 0
        self.refused = 0  # requests answered 503 (too many)
        self.sent_bytes = 0  # event-stream bytes written, all clients
        self.sent_messages = 0
        self.last_message_bytes: dict[str, int] = {}  # "full" / "increment" -> size of the latest
        self._index = _static("index.html").replace(TOKEN_PLACEHOLDER, self.token)
        self._files = {name: _static(name) for name in STATIC}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._stopping: asyncio.Event | None = None
        self._listening: asyncio.Server | None = None
        self.url = ""

    # -- the app ----------------------------------------------------------------------------

    def app(self) -> web.Application:
        """The aiohttp application (tests drive it with aiohttp's test client too)."""
        app = web.Application(client_max_size=self.max_body, middlewares=[self._bounded])
        app.router.add_get("/", self._page)
        for name in STATIC:
            app.router.add_get(f"/{name}", self._file)
        app.router.add_get("/favicon.ico", self._no_icon)
        app.router.add_get("/state", self._state)
        app.router.add_get("/events", self._events)
        app.router.add_post("/control/return_all", self._return_all)
        app.router.add_post("/control/land", self._land)
        return app

    @web.middleware
    async def _bounded(self, request: web.Request,
                       handler: Callable[[web.Request], Awaitable[web.StreamResponse]]) -> web.StreamResponse:
        if self.in_flight >= self.max_requests:
            self.refused += 1
            return _refuse(503, f"too many requests in flight (at most {self.max_requests}); try again")
        self.in_flight += 1
        try:
            return await handler(request)
        finally:
            self.in_flight -= 1

    async def _page(self, request: web.Request) -> web.Response:
        return web.Response(text=self._index, content_type="text/html",
                            headers={"Cache-Control": "no-store", "X-Frame-Options": "DENY",
                                     "Content-Security-Policy": "default-src 'self'; frame-ancestors 'none'"})

    async def _file(self, request: web.Request) -> web.Response:
        name = request.path.lstrip("/")
        return web.Response(text=self._files[name], content_type=STATIC[name], headers={"Cache-Control": "no-store"})

    async def _no_icon(self, request: web.Request) -> web.Response:
        return web.Response(status=204)

    async def _state(self, request: web.Request) -> web.Response:
        snap = self.shared.snapshot(self.clock())
        return web.Response(text=json.dumps(snap, separators=(",", ":")), content_type="application/json")

    async def _events(self, request: web.Request) -> web.StreamResponse:
        if self.streams >= self.max_streams:
            self.refused += 1
            return _refuse(503, f"too many viewers (at most {self.max_streams}); close another page")
        self.streams += 1
        try:
            response = web.StreamResponse(headers={"Content-Type": "text/event-stream", "Cache-Control": "no-store",
                                                   "X-Accel-Buffering": "no"})
            await response.prepare(request)
            cursor: dict[str, Any] | None = None
            period = 1.0 / self.rate_hz
            while self._stopping is None or not self._stopping.is_set():
                snap = self.shared.snapshot(self.clock(), cursor)
                cursor = snap.pop("cursor")
                data = json.dumps(snap, separators=(",", ":"))
                message = f"data: {data}\n\n".encode()
                self.last_message_bytes["full" if snap["full"] else "increment"] = len(message)
                try:
                    await response.write(message)
                except (ConnectionResetError, ConnectionError, RuntimeError):
                    break
                self.sent_bytes += len(message)
                self.sent_messages += 1
                await asyncio.sleep(period)
            return response
        finally:
            self.streams -= 1

    def _authorised(self, request: web.Request) -> bool:
        given = request.headers.get(TOKEN_HEADER, "")
        return secrets.compare_digest(given.encode(), self.token.encode())

    async def _command(self, request: web.Request, call: Callable[[Controls], str]) -> web.Response:
        controls = self.controls
        if controls is None:
            return _refuse(501, NOT_AVAILABLE)
        try:
            text = await asyncio.get_running_loop().run_in_executor(None, call, controls)
        except ControlRefused as exc:
            return _refuse(502, str(exc) or "refused")
        except Exception as exc:  # noqa: BLE001 - an operator module's bug is shown, not a crash of the run
            return _refuse(500, f"the command failed: {type(exc).__name__}: {exc}")
        return web.json_response({"ok": True, "text": str(text)})

    async def _body(self, request: web.Request) -> dict[str, Any] | web.Response:
        try:
            raw = await request.read()
        except web.HTTPRequestEntityTooLarge:
            return _refuse(413, f"request body over {self.max_body} bytes")
        if not raw.strip():
            return {}
        try:
            body = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            return _refuse(400, f"the body is not JSON: {exc}")
        if not isinstance(body, dict):
            return _refuse(400, "the body must be a JSON object")
        return body

    async def _return_all(self, request: web.Request) -> web.Response:
        if not self._authorised(request):
            return _refuse(403, f"missing or wrong {TOKEN_HEADER} (open the page this run printed)")
        body = await self._body(request)
        if isinstance(body, web.Response):
            return body
        if body:
            return _refuse(400, f"return_all takes no arguments, got {sorted(body)}")
        return await self._command(request, lambda c: c.return_all())

    async def _land(self, request: web.Request) -> web.Response:
        if not self._authorised(request):
            return _refuse(403, f"missing or wrong {TOKEN_HEADER} (open the page this run printed)")
        body = await self._body(request)
        if isinstance(body, web.Response):
            return body
        drone = body.get("drone")
        if set(body) != {"drone"} or isinstance(drone, bool) or not isinstance(drone, int):
            return _refuse(400, 'land needs {"drone": N}, N a drone id of the mission')
        if drone not in self.shared.model.drones:
            return _refuse(400, f"drone {drone} is not in the mission "
                                f"(ids {min(self.shared.model.drones)}..{max(self.shared.model.drones)})")
        return await self._command(request, lambda c: c.land(drone))

    # -- the thread -------------------------------------------------------------------------

    def start(self, timeout_s: float = 10.0) -> str:
        """Bind and serve in a daemon thread; returns the page's URL. Raises LiveError."""
        ready = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self._bind())
            except BaseException as exc:  # noqa: BLE001 - reported to start()'s caller
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            try:
                loop.run_forever()
            finally:
                pending = asyncio.all_tasks(loop)
                for task in pending:
                    task.cancel()
                loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
                loop.close()

        self._thread = threading.Thread(target=run, name="swarmot-live", daemon=True)
        self._thread.start()
        if not ready.wait(timeout_s):
            raise LiveError(f"the live page did not start within {timeout_s:g} s")
        if failure:
            exc = failure[0]
            detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise LiveError(f"cannot serve the live page on {self.host}:{self.port}: {detail}")
        return self.url

    async def _bind(self) -> None:
        self._stopping = asyncio.Event()
        self._runner = web.AppRunner(self.app(), handle_signals=False, access_log=None, shutdown_timeout=1.0,
                                     keepalive_timeout=KEEPALIVE_S)
        await self._runner.setup()
        server = self._runner.server
        assert server is not None

        def protocol() -> asyncio.BaseProtocol:
            if len(server.connections) >= self.max_connections:
                self.refused += 1
                return _Busy()
            return server()

        loop = asyncio.get_running_loop()
        self._listening = await loop.create_server(protocol, self.host, self.port, backlog=64)
        host, port = self._listening.sockets[0].getsockname()[:2]
        self.port = int(port)
        shown = f"[{host}]" if ":" in str(host) else host
        self.url = f"http://{shown}:{self.port}/"

    async def _unbind(self) -> None:
        if self._stopping is not None:
            self._stopping.set()
        if self._listening is not None:
            self._listening.close()
        if self._runner is not None:
            await self._runner.cleanup()

    def stop(self) -> None:
        """Close every connection and end the thread (the page shows "reconnecting")."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return
        try:
            asyncio.run_coroutine_threadsafe(self._unbind(), loop).result(5.0)
        except Exception:  # noqa: BLE001 - stopping goes on whatever the cleanup met
            pass
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5.0)

    def __enter__(self) -> LiveServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


__all__ = ["DEFAULT_HOST", "LiveError", "LiveServer", "parse_live"]
