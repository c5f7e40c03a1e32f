"""The browser view's web server: aiohttp on an asyncio loop in a thread of its own.

It serves the page and its script from the package (`static/`: no CDN, no map tiles) and
a WebSocket at `/ws` that sends whole frames (`gcs_planner.view.state`) as JSON text.

Live runs: the decision loop hands frames to `publish`, which only stores a reference and
wakes the server's loop (`call_soon_threadsafe`); it never waits for a page. Each page has
its own sender that always sends the newest frame, so a slow page skips frames and a fast
one gets every frame, and neither holds up the other or the decision loop. A page that
connects late is sent the newest frame at once (every frame is whole). A page that goes
away takes its sender with it; when none is connected no frame is even built
(`LiveView`). At the end `close` sends the final frame to every page before it stops.

Replays: each page has its own cursor (time, playing, speed) and sends the commands `play`,
`pause`, `speed`, `seek`; its frames are computed from the log at the cursor's time.

`/state` answers the newest frame (or the replay at `?t=`) as plain JSON, for scripts.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
import threading
import time
import traceback
from importlib import resources

from aiohttp import WSMsgType, web

from swarm_common import SwarmError

__all__ = ["LiveView", "ViewError", "ViewServer", "parse_address"]

STATIC = {"/": ("index.html", "text/html"), "/view.js": ("view.js", "text/javascript"),
          "/view.css": ("view.css", "text/css")}


class ViewError(SwarmError):
    """The view's address is bad or cannot be bound."""


def parse_address(text: str) -> tuple[str, int]:
    """`[HOST:]PORT` (host 127.0.0.1 by default; `[::1]:8080` for IPv6)."""
    host, sep, port = text.rpartition(":")
    host = host.strip("[]") if sep else "127.0.0.1"
    try:
        number = int(port)
    except ValueError:
        raise ViewError(f"--view {text!r}: the port must be a number, e.g. 8080 or "
                        "127.0.0.1:8080") from None
    if not 0 <= number <= 65535:
        raise ViewError(f"--view {text!r}: port {number} is not in 0..65535")
    if not host:
        raise ViewError(f"--view {text!r}: empty host")
    return host, number


class _Page:
    def __init__(self, ws: web.WebSocketResponse, cursor: dict | None):
        self.ws = ws
        self.wake = asyncio.Event()
        self.maps: int | None = None
        self.cursor = cursor  # replay only: t, playing, speed
        self.busy = False  # a frame taken and not yet written


