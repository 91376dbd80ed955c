"""The console's web server: the page, and a websocket per page on a run's source.

`ConsoleServer(program, live, ("127.0.0.1", 0)).start()` serves, on loopback unless told
another address, in a thread of its own (uvicorn, Starlette): `/` the page, `/ws` the
protocol of protocol.py. Each page is a client of the run of its own (source.py): on a run of
this process its scope is a sample list bound beside XCP's and the other pages', its writes
the same staged, checked writes as a calibration's; attached to a run's XCP server
(attach.py), a DAQ list and XCP's writes. Values go to the page in their display units (the
units of the A2L: xcp/memory.py's map), and a page's value comes back in them.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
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

from ..backends.live import Live
from ..errors import BlockcError, internal_error
from .protocol import PERIOD, Request, parse
from .source import LiveSource, Source

__all__ = ["ConsoleServer"]

_SCRIPTS = ("scope", "console")  # the page's scripts, blockc's own (no third-party file)


_MOST_FRAMES = 1 << 31  # (a scope's sampling: once in at most this many frames)


def _same_origin(socket: WebSocket) -> bool:
    """A page of this server (or a client that is no browser: it sends no Origin). Without
    this, any site the operator has open could connect to the console and steer the run."""
    origin = socket.headers.get("origin")
    if origin is None:
        return True
    host = socket.headers.get("host", "")
    return origin in (f"http://{host}", f"https://{host}")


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
    """`ConsoleServer(program, live)` serves a run of this process (a LiveSource);
    `ConsoleServer(source)` any source (an XcpSource: a run's XCP server)."""

    def __init__(self, source, live: Live | None = None,
                 address: tuple[str, int] = ("127.0.0.1", 0)):
        self.source: Source = LiveSource(source, live) if live is not None else source
        self.map = self.source.map
        self.pages = 0  # pages connected now
        self._ids = itertools.count(1)
        app = Starlette(routes=[Route("/", self._page), Route("/{name}.js", self._script),
                                WebSocketRoute("/ws", self._socket)])
        config = uvicorn.Config(app, host=address[0], port=address[1], log_level="warning",
                                lifespan="off")
        self._server = uvicorn.Server(config)
        self._closing = threading.Event()  # (each page's sender sends its last status, then goes)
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
        """Each page is sent the run's last status (a scenario's last summary row with it) and
        closed as going away; then the server stops."""
        self._closing.set()
        deadline = time.perf_counter() + 2.0
        while self.pages and time.perf_counter() < deadline:
            time.sleep(0.01)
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
        values = self.source.values()
        return {"type": "hello", "diagram": self.map.name, "frame": self.source.frame,
                "signals": [{"name": s.name, "unit": s.unit} for s in self.map.signals],
                "params": [{"name": p.name, "unit": p.unit, "writable": p.writable,
                            "value": values[p.name] / p.factor} for p in self.map.params],
                "events": [{"number": i, "name": name, "period": period}
                           for i, (name, period) in enumerate(self.source.events)]}

    # ---- a page's websocket
    async def _socket(self, socket: WebSocket) -> None:
        if not _same_origin(socket):  # (a page of another site, in the operator's browser)
            await socket.close(code=1008)
            return
        await socket.accept()
        client = f"console-{next(self._ids)}"
        self.pages += 1
        scope: list[tuple[str, float]] = []  # (name, factor) of the scope's signals
        try:
            await socket.send_text(json.dumps(await asyncio.to_thread(self.hello)))
            sender = asyncio.create_task(self._send(socket, client, scope))
            try:
                while True:
                    receive = asyncio.ensure_future(socket.receive_text())
                    await asyncio.wait({receive, sender}, return_when=asyncio.FIRST_COMPLETED)
                    if not receive.done():  # (the server closes, or a tick failed)
                        receive.cancel()
                        if sender.exception() is None:  # (the page had its last status)
                            await socket.close(code=1001)
                        break
                    text = receive.result()
                    # (in a thread: a write may wait for the kernel, an attached source for
                    # its XCP server; the other pages go on meanwhile)
                    answer = await asyncio.to_thread(self._answer, text, client, scope)
                    await socket.send_text(json.dumps(answer))
            finally:
                sender.cancel()
        except WebSocketDisconnect:
            pass
        finally:
            self.pages -= 1
            with contextlib.suppress(BlockcError):  # (an attached run's server may be gone)
                await asyncio.to_thread(self.source.scope, client, [], 1)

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
        except Exception as exc:  # (a bug of blockc's: said to the page, the server goes on)
            return {"type": "error", "error": f"{internal_error(exc)} (this is a bug in blockc)"}

    def _scope(self, request: Request, client: str, scope: list[tuple[str, float]]) -> dict:
        factors = {s.name: s.factor for s in self.map.signals}
        unknown = [n for n in request.signals if n not in factors]
        if unknown:
            raise BlockcError(f"no signal {unknown[0]!r} in {self.map.name}")
        every = 1.0 / (request.rate * self.source.frame)
        if every > _MOST_FRAMES:
            raise BlockcError(f"a rate of {request.rate:g} Hz is once in more than "
                              f"{_MOST_FRAMES} frames: ask for more")
        every = self.source.scope(client, request.signals, max(1, round(every)))
        scope[:] = [(n, factors[n]) for n in request.signals]
        return {"type": "scope", "signals": list(request.signals),
                "rate": 1.0 / (every * self.source.frame)}

    def _control(self, action: str) -> dict:
        try:
            self.source.control(action)
        except BlockcError as exc:
            return {"type": "control", "action": action, "ok": False, "error": exc.message}
        return {"type": "control", "action": action, "ok": True}

    def _set(self, request: Request) -> dict:
        item = next((p for p in self.map.params if p.name == request.name), None)
        if item is None:
            raise BlockcError(f"no parameter {request.name!r} in {self.map.name}")
        try:
            self.source.stage({item.name: request.value * item.factor})
        except BlockcError as exc:
            return {"type": "set", "name": item.name, "ok": False, "error": exc.message}
        return {"type": "set", "name": item.name, "ok": True}

    def status(self, pace: _Pace) -> dict:
        status = self.source.status()
        t = max(status["frame"], 0) * self.source.frame
        return {"type": "status", **status, "t": t,
                "realtime_factor": pace.factor(t, status["running"])}

    async def _send(self, socket: WebSocket, client: str,
                    scope: list[tuple[str, float]]) -> None:
        pace = _Pace()
        last = False
        while not last:
            await asyncio.sleep(PERIOD)
            # (seen before the tick's status is taken: the last status is the run's last)
            last = self._closing.is_set()
            # (both of a tick's blocking calls in one hand-off to a thread)
            status, (frames, values) = await asyncio.to_thread(
                lambda: (self.status(pace), self.source.take(client)))
            await socket.send_text(json.dumps(status))
            if scope and len(frames):
                factors = [f for _, f in scope]
                rows = [[v if math.isfinite(v) else None for v in row]  # (JSON has no NaN)
                        for row in (values / factors).tolist()]
                await socket.send_text(json.dumps({
                    "type": "samples", "signals": [n for n, _ in scope],
                    "frames": frames.tolist(), "values": rows}))
