"""Request and response bodies of the job service (pydantic models at the HTTP edge)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from app.api.db import JobRow
from app.config.loader import in_force, validate
from app.messages import ENDED, JOB_STATUSES, CompileStatus, Event, JobStatus

GroupStatus = Literal["queued", "running", "done"]
REQUEST = ConfigDict(extra="forbid", allow_inf_nan=False)
UtcTime = Annotated[datetime, AfterValidator(lambda t: t.replace(tzinfo=UTC) if t.tzinfo is None else t)]
DOTTED = r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$"


class FieldError(BaseModel):
    loc: list[str | int] = Field(description='Where: "body" and the field path, e.g. ["body", "overrides", "pmpc.Np"]')
    msg: str
    type: str


class ErrorPublic(BaseModel):
    """Every error answer of the service (app.api.errors)."""

    detail: str | list[FieldError] = Field(description="A message, or one entry per bad field")


_ERRORS: dict[int, dict[str, Any]] = {
    404: {"description": "No such job, comparison, sweep, preset or result file"},
    409: {"description": "The job's state does not allow this (e.g. it has already ended)"},
    429: {
        "description": "The queue, or this client's share of it, is full; retry after the given seconds",
        "headers": {"Retry-After": {"description": "Seconds to wait", "schema": {"type": "integer"}}},
    },
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for the error answers a route can give."""
    return {code: {"model": ErrorPublic, **_ERRORS[code]} for code in codes}


class ScenarioRequest(BaseModel):
    """A scenario as the CLI takes it: a preset (or a full config), and dotted overrides (``--set``)."""

    model_config = REQUEST

    preset: str | None = Field(None, description="Preset name (GET /api/presets); or give `config`")
    config: dict[str, Any] | None = Field(None, description="A full config tree (missing fields take defaults)")
    solver: str | None = Field(None, description="Shorthand for overrides['solver.name']")
    overrides: dict[str, Any] = Field(default_factory=dict, description='Dotted fields, e.g. {"pmpc.Np": 20}')

    @model_validator(mode="after")
    def _one_source(self) -> ScenarioRequest:
        if (self.preset is None) == (self.config is None):
            raise ValueError("give exactly one of `preset` and `config`")
        return self


def examples(*bodies: dict[str, Any]) -> ConfigDict:
    """A request model's config with example bodies that run as they are (Swagger's "Try it out"
    starts from the first)."""
    return ConfigDict(**REQUEST, json_schema_extra={"examples": list(bodies)})


class JobCreate(ScenarioRequest):
    model_config = examples(
        {"preset": "case1", "overrides": {"duration": 2}, "figures": False},
        {
            "config": {"name": "my-run", "duration": 2, "constraints": {"docking": {"roll_max": "2deg"}}},
            "controller": "mpc-smc",
            "figures": False,
        },
    )

    controller: str | None = Field(None, description="Shorthand for overrides['controller']")
    figures: bool = Field(True, description="Also render the PNG figures (a few seconds per job)")
    pace: float | None = Field(
        None,
        gt=0.0,
        le=1000.0,
        description="Run at most this many times faster than real time (1: real time, for demos and live "
        "edits); null: as fast as possible",
    )


class SolveSummary(BaseModel):
    """Per-step figures of one solver over a run (null where it reported none)."""

    count: int = Field(description="Steps that reported a figure")
    mean: float | None
    p50: float | None
    p99: float | None
    max: float | None
    total: float | None


class SolverSummaries(BaseModel):
    H: SolveSummary = Field(description="HMPC (or the mpc baseline's NLP)")
    S: SolveSummary = Field(description="SMPC")


class PhaseMeasures(BaseModel):
    samples: int
    max_roll_excess_rad: float
    max_pitch_excess_rad: float
    time_in_violation_s: float