class ViewServer:
    """One page for any number of browsers. `start()` returns the URL to open."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, replay=None,
                 rate_hz: float = 4.0):
        self.host, self.port = host, port
        self.replay = replay
        self.rate_hz = rate_hz
        self.url: str | None = None
        self._frame: dict | None = None
        self._text: tuple[int, str] | None = None  # (id of the frame, its JSON), shared
        self._pages: set[_Page] = set()
        self._wanted: frozenset[int] = frozenset()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._runner: web.AppRunner | None = None
        self._closing = False
        self._asking = 0
        self._fresh: asyncio.Event | None = None
        self.frames_sent = 0

    # ---------------------------------------------------------------- the loop's side
    @property
    def pages(self) -> int:
        """Pages connected now, and `/state` requests waiting for a frame."""
        return len(self._pages) + self._asking

    def wanted_maps(self) -> frozenset[int]:
        """The UAVs whose maps some page shows."""
        return self._wanted

    def publish(self, frame: dict) -> None:
        """The newest frame; returns at once, whatever the pages do."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        try:
            loop.call_soon_threadsafe(self._set_frame, frame)
        except RuntimeError:  # the loop is shutting down
            pass

    # ---------------------------------------------------------------- start and stop
    def start(self) -> str:
        ready = threading.Event()
        error: list[BaseException] = []

        def main() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self._serve())
            except BaseException as exc:  # reported to start()
                error.append(exc)
                ready.set()
                loop.close()
                return
            self._loop = loop
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self._shutdown())
            loop.close()

        self._thread = threading.Thread(target=main, name="view-server", daemon=True)
        self._thread.start()
        ready.wait()
        if error:
            exc = error[0]
            raise ViewError(f"--view {self.host}:{self.port}: cannot serve there: "
                            f"{getattr(exc, 'strerror', None) or exc}") from None
        return self.url

    def close(self, timeout: float = 3.0) -> None:
        """Send the newest frame to every page (up to `timeout`), then stop serving."""
        loop = self._loop
        if loop is None:
            return
        deadline = time.monotonic() + timeout
        # callbacks run in order: once this one has, every frame published before it is set
        with contextlib.suppress(Exception):
            asyncio.run_coroutine_threadsafe(asyncio.sleep(0), loop).result(timeout)
        while time.monotonic() < deadline and self._pages and not self._all_sent():
            time.sleep(0.02)
        loop.call_soon_threadsafe(loop.stop)
        self._thread.join(timeout)
        self._loop = None

    def _all_sent(self) -> bool:
        return all(not (p.wake.is_set() or p.busy) for p in list(self._pages))

    # ---------------------------------------------------------------- aiohttp
    async def _serve(self) -> None:
        app = web.Application()
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/state", self._state)
        for route in STATIC:
            app.router.add_get(route, self._static)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        host, port = self._runner.addresses[0][:2]
        self.port = port
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{port}/"

    async def _shutdown(self) -> None:
        self._closing = True
        for page in list(self._pages):
            with contextlib.suppress(Exception):
                await page.ws.close(code=1001, message=b"run over")
        if self._runner is not None:
            await self._runner.cleanup()

    async def _static(self, request: web.Request) -> web.Response:
        name, kind = STATIC[request.path]
        body = resources.files("gcs_planner.view").joinpath("static", name).read_bytes()
        return web.Response(body=body, content_type=kind, charset="utf-8",
                            headers={"Cache-Control": "no-cache"})

    async def _state(self, request: web.Request) -> web.Response:
        if self.replay is not None:
            try:
                t = float(request.query.get("t", "0"))
            except ValueError:
                raise web.HTTPBadRequest(text="t must be a number of seconds") from None
            return web.json_response(self.replay.frame(t))
        if not self._pages:  # no frame is built while no page watches: ask for one
            self._asking += 1
            try:
                self._fresh = self._fresh or asyncio.Event()
                self._fresh.clear()
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(self._fresh.wait(), 2.0)
            finally:
                self._asking -= 1
        if self._frame is None:
            return web.json_response({"kind": "live", "waiting": True})
        return web.Response(text=self._encoded(self._frame), content_type="application/json")

    def _set_frame(self, frame: dict) -> None:
        self._frame = frame
        if self._fresh is not None:
            self._fresh.set()
        for page in self._pages:
            page.wake.set()

    def _encoded(self, frame: dict) -> str:
        if self._text is None or self._text[0] != id(frame):
            self._text = (id(frame), json.dumps(frame, separators=(",", ":")))
        return self._text[1]

    def _update_wanted(self) -> None:
        self._wanted = frozenset(p.maps for p in self._pages if p.maps is not None)

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=1 << 16)
        await ws.prepare(request)
        cursor = None
        if self.replay is not None:
            cursor = {"t": 0.0, "playing": False, "speed": 10.0}
        page = _Page(ws, cursor)
        self._pages.add(page)
        sender = asyncio.ensure_future(self._send_loop(page))
        page.wake.set()  # whatever it connects to, it gets the whole picture at once
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    self._command(page, msg.data)
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            self._pages.discard(page)
            self._update_wanted()
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender
        return ws

    def _command(self, page: _Page, text: str) -> None:
        """A page's request; anything malformed is ignored (a page never stops the server)."""
        try:
            cmd = json.loads(text)
        except ValueError:
            return
        if not isinstance(cmd, dict):
            return
        if "maps" in cmd:
            value = cmd["maps"]
            page.maps = value if isinstance(value, int) and not isinstance(value, bool) else None
            self._update_wanted()
        c = page.cursor
        if c is None:
            return
        what = cmd.get("cmd")
        value = cmd.get("value")
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if what == "play":
            if c["t"] >= self.replay.span:
                c["t"] = 0.0
            c["playing"] = True
        elif what == "pause":
            c["playing"] = False
        elif what == "speed" and number and 0 < value <= 10000:
            c["speed"] = float(value)
        elif what == "seek" and number:
            c["t"] = min(max(float(value), 0.0), self.replay.span)
        c["dirty"] = True
        page.wake.set()

    async def _send_loop(self, page: _Page) -> None:
        period = 1.0 / self.rate_hz
        while not page.ws.closed:
            if page.cursor is None:
                await page.wake.wait()
                frame = self._frame
                if frame is None:
                    page.wake.clear()
                    continue
                text = self._encoded(frame)
                page.busy = True
                page.wake.clear()
            else:
                c = page.cursor
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(page.wake.wait(), period)
                page.wake.clear()
                if c["playing"]:
                    c["t"] = min(c["t"] + period * c["speed"], self.replay.span)
                    if c["t"] >= self.replay.span:
                        c["playing"] = False
                elif not c.get("dirty", True):
                    continue
                c["dirty"] = False
                frame = self.replay.frame(c["t"], () if page.maps is None else (page.maps,))
                frame["cursor"] = {"playing": c["playing"], "speed": c["speed"]}
                text = json.dumps(frame, separators=(",", ":"))
            try:
                await page.ws.send_str(text)
                self.frames_sent += 1
            except (ConnectionError, RuntimeError):
                return
            finally:
                page.busy = False


class LiveView:
    """The decision loop's feed: `view(runtime, summary)` as `run_live` calls it.

    At most `rate_hz` times a second it takes the runtime's state into a `LiveState` (the
    trails and the coverage curve grow even with no page open, so a late page sees them),
    and builds and publishes a frame only when a page is connected. The final call (with
    the summary) always publishes. Time here is the wall clock, only to pace the frames.
    """

    def __init__(self, server: ViewServer, state, *, rate_hz: float = 4.0):
        self.server = server
        self.state = state
        self.period = 1.0 / rate_hz
        self._last = -1e9
        self._t0: float | None = None
        self.frames = 0
        self.calls = 0  # turns on which it took the runtime's state in (frames or not)
        self.broken = False
        self.seconds = 0.0  # time spent here, in the decision loop's thread

    def __call__(self, runtime, summary: dict | None) -> None:
        if self.broken:
            return
        try:
            self._feed(runtime, summary)
        except Exception:  # the view must never stop a flight: report once, feed no more
            self.broken = True
            print("gcs-planner: the view stopped on an error (the flight goes on):\n"
                  + traceback.format_exc(), file=sys.stderr, flush=True)

    def _feed(self, runtime, summary: dict | None) -> None:
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = runtime.now
        if summary is None and now - self._last < self.period:
            return
        self._last = now
        self.calls += 1
        if summary is None and not self.server.pages:
            self.state.update(runtime)
        else:
            self.server.publish(self.state.frame(runtime, t0=self._t0, summary=summary,
                                                 maps_for=self.server.wanted_maps()))
            self.frames += 1
        self.seconds += time.monotonic() - now
