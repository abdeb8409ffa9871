"""The live page serving a replay: the same server and page (`server.LiveServer`), fed by a
`ReplaySession` at the time the replay's clock shows, plus a time slider and speed control.

    GET  /replay/state   {"t", "start", "end", "speed", "playing"} (run time, unix seconds)
    POST /replay/play    {}                   play from where it is (from the start at the end)
    POST /replay/pause   {}
    POST /replay/seek    {"t": UNIX} or {"s": SECONDS_SINCE_START}
    POST /replay/speed   {"speed": X}         0.1 <= X <= 20
    GET  /replay.js      the slider's script, added to the live page's own

POSTs need the page's token header like the live page's buttons (`server.TOKEN_HEADER`); a
malformed body is a 400 with the reason. The operator buttons answer "not available": a
replay commands no one. Every snapshot carries the clock under "replay", and a seek makes the
next event-stream message a full snapshot (the model was rebuilt at another time).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from importlib import resources
from typing import Any

from aiohttp import web

from swarmot.live.model import Cursor, LiveModel
from swarmot.live.replay import PlayClock
from swarmot.live.replay_session import ReplaySession
from swarmot.live.server import LiveServer, _refuse

SCRIPT = "replay.js"


class ReplayShared:
    """What the server reads (`snapshot`, `model`), with the run time taken from the clock."""

    def __init__(self, session: ReplaySession, *, speed: float = 1.0, playing: bool = True,
                 wall: Callable[[], float] = time.time) -> None:
        self.session = session
        self.wall = wall
        self.clock = PlayClock(session.start, session.end)
        self.clock.set_speed(speed, wall())
        if playing:
            self.clock.play(wall())
        self.generation = 0
        self.lock = threading.Lock()

    @property
    def model(self) -> LiveModel:
        return self.session.player.model

    def snapshot(self, wall_t: float, cursor: Cursor | None = None) -> dict[str, Any]:
        """The page's snapshot at the run time the clock shows at wall time `wall_t`."""
        with self.lock:
            if cursor is not None and cursor.get("generation") != self.generation:
                cursor = None
            state = self.clock.state(wall_t)
            snap = self.session.snapshot(state["t"], cursor)
            snap["replay"].update(state)
            snap["cursor"]["generation"] = self.generation
            return snap

    def state(self) -> dict[str, Any]:
        with self.lock:
            return self.clock.state(self.wall())

    def play(self) -> None:
        with self.lock:
            at_end = self.clock.now(self.wall()) >= self.clock.end
            self.clock.play(self.wall())
            if at_end:
                self.generation += 1

    def pause(self) -> None:
        with self.lock:
            self.clock.pause(self.wall())

    def seek(self, t: float) -> None:
        with self.lock:
            self.clock.seek(t, self.wall())
            self.generation += 1

    def set_speed(self, speed: float) -> None:
        with self.lock:
            self.clock.set_speed(speed, self.wall())


def _number(body: dict[str, Any], key: str) -> float | None:
    value = body.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


class ReplayServer(LiveServer):
    """`LiveServer` with the replay's endpoints and script; no operator controls."""

    def __init__(self, shared: ReplayShared, **kwargs: Any) -> None:
        super().__init__(shared, None, **kwargs)  # type: ignore[arg-type]  # the snapshot/model protocol
        self.replay = shared
        self._index = self._index.replace("</body>", f'<script src="/{SCRIPT}"></script>\n</body>')
        self._script = resources.files("swarmot.live").joinpath("static", SCRIPT).read_text(encoding="utf-8")

    def app(self) -> web.Application:
        app = super().app()
        app.router.add_get(f"/{SCRIPT}", self._replay_script)
        app.router.add_get("/replay/state", self._replay_state)
        app.router.add_post("/replay/play", self._replay_post)
        app.router.add_post("/replay/pause", self._replay_post)
        app.router.add_post("/replay/seek", self._replay_post)
        app.router.add_post("/replay/speed", self._replay_post)
        return app

    async def _replay_script(self, request: web.Request) -> web.Response:
        return web.Response(text=self._script, content_type="application/javascript",
                            headers={"Cache-Control": "no-store"})

    async def _replay_state(self, request: web.Request) -> web.Response:
        return web.json_response(self.replay.state())

    async def _replay_post(self, request: web.Request) -> web.Response:
        if not self._authorised(request):
            return _refuse(403, "missing or wrong X-Swarmot-Token (open the page the replay printed)")
        body = await self._body(request)
        if isinstance(body, web.Response):
            return body
        action = request.path.rsplit("/", 1)[-1]
        if action in ("play", "pause"):
            if body:
                return _refuse(400, f"{action} takes no arguments, got {sorted(body)}")
            self.replay.play() if action == "play" else self.replay.pause()
        elif action == "seek":
            clock = self.replay.clock
            if set(body) == {"t"} and (t := _number(body, "t")) is not None:
                target = t
            elif set(body) == {"s"} and (s := _number(body, "s")) is not None:
                target = clock.start + s
            else:
                return _refuse(400, 'seek needs {"t": unix seconds} or {"s": seconds since the start}')
            self.replay.seek(target)
        else:
            speed = _number(body, "speed")
            if set(body) != {"speed"} or speed is None:
                return _refuse(400, 'speed needs {"speed": X}')
            try:
                self.replay.set_speed(speed)
            except ValueError as exc:
                return _refuse(400, str(exc))
        return web.json_response({"ok": True, **self.replay.state()})


__all__ = ["SCRIPT", "ReplayServer", "ReplayShared"]
