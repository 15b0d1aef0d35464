"""Foxglove live: the recorder's channels streamed through the Foxglove SDK's WebSocket server.

``vinum run --foxglove [HOST:PORT]`` subscribes a :class:`FoxgloveLive` to the event
stream. It is :class:`vinum_bt.robot.ros2.record.TrialTopics` -- the very messages
``--record`` writes to an MCAP file (camera with its calibration and tf, detections,
vine tracks, row line, goals, poses arrived at, tree status, mission events) -- sent
instead to the Foxglove SDK's server (PyPI ``foxglove-sdk``, the ``foxglove`` extra),
``ros2msg`` schemas and CDR messages, so Foxglove opens the live trial with the same
layout as a recording ("Open connection" -> Foxglove WebSocket -> ``ws://HOST:PORT``).

The SDK's server has no access control, so it binds to loopback only; watch from
another machine through an SSH tunnel (``ssh -L 8766:127.0.0.1:8766 ROBOT``).
Channels are advertised as their first message is sent; the SDK keeps no history,
so a client sees the trial from when it connects (markers are re-sent on change).
"""

from __future__ import annotations

from typing import Any

from vinum_bt.errors import VinumError
from vinum_bt.robot.interface import Robot
from vinum_bt.robot.ros2.record import TrialTopics
from vinum_bt.viz.dashboard import is_loopback

__all__ = ["FoxgloveLive", "DEFAULT_PORT"]

DEFAULT_PORT = 8766  # the dashboard has 8765


class FoxgloveLive(TrialTopics):
    """Serve the trial's topics live on ``host:port`` (port 0: any free one); :meth:`close` stops it."""

    def __init__(self, robot: Robot, host: str = "127.0.0.1", port: int = DEFAULT_PORT, **options: Any) -> None:
        if not is_loopback(host):
            raise VinumError(
                f"--foxglove: the Foxglove SDK's server has no access token, so it will not listen on {host}",
                hint="bind to 127.0.0.1 and watch from elsewhere through an SSH tunnel: ssh -L 8766:127.0.0.1:8766 ROBOT",
            )
        try:
            import foxglove
        except ImportError:
            raise VinumError("--foxglove needs the Foxglove SDK", hint='pip install "vinum_bt[foxglove]"') from None
        super().__init__(robot, **options)
        self._foxglove = foxglove
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="vinum", host=host, port=port, context=self._context)
        except Exception as exc:  # the SDK raises its own error type for a busy port
            raise VinumError(f"cannot serve Foxglove on {host}:{port}: {exc}", hint="choose another port with --foxglove HOST:PORT, or stop what is using it") from None
        self.host = host
        self.port = self._server.port

    @property
    def url(self) -> str:
        """The address to open in Foxglove."""
        return f"ws://{self.host}:{self.port}"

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
        self._server.stop()
