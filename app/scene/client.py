"""The scene's view of the job service: its REST API and websocket on loopback.

Runs started from the scene are ordinary jobs (stored, listed, streamable): the scene is just
another client of the service, which keeps it free of the service's internals.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import httpx
from websockets.sync.client import connect

from app.messages import StreamMessage

SCENE_PACE = 1.0  # runs started from the scene play in real time


class JobError(RuntimeError):
    """The service refused a request; ``detail`` is its answer."""

    def __init__(self, status: int, detail: Any) -> None:
        super().__init__(f"{status}: {detail}")
        self.status = status
        self.detail = detail

    def fields(self) -> str:
        """The refused fields and reasons, one line."""
        if isinstance(self.detail, list):
            return "; ".join(f"{e['loc'][-1]}: {e['msg']}" for e in self.detail)
        return str(self.detail)


@dataclass(frozen=True)
class UpdateAnswer:
    sent: bool
    restart: list[str]


class JobService(Protocol):
    """What a scene session needs from the job service (a fake in unit tests)."""

    def preset(self, name: str) -> dict[str, Any]: ...

    def presets(self) -> list[str]: ...

    def submit(self, preset: str, overrides: dict[str, Any]) -> str: ...

    def rerun(self, job_id: str) -> str: ...

    def cancel(self, job_id: str) -> None: ...

    def update(self, job_id: str, overrides: dict[str, Any]) -> UpdateAnswer: ...

    def job(self, job_id: str) -> dict[str, Any]: ...

    def config(self, job_id: str) -> dict[str, Any]: ...

    def timeseries(self, job_id: str, every: int) -> dict[str, list[Any]]: ...

    def comparison(self, comparison_id: str) -> dict[str, Any]: ...

    def frames(self, job_id: str) -> Iterator[StreamMessage]: ...


class HttpJobService:
    """:class:`JobService` over HTTP; one instance per scene server (httpx clients are thread-safe)."""

    def __init__(
        self,
        base_url: str,
        timeout: float = 10.0,
        token: str | None = None,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self._auth = {"Authorization": f"Bearer {token}"} if token else {}
        self._http = httpx.Client(base_url=self.base_url, timeout=timeout, headers=self._auth, transport=transport)

    def close(self) -> None:
        self._http.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        response = self._http.request(method, path, **kwargs)
        if response.status_code >= 400:
            try:
                detail = response.json().get("detail")
            except ValueError:
                detail = response.text
            raise JobError(response.status_code, detail)
        return response.json() if response.content else None

    def presets(self) -> list[str]:
        return [p["name"] for p in self._call("GET", "/api/presets")["data"]]

    def preset(self, name: str) -> dict[str, Any]:
        return self._call("GET", f"/api/presets/{name}")

    def submit(self, preset: str, overrides: dict[str, Any]) -> str:
        """A job for the scene: in real time, so that people can watch it and edit it mid-run; with its
        figures, as any job."""
        body = {"preset": preset, "overrides": overrides, "figures": True, "pace": SCENE_PACE}
        return self._call("POST", "/api/jobs", json=body)["id"]

    def rerun(self, job_id: str) -> str:
        """A new job that re-runs ended job ``job_id`` (its config and edit schedule); the original stays."""
        return self._call("POST", f"/api/jobs/{job_id}/rerun")["id"]

    def cancel(self, job_id: str) -> None:
        try:
            self._call("POST", f"/api/jobs/{job_id}/cancel")
        except JobError as exc:
            if exc.status != 409:  # already ended: nothing to stop
                raise

    def update(self, job_id: str, overrides: dict[str, Any]) -> UpdateAnswer:
        answer = self._call("POST", f"/api/jobs/{job_id}/updates", json={"overrides": overrides})
        return UpdateAnswer(answer["sent"], answer["restart"])

    def job(self, job_id: str) -> dict[str, Any]:
        return self._call("GET", f"/api/jobs/{job_id}")

    def config(self, job_id: str) -> dict[str, Any]:
        return self._call("GET", f"/api/jobs/{job_id}/config")

    def timeseries(self, job_id: str, every: int) -> dict[str, list[Any]]:
        return self._call("GET", f"/api/jobs/{job_id}/timeseries", params={"format": "json", "every": every})["data"]

    def comparison(self, comparison_id: str) -> dict[str, Any]:
        """A comparison with its child jobs, one per controller, in the comparison's order."""
        return self._call("GET", f"/api/comparisons/{comparison_id}")

    def frames(self, job_id: str) -> Iterator[StreamMessage]:
        """The job's frames (a replay of what was computed, then live) until its final message."""
        url = self.base_url.replace("http", "ws", 1) + f"/ws/jobs/{job_id}?rate=20&replay=300"
        with connect(url, open_timeout=10, additional_headers=self._auth) as ws:
            for raw in ws:
                message = json.loads(raw)
                yield message
                if message.get("type") == "final":
                    return
