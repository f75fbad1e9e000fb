# SPDX-License-Identifier: MIT
"""The lab's ASGI application and its server.

Why starlette + uvicorn: the sample clock must run in the same event loop as the sockets (one
thread, no locks between the clock and the input it samples), so the server has to be asyncio
and let the application own a long-running task; starlette is a small ASGI toolkit whose
WebSocket, routing and static-file parts are all this needs (no ORM, templates or
middleware stack to carry), and uvicorn is its reference server with the ``websockets``
protocol implementation. aiohttp would do as well; starlette keeps the application a plain ASGI
callable, testable on any ASGI server.

Routes: ``/`` the participant's page and ``/ws/participant`` its socket (input only);
``/experimenter?key=K`` the experimenter's page and ``/ws/experimenter?key=K`` its socket (the
protocol: start, abort), refused without the session's key, so the participant's browser
cannot drive the protocol; ``/status`` the session as JSON (read-only); ``/static/...`` the
pages' scripts (package data, no build step, nothing from a CDN).
"""
from __future__ import annotations

import asyncio
import contextlib
import hmac
import os
import socket
from typing import Optional

from starlette.applications import Starlette
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from tvid.lab.messages import MAX_BYTES
from tvid.lab.session import Client, LabSession

__all__ = ["build_app", "serve", "STATIC", "CLOSE_REFUSED", "CLOSE_KEY", "CLOSE_SERVER_STOPPING"]

STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
CLOSE_REFUSED = 4409        # WebSocket close codes (4000-4999: the application's own)
CLOSE_KEY = 4403
CLOSE_SERVER_STOPPING = 1012    # RFC 6455 "service restart": what uvicorn sends when it stops


async def _serve_socket(ws: WebSocket, client: Client, on_text) -> Optional[int]:
    """Pump ``client``'s queue out and feed what arrives to ``on_text`` until the page goes;
    the close code (None when the socket failed)."""
    pump = asyncio.get_running_loop().create_task(client.pump())
    code = None
    try:
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                code = msg.get("code")
                break
            text = msg.get("text")
            on_text(text if text is not None else (msg.get("bytes") or b""))
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        client.closed = True
        pump.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await pump
    return code


def build_app(session: LabSession, key: str) -> Starlette:
    """The application of ``session``; ``key`` guards the experimenter's socket."""

    def key_ok(given: Optional[str]) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), key.encode())

    async def participant_page(request):
        return FileResponse(os.path.join(STATIC, "participant.html"))

    async def experimenter_page(request):
        if not key_ok(request.query_params.get("key")):
            return PlainTextResponse("the experimenter's page needs the session key: use the URL "
                                     "tvid lab printed", status_code=403)
        return FileResponse(os.path.join(STATIC, "experimenter.html"))

    async def status(request):
        return JSONResponse(session.status())

    async def participant_socket(ws: WebSocket):
        await ws.accept()
        client = Client(ws.send_text, "participant")
        refused = session.participant_connected(client)
        if refused is not None:
            await ws.send_json({"type": "refused", "message": refused})
            await ws.close(CLOSE_REFUSED, refused[:120])
            return
        code = None
        try:
            code = await _serve_socket(ws, client, lambda raw: session.participant_message(client, raw))
        finally:
            # uvicorn closes every socket with 1012 when it stops, before the lifespan's end
            session.participant_disconnected(client, server_stopping=code == CLOSE_SERVER_STOPPING)

    async def experimenter_socket(ws: WebSocket):
        await ws.accept()
        if not key_ok(ws.query_params.get("key")):
            session.refused["experimenter_key"] += 1
            await ws.close(CLOSE_KEY, "wrong or missing session key")
            return
        client = Client(ws.send_text, "experimenter")
        session.experimenter_connected(client)
        try:
            await _serve_socket(ws, client, lambda raw: session.experimenter_message(client, raw))
        finally:
            session.experimenter_disconnected(client)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await session.close()

    routes = [Route("/", participant_page), Route("/experimenter", experimenter_page),
              Route("/status", status), WebSocketRoute("/ws/participant", participant_socket),
              WebSocketRoute("/ws/experimenter", experimenter_socket),
              Mount("/static", StaticFiles(directory=STATIC), name="static")]
    return Starlette(routes=routes, lifespan=lifespan)


def make_server(app, host: str = "127.0.0.1", port: int = 8022):
    """A uvicorn server of ``app`` with the socket bound already (port 0: any free port; the
    bound port is ``sock.getsockname()[1]``). Returns (server, sock)."""
    import uvicorn

    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    config = uvicorn.Config(app, log_level="warning", ws="websockets-sansio", ws_max_size=MAX_BYTES * 4,
                            lifespan="on")
    return uvicorn.Server(config), sock


def serve(app, host: str = "127.0.0.1", port: int = 8022) -> None:
    """Serve ``app`` until interrupted (Ctrl-C stops it; a run in flight is then recorded)."""
    server, sock = make_server(app, host, port)
    asyncio.run(server.serve(sockets=[sock]))