class MetricsPublic(BaseModel):
    """The measures of a run (metrics.json; SPEC section 7). Further measures may be present."""

    model_config = ConfigDict(extra="allow")

    scenario: str
    controller: str
    solver: str
    status: str
    reason: str
    version: str | None = None
    settling_band_m: float | None = None
    settling_time_s: float | None = None
    rms_error_after_settling_m: float | None = None
    max_error_after_settling_m: float | None = None
    final_error_m: float | None = None
    error_stays_below_s: dict[str, float | None] = Field(
        default_factory=dict, description="Error level (m) to the time after which the error stays below it (s)"
    )
    phases: dict[str, PhaseMeasures] = Field(default_factory=dict, description="Attitude-bound excess per phase")
    iterations: SolverSummaries | None = None
    solve_time_ms: SolverSummaries | None = None
    observer_rms_error: list[float | None] | None = None
    observer_convergence_time_s: list[float | None] | None = None
    prescribed_transition_s: float | None = None
    transition_duration_s: float | None = None
    infeasible_events: int | None = None
    control_effort_Ns: float | None = None
    chattering_N: float | None = None
    tau_peak: list[float] | None = Field(None, description="Peak applied |tau| per axis (N, N m)")
    tau_cmd_peak: list[float] | None = Field(None, description="Peak commanded |tau| per axis (N, N m)")
    saturation_fraction: list[float] | None = Field(
        None, description="Fraction of samples each axis was saturated at vehicle.tau_max (null: no limit)"
    )
    actuator_at_limit: dict[str, float] | None = Field(
        None, description="vehicle.actuation: share of samples each actuator's command was at its limit"
    )
    fin_at_rate_limit: dict[str, float] | None = Field(
        None, description="vehicle.actuation: share of samples each fin moved at its rate limit"
    )
    k_T1_used: int | None = Field(
        None, description="The sample the transition started at (k_T1, or the range trigger's)"
    )
    docked: bool | None = Field(None, description="Docking verdict at the entry plane (null: no station)")
    dock_time_s: float | None = Field(None, description="First crossing of the station's entry plane (s)")
    dock_miss_m: float | None = Field(None, description="Lateral offset from the station's axis at the crossing (m)")
    dock_heading_error_rad: float | None = Field(None, description="Heading off the station's axis at the crossing")
    dock_pitch_error_rad: float | None = Field(None, description="Pitch off the station's axis at the crossing")
    dock_speed_mps: float | None = Field(None, description="Speed at the crossing (m/s)")
    dock_reason: str | None = Field(
        None, description="Which tolerance failed, or that the entry plane was never reached (null: docked)"
    )
    dock_crossing: list[float] | None = Field(None, description="Where the entry plane was crossed [x, y, z] (m)")
    samples: int | None = None
    build_time_s: float | None = None
    wall_time_s: float | None = None
    real_time_factor: float | None = None


def solver_label(config: dict[str, Any]) -> str:
    """The solver a job's MPC runs: the mpc baseline solves its NLP with ipopt whatever ``solver.name``
    says (app.control.nmpc); the other controllers use ``solver.name``."""
    return "ipopt" if config["controller"] == "mpc" else config["solver"]["name"]


class CompilePublic(BaseModel):
    """How far a job's native code is built (app.messages.CompileStatus)."""

    built: int = Field(description="Native libraries ready")
    total: int = Field(description="Native libraries the run needs")


class EditPublic(BaseModel):
    k: int = Field(description="The sample from which it applies")
    t: float = Field(description="Its time, k T (s)")
    overrides: dict[str, Any] = Field(description="The dotted fields it set and their values")


