"""The 3D scene server: one viser server (its own thread and port), one :class:`Session` per tab.

Owned by the job service's lifespan (``create_app``), which starts it after the workers and stops
it before them. Open ``http://<host>:<port>/?job=<id>`` to replay a finished job at once, and
``http://<host>:<port>/?comparison=<id>`` to replay a finished comparison, one vehicle per controller.

With an API token, the scene admits only a browser whose websocket handshake carries it in the
``uuv_token`` cookie (set by the API's ``/scene?token=`` door or by the dashboard): any other is
closed with 4401 before a message is exchanged, and gets no panel, so it can start, stop, edit or
replay nothing (the panel's jobs run with the server's token, on behalf of admitted browsers only).
"""

from __future__ import annotations

import threading
import traceback
from functools import partial
from typing import Any

import viser
from viser import _messages

from app.scene.client import HttpJobService, JobService
from app.scene.session import Session
from app.scene.token import WS_UNAUTHORIZED, cookie_token_matches

URL_KEYS = ("job", "comparison")  # the query parameters that open a replay
URL_TIMEOUT_S = 3.0
# viser 1.1.1 keeps localStorage keys written through its API under this prefix (MessageHandler.tsx)
VISER_STORAGE_PREFIX = "viser-user:"


def requested_replay(client: viser.ClientHandle) -> dict[str, str]:
    """The ``?job=`` and ``?comparison=`` of the tab's URL that are set.

    viser has no public call for the page URL: the tab copies them into its localStorage (a
    one-line script) and the server reads them back through the public localStorage API.
    """
    script = "const q = new URLSearchParams(window.location.search);" + "".join(
        f"localStorage.setItem('{VISER_STORAGE_PREFIX}uuv-{key}', q.get('{key}') || '');" for key in URL_KEYS
    )
    client._websock_connection.queue_message(_messages.RunJavascriptMessage(source=script))
    found: dict[str, str] = {}
    for key in URL_KEYS:
        try:
            value = client.local_storage.get_item(f"uuv-{key}", timeout=URL_TIMEOUT_S)
        except (RuntimeError, TimeoutError):
            return found
        if value:
            found[key] = value
    return found


class SceneServer:
    """Start and stop the viser server; build a session for each tab that connects."""

    def __init__(
        self,
        api_url: str,
        host: str = "127.0.0.1",
        port: int = 8080,
        jobs: JobService | None = None,
        api_token: str | None = None,
    ) -> None:
        self.host = host
        self.port = port
        self.jobs = jobs or HttpJobService(api_url, token=api_token)
        self.token = api_token
        self.admitted: set[int] = set()  # clients whose handshake carried the token (with a token set)
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        self._server: viser.ViserServer | None = None

    def start(self) -> None:
        server = viser.ViserServer(host=self.host, port=self.port, label="UUV docking: PMPC-FTTSMC", verbose=False)
        if self.token is not None:
            # viser's connection-level hook runs right after the handshake, before any message is sent
            # or read: its ViserServer-level one comes only after the tab's first camera message
            sockets = server._websock_server
            sockets.on_client_connect(partial(self._admit, sockets._live_connections))
            sockets.on_client_disconnect(lambda c: self.admitted.discard(c.client_id))
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        self._server = server

    @property
    def bound_port(self) -> int:
        """The port the server listens on (viser moves on if the asked one is taken)."""
        return self._server.get_port() if self._server is not None else self.port

    def stop(self) -> None:
        with self._lock:
            for session in self.sessions.values():
                session.close()
            self.sessions.clear()
        if self._server is not None:
            self._server.stop()
            self._server = None
        if isinstance(self.jobs, HttpJobService):
            self.jobs.close()

    async def _admit(self, live: dict[int, Any], connection: Any) -> None:
        """Admit a client whose handshake (in ``live``, viser's sockets) carried the token in its cookie;
        close any other (4401)."""
        assert self.token is not None
        socket = live.get(connection.client_id)
        if socket is None:
            return
        cookies = "; ".join(socket.request.headers.get_all("Cookie")) if socket.request is not None else ""
        if cookie_token_matches(cookies, self.token):
            self.admitted.add(connection.client_id)
            return
        await socket.close(WS_UNAUTHORIZED, "the 3D scene needs the API token: open /scene?token=<token> on the API")

    def _connect(self, client: viser.ClientHandle) -> None:
        if self.token is not None and client.client_id not in self.admitted:
            return  # refused at its handshake; a message it sent before the close builds nothing
        asked = requested_replay(client)
        try:
            session = Session(client, self.jobs, replay_first=bool(asked))
        except Exception:  # noqa: BLE001 - one tab failing to build must not take the server down
            traceback.print_exc()
            return
        with self._lock:
            self.sessions[client.client_id] = session
        if "comparison" in asked:
            session.load_replay(asked["comparison"], play=True, comparison=True)
        elif "job" in asked:
            session.load_replay(asked["job"], play=True)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
