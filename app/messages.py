"""Everything that crosses a process or the wire, declared once (as viser's ``_messages.py`` does).

Plain ``TypedDict``s, so that a message is an ordinary dict on the way (a multiprocessing pipe, a
Dask event topic, a websocket's JSON) and a typed one in the code on either side:

- a worker reports :class:`Started`, :class:`Compiling` while it builds the run's native code (a
  shape's first run in a process), then :class:`Progress` (the newest :class:`Frame`, and the frames
  made since the last report: a job nobody watches batches them; see :mod:`app.api.worker`), and
  its executor reports :class:`Finished` with the :class:`Outcome`;
- a websocket client receives :class:`Frame`\\ s, then one :class:`FinalMessage`;
- a job is in one of :data:`JOB_STATUSES`; :data:`ENDED` are those it never leaves (``GET /api/health``
  serves both lists, so the dashboard reads them instead of keeping a copy).

Only the standard library here: the scene, the API, the workers and the test probes all import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final, Literal, NotRequired, TypedDict, get_args

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]
ACTIVE: Final[tuple[JobStatus, ...]] = ("queued", "running")
ENDED: Final[tuple[JobStatus, ...]] = ("succeeded", "failed", "cancelled", "interrupted")
JOB_STATUSES: Final[tuple[JobStatus, ...]] = get_args(JobStatus)
RunStatus = Literal["succeeded", "failed", "cancelled"]  # how a simulation itself ends (app.sim.runner)

Metrics = dict[str, Any]  # the measures of a run (app.report.writer.result_summary): nested, JSON-ready


class BySubproblem(TypedDict):
    """A value of one sample for HMPC with its fallbacks (``H``) and SMPC (``S``); null where none ran."""

    H: float | None
    S: float | None


class Frame(TypedDict):
    """One sample of a run for a live client (SI units, radians; NaN sent as null)."""

    type: Literal["frame"]
    t: float  # s
    eta: list[float | None]  # (6,) position (m) and attitude (rad)
    eta_hat: list[float | None]  # (6,) the pose the controller saw: the navigation's estimate (m, rad)
    nu: list[float | None]  # (6,) body velocities (m/s, rad/s)
    p_d: list[float | None]  # (3,) desired position (m)
    psi_path: float | None  # heading of the path tangent (rad; null for a run stored without it)
    tau: list[float | None]  # (6,) applied force (N, N m)
    tau_min: list[float | None]  # (6,) least applied force over the samples since the previous frame (N, N m)
    tau_max: list[float | None]  # (6,) greatest applied force over them (N, N m)
    tau_cmd: list[float | None]  # (6,) force the controller commanded, before vehicle.tau_max (N, N m)
    tau_d: list[float | None]  # (6,) the true disturbance of the sample, Eq. 54 (N, N m)
    tau_d_hat: list[float | None]  # (6,) estimated disturbance (N, N m)
    w_H: float | None  # HMPC weight, Eq. 38
    phase: int  # app.sim.phases.Phase
    iterations: BySubproblem  # solver iterations
    solve_ms: BySubproblem  # solve wall time (ms)
    error: float | None  # ||p - p_d|| (m)
    act: dict[str, float | None]  # each actuator's state by name (rev/s, rad, N; vehicle.actuation; none: generalized)
    act_limits: dict[str, float]  # each one's limit (its state's bound, same units)
    wall: float | None  # Unix time the worker computed it (null in a replay from files)


class FinalMessage(TypedDict):
    """The last websocket message of a job."""

    type: Literal["final"]
    status: JobStatus
    reason: str
    metrics: Metrics | None


@dataclass(frozen=True)
class Event:
    """Something a run recorded and recovered from (or stopped on), at sample ``k``: declared once, for
    the run, the worker's outcome (pickled across a process or Dask), the database row and the API."""

    k: int
    t: float  # s
    kind: str
    detail: str


class EditRecord(TypedDict):
    """An edit a run applied before sample ``k`` (fields of :class:`app.config.schema.Edit`)."""

    k: int
    overrides: dict[str, Any]


StreamMessage = Frame | FinalMessage  # what a job's websocket sends


class StudyPoint(TypedDict):
    """What one run adds to a docking study (app.report.study), small enough to store per job."""

    t_end: float  # time of the run's last sample (s)
    error: list[float | None]  # ||p - p_d|| (m) at times evenly spread over [0, t_end] (null: not finite)
    offset: list[float] | None  # where it crossed the entry plane, [right, down] of the station's axis (m)
    docked: bool | None  # the verdict (null: no station)
    funnel_radius: float  # dock.funnel_radius (m)


class Outcome(TypedDict):
    """How a job ended, as its worker reports it to the server (small and JSON-ready)."""

    status: JobStatus
    reason: str
    metrics: Metrics | None
    events: list[Event]
    version: str | None
    edits: list[EditRecord] | None  # the run's edit schedule, live edits included (None: it never ran)
    study: NotRequired[StudyPoint]  # what it adds to a docking study (absent: it never ran)


class Started(TypedDict):
    kind: Literal["started"]
    job: str


class CompileStatus(TypedDict):
    """How far the native code of a run is built, before its first sample (app.prepare)."""

    built: int  # native libraries ready
    total: int  # native libraries the run needs


class Compiling(TypedDict):
    kind: Literal["compiling"]
    job: str
    status: CompileStatus


class Progress(TypedDict):
    kind: Literal["progress"]
    job: str
    progress: float  # fraction of the samples computed, 0..1
    frame: Frame  # the newest sample computed
    earlier: list[Frame]  # frames made since the previous report, before `frame`, in time order


class Finished(TypedDict):
    kind: Literal["finished"]
    job: str
    outcome: Outcome


WorkerMessage = Started | Compiling | Progress | Finished


def failure(reason: str) -> Outcome:
    """The outcome of a job that failed before it produced results."""
    return {"status": "failed", "reason": reason, "metrics": None, "events": [], "version": None, "edits": None}


def final_message(status: JobStatus, reason: str, metrics: Metrics | None) -> FinalMessage:
    return {"type": "final", "status": status, "reason": reason, "metrics": metrics}