class JobPublic(BaseModel):
    id: str
    status: JobStatus
    progress: float = Field(description="Fraction of the samples computed, 0..1")
    scenario: str
    controller: str
    solver: str = Field(description="The solver its MPC runs (ipopt for the mpc baseline)")
    prescribed_transition_s: float = Field(
        description="T (k_T2 - k_T1), Eq. 31 (s), with the values in force at the end"
    )
    created_at: UtcTime
    started_at: UtcTime | None
    finished_at: UtcTime | None
    queued_s: float | None = Field(description="Time from submission to start (s)")
    run_s: float | None = Field(description="Time from start to end (s)")
    reason: str = Field(description="Why the job failed, was cancelled or interrupted")
    figures: bool = Field(description="It renders PNG figures: after it ends, one by one (GET .../figures)")
    metrics: MetricsPublic | None
    comparison_id: str | None
    sweep_id: str | None
    point: dict[str, float] | None
    rerun_of: str | None = Field(description="The job this one re-runs (same config and edit schedule)")
    reruns: list[str] = Field(description="The jobs that re-run this one, oldest first")
    edits: list[EditPublic] = Field(
        description="The edit schedule: the edits it was submitted with and the live edits it applied, in "
        "sample order (its config's `edits`; live edits join when the job ends)"
    )
    compiling: CompilePublic | None = Field(
        None,
        description="While a running job builds its native code, before its first sample (a configuration's "
        "first run in a worker): libraries built of those it needs; null otherwise",
    )

    @classmethod
    def from_row(
        cls, row: JobRow, reruns: list[str], progress: float | None = None, compiling: CompileStatus | None = None
    ) -> JobPublic:
        def span(a: datetime | None, b: datetime | None) -> float | None:
            return (b - a).total_seconds() if a and b else None

        cfg = row.config
        config = validate(cfg)
        return cls(
            id=row.id,
            status=row.status,
            progress=row.progress if progress is None else progress,
            scenario=cfg["name"],
            controller=cfg["controller"],
            solver=solver_label(cfg),
            prescribed_transition_s=in_force(config).prescribed_transition_s,
            created_at=row.created_at,
            started_at=row.started_at,
            finished_at=row.finished_at,
            queued_s=span(row.created_at, row.started_at),
            run_s=span(row.started_at, row.finished_at),
            reason=row.reason,
            figures=row.figures,
            metrics=row.metrics,  # type: ignore[arg-type]
            comparison_id=row.comparison_id,
            sweep_id=row.sweep_id,
            point=row.point,
            rerun_of=row.rerun_of,
            reruns=reruns,
            edits=[EditPublic(k=e.k, t=e.k * config.T, overrides=e.overrides) for e in config.edits],
            compiling=None if compiling is None else CompilePublic(**compiling),
        )


class LiveUpdateCreate(BaseModel):
    model_config = examples({"overrides": {"fttsmc.k1": 0.5, "constraints.docking.roll_max": "2deg"}})

    overrides: dict[str, Any] = Field(min_length=1, description='Dotted fields, e.g. {"fttsmc.k1": 0.5}')


class LiveUpdatePublic(BaseModel):
    job_id: str
    sent: bool = Field(description="The edit was handed to the running job; it applies from its next samples")
    restart_needed: bool = Field(description="Some fields cannot change mid-run: cancel and resubmit to use them")
    live: list[str] = Field(description="Changed fields a running job can take")
    restart: list[str] = Field(description="Changed fields that need a restart (nothing was sent)")
    k_next: int = Field(
        description="The sample the edit was judged against (k_T1/k_T2 must lie after it): where the job is "
        "now (its last streamed sample, moved on at its recent pace), plus a lead for the edit to reach it: "
        "50 samples, or what the job runs in 0.5 s if more. The job takes it at or before this sample; its "
        "config_updated event records the exact one"
    )


class TimeseriesPublic(BaseModel):
    """A job's time series as JSON: one array per column (SI units, radians; null where not finite)."""

    columns: list[str]
    count: int = Field(description="Rows (samples) returned")
    data: dict[str, list[float | None]] = Field(description="Column name to its values, one per row")


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int = Field(description="Jobs matching the filter (all pages)")


class EventsPublic(BaseModel):
    data: list[Event]
    count: int


class FiguresPublic(BaseModel):
    data: list[str] = Field(description="Figure names; fetch /api/jobs/{id}/figures/{name}.png")
    count: int


class StatusesPublic(BaseModel):
    """The states a job can be in (app.messages), for clients that must not keep a copy."""

    all: list[JobStatus] = Field(default_factory=lambda: list(JOB_STATUSES), description="Every job status")
    ended: list[JobStatus] = Field(
        default_factory=lambda: list(ENDED), description="Statuses a job never leaves (it can only be re-run)"
    )


class HealthPublic(BaseModel):
    status: Literal["ok"]
    version: str
    executor: str
    workers: int
    queued: int
    running: int
    statuses: StatusesPublic = Field(default_factory=StatusesPublic)
    events: dict[str, str] = Field(
        default_factory=dict, description="What each event kind of a run means, in words (app.simulate.event_meanings)"
    )


class ScenePublic(BaseModel):
    enabled: bool = Field(description="The 3D scene server runs with this service")
    port: int = Field(description="Its HTTP port on this host")


class PresetSummary(BaseModel):
    name: str
    description: str


class PresetsPublic(BaseModel):
    data: list[PresetSummary]
    count: int


