"""The console's web server: the page, and a websocket per page on the run's live interface.

`ConsoleServer(program, live, ("127.0.0.1", 0)).start()` serves, on loopback unless told
another address, in a thread of its own (uvicorn, Starlette): `/` the page, `/ws` the
protocol of protocol.py. Each page is a client of the live run (backends/live.py) of its own:
its scope is a sample list bound beside XCP's and the other pages', its writes are the same
staged, checked writes as a calibration's. Values go to the page in their display units (the
units of the A2L: xcp/memory.py's map), and a page's value comes back in them.
"""

from __future__ import annotations

import asyncio
import collections
import itertools
import json
import math
import threading
import time
from importlib import resources

import uvicorn
from starlette.applications import Starlette
from starlette.responses import HTMLResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from ..backends.live import Live, SampleList
from ..errors import BlockcError
from ..xcp.memory import memory_map
from .protocol import PERIOD, Request, parse

__all__ = ["ConsoleServer"]

_SCRIPTS = ("scope", "console")  # the page's scripts, blockc's own (no third-party file)


class _Pace:
    """The run's real-time factor as a page sees it: simulated seconds per wall second over
    the last second or so (None until there is a second's worth, and while nothing runs)."""

    WINDOW = 1.0  # s of wall time

    def __init__(self) -> None:
        self._seen: collections.deque[tuple[float, float]] = collections.deque()

    def factor(self, t: float, running: bool) -> float | None:
        now = time.perf_counter()
        seen = self._seen
        if seen and t < seen[-1][1]:  # (a new run of a series: its time starts again)
            seen.clear()
        seen.append((now, t))
        while len(seen) > 2 and now - seen[1][0] >= self.WINDOW:
            seen.popleft()
        wall = now - seen[0][0]
        if not running or wall < 0.5 * self.WINDOW:
            return None
        return (t - seen[0][1]) / wall


