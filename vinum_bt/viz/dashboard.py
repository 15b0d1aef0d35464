"""The web dashboard: one page, live over a WebSocket, for the operator's laptop or tablet.

:class:`Dashboard` runs an asyncio :mod:`websockets` server on its own thread. It
serves one self-contained page (``static/dashboard.html`` with its ``.js`` and
``.css``; no build step, nothing fetched from the internet) and a WebSocket at
``/ws`` that sends the page JSON *frames* made by
:class:`~vinum_bt.trial.TrialState`: a ``hello`` (mode, frame count), the tree,
then one self-contained frame per tick.

The dashboard is an event-stream subscriber, and the tick thread never waits for it:

* ``__call__`` turns the event into its dict and hands it to the server's event loop
  (``call_soon_threadsafe``), nothing more;
* the loop folds it, serialises the frame once, keeps it in a bounded history (so a
  browser that connects late, or reconnects, can scrub back through the run) and
  offers it to every client's own bounded queue; a full queue drops its oldest frame
  (a slow or dead browser sees fewer frames, never an older picture), and each client
  has its own sender task, so several clients never wait on each other.

Binding beyond loopback needs a token (``token=...``): the page and the WebSocket then
require exactly one ``?token=...`` (``url`` carries it; a repeated ``token`` is refused,
whatever its order). Without one, a non-loopback host is refused with a
:class:`~vinum_bt.errors.VinumError`, and so is a host name that does not resolve.

*Who may connect*: on loopback the page and the WebSocket answer only requests whose
``Host`` header names this machine's loopback address and port (a DNS-rebinding page
gets 421), and a browser's WebSocket only from the dashboard's own page: an ``Origin``
naming another site is refused with 403, so no other web page open in the operator's
browser can pause or e-stop the mission. With a token the ``Origin`` must name the
host the browser connected to.

*Operator controls*: given the run's :class:`~vinum_bt.mission.operator.Operator`
(``operator=...``, live mode only), the page shows pause / resume / e-stop / clear and
confirm / skip buttons; each sends ``{"type": "operator", "what": ..., "vine_id": ...}``
over the WebSocket (token-protected like the rest), which is applied to the operator
with ``who="dashboard"``. Every message is answered: ``{"type": "operator_ack"}`` when
applied, ``{"type": "operator_error", "message": ...}`` when refused, whatever is wrong
with it (not JSON, 60 KB of nested brackets, an unknown input); an unexpected error is
also printed on stderr, and the connection stays open and usable.

*Replay*: ``Dashboard(mode="replay", history=None)``, fed a recorded log's events
before or after ``start()``, serves the whole trial; the page plays, pauses and
scrubs it in the browser (``vinum replay LOG``).
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import socket
import sys
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlsplit

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from vinum_bt import __version__
from vinum_bt.errors import VinumError
from vinum_bt.events import Event
from vinum_bt.trial import TrialState

__all__ = ["Dashboard", "is_loopback", "token_in_query"]

_ASSETS = {
    "/": ("dashboard.html", "text/html; charset=utf-8"),
    "/index.html": ("dashboard.html", "text/html; charset=utf-8"),
    "/dashboard.js": ("dashboard.js", "text/javascript; charset=utf-8"),
    "/dashboard.css": ("dashboard.css", "text/css; charset=utf-8"),
}
_PAGE_NEEDS_TOKEN = {"/", "/index.html"}  # the scripts and styles hold no trial data
_CSP = "default-src 'self'; connect-src 'self' ws: wss:; img-src 'self' data:; style-src 'self'; script-src 'self'"


def token_in_query(query: str, token: str) -> bool:
    """True when the URL query carries exactly one ``token=`` and it is ``token`` (compared in constant time)."""
    given = parse_qs(query, keep_blank_values=True).get("token", [])
    if len(given) != 1:  # none, or several: never guess which one counts
        return False
    return hmac.compare_digest(given[0].encode(), token.encode())


def is_loopback(host: str) -> bool:
    """True when ``host`` only accepts connections from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(eq=False)
