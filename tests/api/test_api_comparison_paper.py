"""A finished comparison beside the paper: only Case 1 has the paper's numbers; the jobs list can leave
out the jobs of comparisons and sweeps."""

from __future__ import annotations

import math

import pytest

from tests.support import wait_until

pytestmark = pytest.mark.timeout(180)


def finished(client, body: dict) -> dict:
    answer = client.post("/api/comparisons", json=body)
    assert answer.status_code == 202, answer.text

    def done() -> dict | None:
        cmp = client.get(f"/api/comparisons/{answer.json()['id']}").json()
        return cmp if cmp["status"] == "done" else None

    return wait_until(done, 150, "the comparison to finish")


def per_sample_mean(column_h: list, column_s: list) -> float | None:
    """Mean of HMPC's plus SMPC's iterations over the samples where either counted (Fig. 7)."""
    sums = [
        sum(v for v in (h, s) if v is not None)
        for h, s in zip(column_h, column_s, strict=True)
        if h is not None or s is not None
    ]
    return sum(sums) / len(sums) if sums else None


def test_case1_is_set_beside_the_papers_numbers(client):
    cmp = finished(
        client,
        {
            "preset": "case1",
            "controllers": ["pmpc-fttsmc", "mpc-smc"],
            "solver": "ipopt",
            "overrides": {"duration": 0.3},
        },
    )
    assert [j["status"] for j in cmp["jobs"]] == ["succeeded", "succeeded"], cmp["jobs"]
    paper = cmp["paper"]
    assert paper["scenario"] == "case1", paper
    rows = {(r["measure"], r["controller"]): r for r in paper["rows"]}
    assert rows[("settling_time_s", "pmpc-fttsmc")]["paper"] == 0.44
    assert rows[("settling_time_s", "mpc-smc")]["paper"] == 0.68
    assert rows[("iteration_reduction_pct", "mpc-smc")]["paper"] == 33.0
    assert ("iteration_reduction_pct", "pmpc-fttsmc") not in rows, "the proposed method is not set against itself"
    means = {}
    for job in cmp["jobs"]:
        data = client.get(f"/api/jobs/{job['id']}/timeseries").json()["data"]
        means[job["controller"]] = per_sample_mean(data["iter_H"], data["iter_S"])
        assert rows[("mean_iterations", job["controller"])]["ours"] == pytest.approx(means[job["controller"]])
    assert all(m is not None and m > 0 for m in means.values()), f"ipopt counts iterations: {means}"
    expected = 100 * (means["mpc-smc"] - means["pmpc-fttsmc"]) / means["mpc-smc"]
    ours = rows[("iteration_reduction_pct", "mpc-smc")]["ours"]
    assert math.isclose(ours, expected, rel_tol=1e-9), (ours, expected)


def test_case2_has_no_paper_numbers_and_its_jobs_stay_out_of_the_standalone_list(client):
    cmp = finished(client, {"preset": "case2", "controllers": ["pmpc-fttsmc"], "overrides": {"duration": 0.2}})
    assert cmp["paper"] is None, "the paper reports no numbers for case2"
    ids = {j["id"] for j in cmp["jobs"]}
    everything = {j["id"] for j in client.get("/api/jobs?limit=500").json()["data"]}
    standalone = client.get("/api/jobs?limit=500&standalone=true").json()
    assert ids <= everything and not ids & {j["id"] for j in standalone["data"]}, standalone
    assert all(j["comparison_id"] is None and j["sweep_id"] is None for j in standalone["data"])
    assert standalone["count"] == len(standalone["data"])
