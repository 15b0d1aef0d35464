"""Foxglove live: the recorder's channels streamed through the Foxglove SDK's WebSocket server.

``vinum run --foxglove [HOST:PORT]`` subscribes a :class:`FoxgloveLive` to the event
stream. It is :class:`vinum_bt.robot.trial_topics.TrialTopics` -- the very messages
``--record`` writes to an MCAP file (camera with its calibration and tf, detections,
vine tracks, row line, goals, poses arrived at, tree status, mission events) -- sent
instead to the Foxglove SDK's server (PyPI ``foxglove-sdk``, the ``foxglove`` extra),
``ros2msg`` schemas and CDR messages, so Foxglove opens the live trial with the same
layout as a recording ("Open connection" -> Foxglove WebSocket -> ``ws://HOST:PORT``).

The SDK's server has no access control, so it always listens on loopback. Like the
dashboard, binding beyond loopback needs a token (``--token``): then a small gate
(:class:`_TokenGate`, the ``websockets`` library) listens on ``HOST:PORT``, refuses
(403) a connection without ``?token=...`` and relays the others, byte for byte, to the
SDK's loopback server; open ``ws://HOST:PORT/?token=...`` (``url`` carries it).
Every channel is opened at start (seen here: a channel created while a client is connected can
race its subscription in the SDK: "Unknown channel ID"); the SDK keeps no history, so
a client sees the trial from when it connects (markers are re-sent on change).
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any
from urllib.parse import urlsplit

from websockets.asyncio.client import connect
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

from vinum_bt.errors import VinumError
from vinum_bt.robot.interface import Robot
from vinum_bt.robot.trial_topics import TOPICS, TrialTopics
from vinum_bt.viz.dashboard import is_loopback, token_in_query

__all__ = ["FoxgloveLive", "DEFAULT_PORT"]

DEFAULT_PORT = 8766  # the dashboard has 8765
SUBPROTOCOL = "foxglove.sdk.v1"  # what the SDK's server speaks (the Foxglove WebSocket protocol)


class _TokenGate:
    """Listen on ``host:port``; let in only connections with ``?token=``, relayed to ``inner_port`` on loopback."""

    def __init__(self, host: str, port: int, token: str, inner_port: int) -> None:
        self.host, self.port, self.token, self.inner_port = host, port, token, inner_port
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), name="vinum-foxglove-gate", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._failure is not None:
            raise self._failure

    def _check(self, connection: ServerConnection, request: Request) -> Response | None:
        if not token_in_query(urlsplit(request.path).query, self.token):
            return connection.respond(403, "missing or wrong token: open the URL printed by vinum, with ?token=...\n")
        return None

    async def _relay(self, client: ServerConnection) -> None:
        async with connect(f"ws://127.0.0.1:{self.inner_port}", subprotocols=[SUBPROTOCOL], max_size=None) as inner:  # type: ignore[list-item]

            async def pump(source: Any, sink: Any) -> None:
                try:
                    async for message in source:
                        await sink.send(message)
                except ConnectionClosed:
                    pass

            tasks = [asyncio.create_task(pump(client, inner)), asyncio.create_task(pump(inner, client))]
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in tasks:
                task.cancel()

    async def _main(self) -> None:
        self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
        try:
            server = await serve(
                self._relay,
                self.host,
                self.port,
                subprotocols=[Subprotocol(SUBPROTOCOL)],
                process_request=self._check,
                max_size=None,
                compression=None,
            )
        except OSError as exc:
            self._failure = exc
            self._ready.set()
            return
        self.port = server.sockets[0].getsockname()[1]
        self._ready.set()
        async with server:
            await self._stop.wait()

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=5.0)


class FoxgloveLive(TrialTopics):
    """Serve the trial's topics live on ``host:port`` (port 0: any free one); :meth:`close` stops it.

    Beyond loopback a ``token`` is required (see the module docstring).
    """

    def __init__(self, robot: Robot, host: str = "127.0.0.1", port: int = DEFAULT_PORT, token: str | None = None, **options: Any) -> None:
        if not is_loopback(host) and not token:
            raise VinumError(
                f"--foxglove would be open to the network on {host} without a token",
                hint="pass --token SECRET (share the printed URL), or bind to 127.0.0.1 (or watch through ssh -L 8766:127.0.0.1:8766 ROBOT)",
            )
        try:
            import foxglove
        except ImportError:
            raise VinumError("--foxglove needs the Foxglove SDK", hint='pip install "vinum_bt[foxglove]"') from None
        super().__init__(robot, **options)
        self._foxglove = foxglove
        self._context = foxglove.Context()
        gated = not is_loopback(host)
        try:
            self._server = foxglove.start_server(name="vinum", host="127.0.0.1" if gated else host, port=0 if gated else port, context=self._context)
        except Exception as exc:  # the SDK raises its own error type for a busy port
            raise VinumError(f"cannot serve Foxglove on {host}:{port}: {exc}", hint="choose another port with --foxglove HOST:PORT, or stop what is using it") from None
        self._gate: _TokenGate | None = None
        if gated:
            try:
                self._gate = _TokenGate(host, port, str(token), self._server.port)
            except OSError as exc:
                self._server.stop()
                raise VinumError(
                    f"cannot serve Foxglove on {host}:{port}: {exc.strerror or exc}", hint="choose another port with --foxglove HOST:PORT, or stop what is using it"
                ) from None
        for key in TOPICS:  # every channel before any client: the SDK refuses a subscription that races a new channel's advertisement
            self._channel(key)
        self.host = host
        self.token = token if gated else None
        self.port = self._gate.port if self._gate is not None else self._server.port

    @property
    def url(self) -> str:
        """The address to open in Foxglove (with the token when there is one)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}" + (f"/?token={self.token}" if self.token else "")

    def _register(self, topic: str, typename: str, msgdef: bytes) -> Any:
        schema = self._foxglove.Schema(name=typename, encoding="ros2msg", data=msgdef)
        return self._foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._context)

    def _emit(self, channel: Any, stamp_ns: int, data: bytes, sequence: int) -> None:
        channel.log(data, log_time=stamp_ns)

    def close(self) -> None:
        """Stop the server; safe to call twice."""
        if self.closed:
            return
        self.closed = True
        for channel in self._channels.values():
            channel.close()
        if self._gate is not None:
            self._gate.stop()
        self._server.stop()