class FieldInfo(BaseModel):
    """One leaf of the config tree, with what a form needs to edit it."""

    field: str = Field(description="Dotted name, as in overrides")
    value: Any
    type: str
    unit: str | None
    description: str | None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: float | None = None
    exclusive_maximum: float | None = None
    choices: list[Any] | None = None
    length: int | None = Field(None, description="Number of entries of a vector field")


class PresetPublic(BaseModel):
    name: str
    description: str
    config: dict[str, Any]
    fields: list[FieldInfo]
    json_schema: dict[str, Any] = Field(description="JSON schema of the whole config tree")


class TableRow(BaseModel):
    metric: str
    values: dict[str, float | None] = Field(description="Column name to value (null: not available)")


class MetricsTable(BaseModel):
    columns: list[str]
    rows: list[TableRow]


class ComparisonCreate(ScenarioRequest):
    model_config = examples(
        {"preset": "case1", "controllers": ["pmpc-fttsmc", "mpc-smc"], "overrides": {"duration": 2}},
        {"config": {"name": "my-comparison", "duration": 2}, "controllers": ["pmpc-fttsmc", "mpc-smc", "mpc"]},
    )

    controllers: list[str] = Field(min_length=1, max_length=8, description="One job per controller")
    metrics: list[str] | None = Field(None, max_length=100, description="Rows of the table (dotted metric names)")
    figures: bool = False

    @model_validator(mode="after")
    def _distinct(self) -> ComparisonCreate:
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError("controllers must be distinct")
        return self


class PaperRow(BaseModel):
    measure: str = Field(
        description="settling_time_s, mean_iterations, iteration_reduction_pct or settling_reduction_pct"
    )
    controller: str = Field(
        description="The controller measured; for a reduction, the baseline PMPC-FTTSMC is set against"
    )
    paper: float | None = Field(description="What the paper reports (null: it gives no number)")
    ours: float | None = Field(
        description="What we measured (null: not available, e.g. a solver that counts no iterations)"
    )


class PaperComparison(BaseModel):
    scenario: str = Field(description="The scenario whose paper numbers these are")
    rows: list[PaperRow]


class ComparisonPublic(BaseModel):
    id: str
    created_at: UtcTime
    status: GroupStatus
    controllers: list[str]
    jobs: list[JobPublic]
    table: MetricsTable | None = Field(description="Controllers side by side, once every job is done")
    paper: PaperComparison | None = Field(
        None, description="Once done: ours beside what the paper reports for this scenario (null if it reports none)"
    )


class GroupSummary(BaseModel):
    """What a list shows of every comparison or sweep: which, of what scenario, and how far it is."""

    id: str
    created_at: UtcTime
    status: GroupStatus
    scenario: str
    count: int = Field(description="Its jobs")
    done: int = Field(description="Its jobs that have ended")


class ComparisonSummary(GroupSummary):
    """A comparison in a list: what it compared and how far it is."""

    controllers: list[str]


class ComparisonsPublic(BaseModel):
    data: list[ComparisonSummary]
    count: int = Field(description="Comparisons matching the filter (all pages)")


class SweepParameter(BaseModel):
    model_config = REQUEST

    field: str = Field(
        pattern=DOTTED[:-1] + r"(\[[0-9]+\])?$",
        description="Numeric config field, dotted; a vector entry as `disturbance.phases[2]`",
    )
    values: list[float] | None = Field(None, min_length=1, max_length=1000, description="Grid values")
    low: float | None = Field(None, description="Monte Carlo: lower end of the uniform range")
    high: float | None = Field(None, description="Monte Carlo: upper end of the uniform range")