class ConsoleServer:
    def __init__(self, program, live: Live, address: tuple[str, int] = ("127.0.0.1", 0)):
        self.program, self.live = program, live
        self.map = memory_map(program.ir, program.generated, program.schedule.types)
        self.pages = 0  # pages connected now
        self._ids = itertools.count(1)
        app = Starlette(routes=[Route("/", self._page), Route("/{name}.js", self._script),
                                WebSocketRoute("/ws", self._socket)])
        config = uvicorn.Config(app, host=address[0], port=address[1], log_level="warning",
                                lifespan="off")
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name="blockc-console",
                                        daemon=True)
        self.address: tuple[str, int] = address

    def start(self) -> ConsoleServer:
        self._thread.start()
        deadline = time.perf_counter() + 10.0
        while not self._server.started:
            if not self._thread.is_alive() or time.perf_counter() > deadline:
                raise BlockcError(f"console: cannot serve on {self.address[0]}:"
                                  f"{self.address[1]}")
            time.sleep(0.01)
        self.address = self._server.servers[0].sockets[0].getsockname()[:2]
        return self

    def close(self) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=10.0)

    @property
    def url(self) -> str:
        return f"http://{self.address[0]}:{self.address[1]}/"

    # ---- the page
    async def _page(self, request) -> Response:
        return HTMLResponse(resources.files(__package__).joinpath("page.html").read_text())

    async def _script(self, request) -> Response:
        name = request.path_params["name"]
        if name not in _SCRIPTS:
            return Response("not found", status_code=404, media_type="text/plain")
        return Response(resources.files(__package__).joinpath(f"{name}.js").read_text(),
                        media_type="text/javascript")

    def hello(self) -> dict:
        values = self.live.values()
        return {"type": "hello", "diagram": self.map.name, "frame": self.program.frame,
                "signals": [{"name": s.name, "unit": s.unit} for s in self.map.signals],
                "params": [{"name": p.name, "unit": p.unit, "writable": p.writable,
                            "value": values.get(p.name, self.program.params.get(p.name))
                            / p.factor} for p in self.map.params],
                "events": [{"number": i, "name": e.name, "period": e.period}
                           for i, e in enumerate(self.program.events)]}

    # ---- a page's websocket
    async def _socket(self, socket: WebSocket) -> None:
        await socket.accept()
        client = f"console-{next(self._ids)}"
        self.pages += 1
        scope: list[tuple[str, float]] = []  # (name, factor) of the scope's signals
        try:
            await socket.send_text(json.dumps(self.hello()))
            sender = asyncio.create_task(self._send(socket, client, scope))
            try:
                while True:
                    text = await socket.receive_text()
                    await socket.send_text(json.dumps(self._answer(text, client, scope)))
            finally:
                sender.cancel()
        except WebSocketDisconnect:
            pass
        finally:
            self.pages -= 1
            self.live.bind([], client)

    def _answer(self, text: str, client: str, scope: list[tuple[str, float]]) -> dict:
        try:
            request = parse(text)
            if request.type == "scope":
                return self._scope(request, client, scope)
            if request.type == "control":
                return self._control(request.action)
            return self._set(request)
        except BlockcError as exc:
            return {"type": "error", "error": exc.message}

    def _scope(self, request: Request, client: str, scope: list[tuple[str, float]]) -> dict:
        factors = {s.name: s.factor for s in self.map.signals}
        unknown = [n for n in request.signals if n not in factors]
        if unknown:
            raise BlockcError(f"no signal {unknown[0]!r} in {self.map.name}")
        every = max(1, round(1.0 / (request.rate * self.program.frame)))
        self.live.bind([SampleList(0, request.signals, every)] if request.signals else [],
                       client)
        scope[:] = [(n, factors[n]) for n in request.signals]
        return {"type": "scope", "signals": list(request.signals),
                "rate": 1.0 / (every * self.program.frame)}

    def _control(self, action: str) -> dict:
        try:
            if action == "stop":
                self.live.stop()
            else:
                self.live.pause(action == "pause")
        except BlockcError as exc:
            return {"type": "control", "action": action, "ok": False, "error": exc.message}
        return {"type": "control", "action": action, "ok": True}

    def _set(self, request: Request) -> dict:
        item = next((p for p in self.map.params if p.name == request.name), None)
        if item is None:
            raise BlockcError(f"no parameter {request.name!r} in {self.map.name}")
        try:
            self.live.stage({item.name: request.value * item.factor})
        except BlockcError as exc:
            return {"type": "set", "name": item.name, "ok": False, "error": exc.message}
        return {"type": "set", "name": item.name, "ok": True}

    def status(self, pace: _Pace) -> dict:
        live = self.live
        frame = live.frame
        t = max(frame, 0) * (live.frame_time or 0.0)
        message = {"type": "status", "frame": frame, "t": t, "running": live.running,
                   "state": live.state, "fault": live.fault, "pausable": live.pausable,
                   "realtime_factor": pace.factor(t, live.running), "link": live.link()}
        series = live.series
        if series is not None:
            message["series"] = {"title": series.title, "run": series.current,
                                 "runs": series.runs, "rows": list(series.rows)}
        return message

    async def _send(self, socket: WebSocket, client: str,
                    scope: list[tuple[str, float]]) -> None:
        pace = _Pace()
        while True:
            await asyncio.sleep(PERIOD)
            await socket.send_text(json.dumps(self.status(pace)))
            live = self.live
            taken = live.take(client)
            if taken and scope and len(taken[0].frames):
                factors = [f for _, f in scope]
                rows = [[v if math.isfinite(v) else None for v in row]  # (JSON has no NaN)
                        for row in (taken[0].values / factors).tolist()]
                await socket.send_text(json.dumps({
                    "type": "samples", "signals": [n for n, _ in scope],
                    "frames": taken[0].frames.tolist(), "values": rows}))