class _Client:
    """One connected browser: its bounded queue of frames and what happened to them."""

    queue: asyncio.Queue[str | None]  # None: the server is closing
    connection: ServerConnection
    sent: int = 0
    dropped: int = 0

    def offer(self, text: str | None) -> None:
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(text)


class Dashboard:
    """Serve the live (or replayed) trial page; see the module docstring.

    ``history`` is how many tick frames are kept for late clients and scrubbing
    (``None``: all of them, for replay); ``queue_size`` bounds each client's queue;
    ``port_flag`` is how the user picks the port, for the hint when it is busy.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8765,
        token: str | None = None,
        *,
        mode: str = "live",
        history: int | None = 3000,
        queue_size: int = 64,
        operator: Any = None,
        port_flag: str = "--dashboard HOST:PORT",
    ) -> None:
        if mode not in ("live", "replay"):
            raise ValueError("mode must be 'live' or 'replay'")
        self.check_binding(host, port, token)
        self.host = host
        self.port = port
        self.token = token or None
        self.mode = mode
        self.queue_size = queue_size
        self.port_flag = port_flag
        self.operator = operator if mode == "live" else None
        self.state = TrialState()
        self._tree_text: str | None = None
        self._ended_text: str | None = None  # the run is over: sent after the history
        self._history: deque[str] = deque(maxlen=history)
        self._clients: set[_Client] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: Server | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._done: asyncio.Event | None = None
        self._assets = {path: resources.files("vinum_bt.viz").joinpath("static", name).read_bytes() for path, (name, _) in _ASSETS.items()}

    @staticmethod
    def check_binding(host: str, port: int, token: str | None) -> None:
        """Refuse a host that does not resolve, the network without a token, a bad port."""
        if not is_loopback(host) and host not in ("0.0.0.0", "::", ""):
            try:
                socket.getaddrinfo(host, None)
            except (OSError, UnicodeError):
                raise VinumError(
                    f"the dashboard host {host!r} is not an address of this machine (it does not resolve)",
                    hint="use --dashboard HOST:PORT with an IP address, e.g. 127.0.0.1:8765 (or 0.0.0.0:8765 with --token)",
                ) from None
        if not is_loopback(host) and not token:
            raise VinumError(
                f"the dashboard would be open to the network on {host} without a token",
                hint="pass --token SECRET (share the printed URL), or bind to 127.0.0.1",
            )
        if not 0 <= port < 65536:
            raise VinumError(f"dashboard port {port} is out of range", hint="use a port between 1 and 65535 (0: any free port)")

    # --- life cycle ----------------------------------------------------------------

    @property
    def url(self) -> str:
        """The page's address (with the token when there is one)."""
        host = self.host
        if host in ("0.0.0.0", "::", ""):
            host = socket.gethostname()
        if ":" in host:
            host = f"[{host}]"
        query = f"?token={self.token}" if self.token else ""
        return f"http://{host}:{self.port}/{query}"

    def start(self) -> Dashboard:
        """Bind and serve on a background thread; a bind failure is a VinumError."""
        if self._thread is not None:
            return self
        self._thread = threading.Thread(target=self._serve_thread, name="vinum-dashboard", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._failure is not None:
            self._thread.join()
            self._thread = None
            error = self._failure
            raise VinumError(
                f"cannot serve the dashboard on {self.host}:{self.port}: {getattr(error, 'strerror', None) or error}",
                hint=f"choose another port with {self.port_flag}, or stop what is using it",
            ) from error
        return self

    def stop(self, drain_timeout: float = 1.0) -> None:
        """Send what is queued (for at most ``drain_timeout`` s), close every client, stop."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None:
            return
        future = asyncio.run_coroutine_threadsafe(self._shutdown(drain_timeout), loop)
        try:
            future.result(timeout=drain_timeout + 5.0)
        finally:
            thread.join(timeout=5.0)
            self._thread = None
            self._loop = None

    def _serve_thread(self) -> None:
        loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(self._main(loop))
        finally:
            loop.close()

    async def _main(self, loop: asyncio.AbstractEventLoop) -> None:
        self._done = asyncio.Event()
        try:
            self._server = await serve(
                self._handle,
                self.host,
                self.port,
                process_request=self._http,
                max_size=2**16,
                ping_interval=20,
                ping_timeout=20,
                close_timeout=1.0,
            )
        except OSError as exc:
            self._failure = exc
            self._ready.set()
            return
        if self.port == 0:
            self.port = self._server.sockets[0].getsockname()[1]
        self._loop = loop
        self._ready.set()
        await self._done.wait()

    async def _shutdown(self, drain_timeout: float) -> None:
        deadline = asyncio.get_running_loop().time() + drain_timeout
        while any(not c.queue.empty() for c in self._clients) and asyncio.get_running_loop().time() < deadline:
            await asyncio.sleep(0.02)
        for client in self._clients:
            client.offer(None)
        assert self._server is not None
        self._server.close()
        try:
            await asyncio.wait_for(self._server.wait_closed(), timeout=2.0)
        except TimeoutError:  # a stalled client cannot even take the close frame
            for client in list(self._clients):
                client.connection.transport.abort()
            await self._server.wait_closed()
        assert self._done is not None
        self._done.set()

    # --- the event stream side (tick thread) ------------------------------------------

    def __call__(self, event: Event) -> None:
        """Take one event; returns at once (the server thread does the rest)."""
        obj = event.to_dict()
        loop = self._loop
        if loop is None:
            self._ingest(obj)  # not serving yet (or any more): fold on this thread
            return
        try:
            loop.call_soon_threadsafe(self._ingest, obj)
        except RuntimeError:  # the loop closed between the check and the call
            pass

    def _ingest(self, obj: dict[str, Any]) -> None:
        frame = self.state.apply(obj)
        if frame is None:
            return
        text = json.dumps(frame, separators=(",", ":"), allow_nan=False)
        if frame["type"] == "tree":
            self._tree_text = text
            self._ended_text = None
            self._history.clear()
        elif frame["type"] == "ended":
            self._ended_text = text
        else:
            self._history.append(text)
        for client in self._clients:
            client.offer(text)

    def _on_loop(self, read: Callable[[], Any]) -> Any:
        """Run ``read`` where the state lives: on the server thread while serving."""
        loop = self._loop
        if loop is None:
            return read()

        async def call() -> Any:
            return read()

        return asyncio.run_coroutine_threadsafe(call(), loop).result(timeout=10.0)

    @property
    def frames(self) -> list[dict[str, Any]]:
        """The frames a browser connecting now would get (tree first, the end last), decoded."""
        texts = self._on_loop(self._backlog)
        return [json.loads(t) for t in texts]

    def _backlog(self) -> list[str]:
        """The tree, every kept tick frame and the end, if the run is over."""
        return ([self._tree_text] if self._tree_text else []) + list(self._history) + ([self._ended_text] if self._ended_text else [])

    def client_stats(self) -> list[dict[str, int]]:
        """Per connected client: frames ``sent``, ``dropped`` and still ``queued``."""
        return self._on_loop(lambda: [{"sent": c.sent, "dropped": c.dropped, "queued": c.queue.qsize()} for c in self._clients])

    # --- HTTP and WebSocket (server thread) ------------------------------------------

    def _token_ok(self, query: str) -> bool:
        if self.token is None:
            return True
        return token_in_query(query, self.token)

    def _host_ok(self, host: str | None) -> bool:
        """On loopback: the request names a loopback address (and our port, when it names one)."""
        if not is_loopback(self.host):
            return True
        if not host:
            return False
        name, port = host, ""
        if host.count(":") == 1 or "]:" in host:
            name, _, port = host.rpartition(":")
        return is_loopback(name.strip("[]")) and port in ("", str(self.port))

    def _origin_ok(self, origin: str | None, host: str | None) -> bool:
        """A browser's WebSocket only from the dashboard's own page (no Origin: not a browser)."""
        if origin is None:
            return True
        parts = urlsplit(origin)
        return parts.scheme in ("http", "https") and bool(host) and parts.netloc.lower() == str(host).lower()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        parts = urlsplit(request.path)
        host = request.headers.get("Host")
        if not self._host_ok(host):
            return connection.respond(421, f"this dashboard answers only at http://{self.host}:{self.port}/\n")
        if parts.path == "/ws":
            if not self._token_ok(parts.query):
                return connection.respond(403, "missing or wrong token: open the URL printed by vinum, with ?token=...\n")
            if not self._origin_ok(request.headers.get("Origin"), host):
                return connection.respond(403, "a WebSocket from another site's page is refused: open the dashboard's own page\n")
            return None
        if parts.path not in _ASSETS:
            return connection.respond(404, "not found\n")
        if parts.path in _PAGE_NEEDS_TOKEN and not self._token_ok(parts.query):
            return connection.respond(403, "missing or wrong token: open the URL printed by vinum, with ?token=...\n")
        body = self._assets[parts.path]
        headers = Headers(
            [
                ("Content-Type", _ASSETS[parts.path][1]),
                ("Content-Length", str(len(body))),
                ("Cache-Control", "no-store"),
                ("X-Content-Type-Options", "nosniff"),
                ("Content-Security-Policy", _CSP),
                ("Connection", "close"),
            ]
        )
        return Response(200, "OK", headers, body)

    async def _handle(self, connection: ServerConnection) -> None:
        client = _Client(asyncio.Queue(maxsize=self.queue_size), connection)
        hello_data: dict[str, Any] = {"type": "hello", "mode": self.mode, "frames": len(self._history), "version": __version__}
        if self.operator is not None and self._ended_text is None:  # controls only while live
            hello_data["controls"] = True
        hello = json.dumps(hello_data)
        backlog = [hello] + self._backlog()
        self._clients.add(client)  # from here on new frames queue up behind the backlog
        reader = asyncio.create_task(self._read(connection))
        try:
            for old in backlog:
                await connection.send(old)
                client.sent += 1
            while (text := await client.queue.get()) is not None:
                await connection.send(text)
                client.sent += 1
        except ConnectionClosed:
            pass
        finally:
            reader.cancel()
            self._clients.discard(client)

    async def _read(self, connection: ServerConnection) -> None:
        """Apply the operator inputs a page sends; answer every one (applied or refused)."""
        try:
            async for message in connection:
                reply = self.control(message)
                answer = {"type": "operator_ack"} if reply is None else {"type": "operator_error", "message": reply}
                await connection.send(json.dumps(answer))
        except ConnectionClosed:
            pass

    def control(self, message: str | bytes) -> str | None:
        """Apply one page message to the operator; returns why it was refused, or None.

        Never raises: an unexpected error is refused with its reason (and printed on
        stderr), so the connection's reader lives on.
        """
        if self.operator is None:
            return "this dashboard has no operator controls (replay, or no live run)"
        try:
            data = json.loads(message)
            if not isinstance(data, dict) or data.get("type") != "operator":
                return 'expected {"type": "operator", "what": ...}'
            from vinum_bt.runner.operator import Decision

            vine = data.get("vine_id")
            what = data.get("what")
            self.operator.apply(Decision(what if isinstance(what, str) else repr(what)[:40], vine if isinstance(vine, int) and not isinstance(vine, bool) else None, "dashboard"))
        except RecursionError:
            return "the message is nested too deeply to be an operator input"
        except (ValueError, TypeError) as exc:  # not JSON, or an input the operator refuses
            return str(exc)[:200]
        except Exception as exc:  # a bug: answered and logged, the connection stays usable
            print(f"vinum: warning: dashboard message refused by an error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return f"internal error: {type(exc).__name__}"
        return None