class SweepCreate(ScenarioRequest):
    model_config = examples(
        {
            "preset": "case2",
            "mode": "grid",
            "parameters": [{"field": "allocator.k_T1", "values": [1200, 1400, 1600]}],
            "overrides": {"duration": 2},
        },
        {
            "preset": "case2",
            "mode": "monte_carlo",
            "parameters": [{"field": "fttsmc.k1", "low": 0.5, "high": 2.0}],
            "samples": 4,
            "seed": 0,
            "overrides": {"duration": 2},
        },
    )

    controller: str | None = None
    mode: Literal["grid", "monte_carlo"]
    parameters: list[SweepParameter] = Field(min_length=1, max_length=8)
    samples: int | None = Field(None, ge=1, description="Monte Carlo: number of jobs")
    seed: int = Field(0, ge=0, description="Monte Carlo: random seed (same seed, same points)")
    metrics: list[str] | None = Field(None, max_length=100, description="Measures to aggregate (dotted names)")
    figures: bool = False

    @model_validator(mode="after")
    def _mode_fields(self) -> SweepCreate:
        for i, p in enumerate(self.parameters):
            if self.mode == "grid" and p.values is None:
                raise ValueError(f"parameters[{i}] ({p.field}): a grid needs `values`")
            if self.mode == "monte_carlo" and (p.low is None or p.high is None or p.low > p.high):
                raise ValueError(f"parameters[{i}] ({p.field}): Monte Carlo needs `low` <= `high`")
        if self.mode == "monte_carlo" and self.samples is None:
            raise ValueError("Monte Carlo needs `samples`")
        if len({p.field for p in self.parameters}) != len(self.parameters):
            raise ValueError("parameters must name distinct fields")
        return self


class SweepSummary(BaseModel):
    count: int
    mean: float | None
    std: float | None
    min: float | None
    max: float | None


class SweepPoint(BaseModel):
    job_id: str
    status: JobStatus
    values: dict[str, int | float] = Field(description="Swept field to its value (an integer field's is an integer)")
    metrics: dict[str, float | None]


class SweepTable(BaseModel):
    fields: list[str]
    metrics: list[str]
    rows: list[SweepPoint]
    summary: dict[str, SweepSummary] = Field(description="Per measure, over the succeeded jobs")


class StudySummary(BaseModel):
    """A sweep as a docking study: how many of its runs docked, with the 95 % Wilson score interval
    of the success rate (Wilson 1927; app.report.study)."""

    runs: int = Field(description="Ended runs with a docking verdict (a run that diverged counts as not docked)")
    docked: int = Field(description="Of those, the runs that docked")
    success_rate: float = Field(description="docked / runs")
    wilson_low: float = Field(description="Lower end of the 95 % Wilson score interval of the success rate")
    wilson_high: float = Field(description="Upper end of the 95 % Wilson score interval of the success rate")
    without_verdict: int = Field(
        description="Ended jobs without a verdict: cancelled, interrupted, or failed before they had measures"
    )


class SweepPublic(BaseModel):
    id: str
    created_at: UtcTime
    status: GroupStatus
    mode: str
    fields: list[str]
    count: int
    done: int
    study: StudySummary | None = Field(
        description="The docking success rate over the ended runs (null until a run has a verdict, or without a "
        "station); the error envelope and the crossings: GET /api/sweeps/{id}/study"
    )
    table: SweepTable


class EnvelopePublic(BaseModel):
    """Percentiles of the position error ||p - p_d|| across runs, at common times."""

    t: list[float] = Field(description="Times (s), evenly spread over the longest run")
    p5: list[float | None] = Field(description="5th percentile (m; null where no run covers t)")
    p50: list[float | None] = Field(description="Median (m)")
    p95: list[float | None] = Field(description="95th percentile (m)")
    runs: list[int] = Field(description="Runs covering each time (a run that failed early stops counting)")


class CrossingPublic(BaseModel):
    """Where one run crossed the station's entry plane, from the station's axis."""

    job_id: str
    right_m: float = Field(description="Offset to the right of a vehicle approaching along the axis (m)")
    down_m: float = Field(description="Offset downwards (m)")
    docked: bool


class StudyPublic(BaseModel):
    """A sweep as a docking study: the success rate, the error envelope, the entry-plane crossings."""

    sweep_id: str
    summary: StudySummary | None = Field(description="The success rate (null until a run has a verdict)")
    funnel_radius: float | None = Field(description="dock.funnel_radius of the runs (m; null if they differ)")
    envelope: EnvelopePublic | None = Field(description="Null until a run has ended with a stored error trace")
    crossings: list[CrossingPublic]
    never_crossed: int = Field(description="Runs with a verdict that never reached the entry plane")
    untraced: int = Field(description="Ended runs with no stored trace (run before this version): in no chart")


class SweepListItem(GroupSummary):
    """A sweep in a list: what it varied and how far it is."""

    mode: str
    fields: list[str]


class SweepsPublic(BaseModel):
    data: list[SweepListItem]
    count: int = Field(description="Sweeps matching the filter (all pages)")
