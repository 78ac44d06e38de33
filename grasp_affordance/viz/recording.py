"""Where a rerun recording goes: an ``.rrd`` file, a viewer spawned for it, or a running viewer's address.

A viewer is reached over gRPC at a ``rerun+http://HOST:PORT/proxy`` URL, as ``rerun --connect`` spells it.
rerun's own ``connect_grpc`` returns at once and keeps retrying in the background, so an address where nothing
listens would only show up minutes later as a failed flush; the port is therefore probed first, and a closed
one is an ``InputError`` before any work starts.
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path
from urllib.parse import urlsplit

import rerun as rr

from grasp_affordance.errors import InputError

WORLD = "world"
"""Root entity of every logged scene."""
VIEWER_PORT = 9876
"""The port a rerun viewer listens on unless told otherwise (rerun's own default)."""
DEFAULT_VIEWER_URL = f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"
"""Where a viewer started with plain ``rerun`` on this machine listens."""
PROBE_TIMEOUT_S = 2.0
"""How long to wait for a viewer's port to accept a connection."""
CLOSE_TIMEOUT_S = 10.0
"""How long closing a recording waits for buffered data to reach its sinks."""
_SCHEMES = ("rerun", "rerun+http", "rerun+https")


def viewer_url(address: str) -> str:
    """The gRPC URL of a viewer given as a URL (``rerun+http://HOST:PORT/proxy``), ``HOST:PORT`` or a port;
    an empty address is the viewer plain ``rerun`` starts on this machine."""
    text = address.strip() or DEFAULT_VIEWER_URL
    if text.isdigit():
        text = f"127.0.0.1:{text}"
    if "://" not in text:
        text = f"rerun+http://{text}/proxy"
    parts = urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in _SCHEMES or not parts.hostname or port is None or parts.path != "/proxy":
        raise InputError(
            f"a rerun viewer address is rerun+http://HOST:PORT/proxy, HOST:PORT or a port number, got {address!r}"
        )
    return text


def check_listening(url: str, timeout_s: float = PROBE_TIMEOUT_S) -> None:
    """``InputError`` unless something accepts connections on the URL's host and port."""
    parts = urlsplit(url)
    host, port = parts.hostname, parts.port
    if host is None or port is None:
        raise InputError(f"not a rerun viewer URL: {url!r}")
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise InputError(
            f"no rerun viewer is listening at {url} ({exc.strerror or exc}); start one with `rerun`, or "
            "record to a file instead"
        ) from None


def open_recording(
    application_id: str, out: str | Path | None = None, spawn: bool = False, connect: str | None = None
) -> rr.RecordingStream:
    """A recording that streams to ``out`` (an ``.rrd`` file) and/or a viewer: one spawned for it
    (``spawn``) or one already running at the address ``connect`` (see ``viewer_url``); at least one sink."""
    if spawn and connect is not None:
        raise InputError("give at most one viewer: spawn one, or connect to one")
    if out is None and not spawn and connect is None:
        raise InputError("give an output .rrd file, spawn=True or a viewer address to connect to")
    sinks: list[rr.FileSink | rr.GrpcSink] = []
    if connect is not None:
        url = viewer_url(connect)
        check_listening(url)
        sinks.append(rr.GrpcSink(url))
    rec = rr.RecordingStream(application_id)
    if spawn:
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            # The viewer would start, fail to open a window and exit, and rerun would only warn.
            raise InputError(
                "cannot spawn a rerun viewer without a display (DISPLAY and WAYLAND_DISPLAY are unset); record "
                "to a file, or connect to a viewer running elsewhere"
            )
        try:
            # connect=False: the sinks are set together below, so that a file and a viewer can both get the data.
            rec.spawn(port=VIEWER_PORT, connect=False)
        except RuntimeError as exc:  # rerun's message, on several lines, says how to install the viewer
            raise InputError(f"could not start a rerun viewer: {str(exc).splitlines()[0]}") from None
        url = f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"
        check_listening(url)  # a viewer that failed to start is only a warning of rerun's
        sinks.append(rr.GrpcSink(url))
    if out is not None:
        path = Path(out)
        if path.suffix != ".rrd":
            raise InputError(f"rerun recordings end in .rrd, got {str(path)!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    rec.set_sinks(*sinks)
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def close_recording(rec: rr.RecordingStream) -> None:
    """Deliver what is buffered and close the sinks; a viewer gone meanwhile is a warning, not a traceback."""
    try:
        rec.flush(timeout_sec=CLOSE_TIMEOUT_S)
    except RuntimeError as exc:
        print(f"warning: rerun viewer: not all of the recording arrived ({exc})", file=sys.stderr)
    rec.disconnect()


__all__ = [
    "CLOSE_TIMEOUT_S",
    "DEFAULT_VIEWER_URL",
    "PROBE_TIMEOUT_S",
    "VIEWER_PORT",
    "WORLD",
    "check_listening",
    "close_recording",
    "open_recording",
    "viewer_url",
]
