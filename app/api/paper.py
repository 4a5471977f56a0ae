"""A finished comparison beside what the paper reports for its scenario (only Case 1 has numbers)."""

from __future__ import annotations

from collections.abc import Sequence

from app.api.db import JobRow
from app.api.schemas import PaperComparison, PaperRow
from app.api.storage import ResultStore
from app.report.paper import PAPER_CASE1, PROPOSED, mean_sample_iterations, reduction_pct

PAPER_SCENARIOS = {"case1": PAPER_CASE1}  # scenario name -> the paper's numbers for it


def paper_comparison(jobs: Sequence[JobRow], store: ResultStore) -> PaperComparison | None:
    """The paper's numbers for the jobs' scenario beside ours, measured as the paper does (settling
    time; mean iterations per sample, Fig. 7; PMPC-FTTSMC's reductions against each baseline, in %).
    None when the paper reports no numbers for that scenario."""
    scenario = jobs[0].config["name"] if jobs else None
    paper = PAPER_SCENARIOS.get(scenario or "")
    if paper is None:
        return None
    done = [job for job in jobs if job.status == "succeeded" and job.metrics is not None]
    settling = {job.config["controller"]: job.metrics["settling_time_s"] for job in done}  # type: ignore[index]
    iterations = {job.config["controller"]: _mean_iterations(store, job.id) for job in done}
    rows = [
        PaperRow(measure="settling_time_s", controller=c, paper=paper["settling_time_s"].get(c), ours=settling[c])
        for c in settling
    ]
    rows += [PaperRow(measure="mean_iterations", controller=c, paper=None, ours=iterations[c]) for c in iterations]
    baselines = [c for c in settling if c != PROPOSED] if PROPOSED in settling else []
    for measure, ours in (("iteration_reduction_pct", iterations), ("settling_reduction_pct", settling)):
        rows += [
            PaperRow(
                measure=measure, controller=c, paper=paper[measure].get(c), ours=reduction_pct(ours[PROPOSED], ours[c])
            )
            for c in baselines
        ]
    return PaperComparison(scenario=scenario or "", rows=rows)


def _mean_iterations(store: ResultStore, job_id: str) -> float | None:
    table = store.timeseries(job_id)
    if table is None:
        return None
    return mean_sample_iterations(table.column("iter_H").to_numpy(), table.column("iter_S").to_numpy())
