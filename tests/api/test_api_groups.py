"""Comparisons (one scenario, several controllers) and sweeps (grid, seeded Monte Carlo)."""

from __future__ import annotations

import pytest

from app.control.registry import CONTROLLERS
from tests.support import wait_until

pytestmark = pytest.mark.timeout(150)
ON_BOTH_DATABASES = True  # what is stored: on SQLite and on PostgreSQL (tests/conftest.py)
SCENARIO = {"preset": "case2", "overrides": {"duration": 0.4}}


def wait_group(client, path: str, timeout: float = 90.0) -> dict:
    return wait_until(lambda: (g := client.get(path).json())["status"] == "done" and g, timeout, path)


def test_comparison_side_by_side(client):
    controllers = [c for c in ("pmpc-fttsmc", "mpc-smc") if c in CONTROLLERS]
    answer = client.post("/api/comparisons", json={**SCENARIO, "controllers": controllers})
    assert answer.status_code == 202, answer.text
    comparison = answer.json()
    assert comparison["table"] is None and len(comparison["jobs"]) == len(controllers)

    done = wait_group(client, f"/api/comparisons/{comparison['id']}")
    assert [j["controller"] for j in done["jobs"]] == controllers
    assert {j["scenario"] for j in done["jobs"]} == {"case2"}
    assert all(j["status"] == "succeeded" for j in done["jobs"]), [j["reason"] for j in done["jobs"]]
    table = done["table"]
    assert table["columns"] == controllers
    rows = {row["metric"]: row["values"] for row in table["rows"]}
    assert set(rows["final_error_m"]) == set(controllers)
    assert all(v is not None and v >= 0 for v in rows["final_error_m"].values())


def test_comparison_rejects_unknown_controller(client):
    answer = client.post("/api/comparisons", json={**SCENARIO, "controllers": ["pmpc-fttsmc", "warp-drive"]})
    assert answer.status_code == 422
    assert answer.json()["detail"][0]["loc"] == ["body", "controllers", 1], answer.json()


def test_grid_sweep_aggregates(client):
    body = {
        **SCENARIO,
        "mode": "grid",
        "parameters": [
            {"field": "disturbance.amplitude", "values": [5.0, 20.0]},
            {"field": "disturbance.phases[2]", "values": [0.0]},
        ],
        "metrics": ["final_error_m", "rms_error_after_settling_m"],
    }
    answer = client.post("/api/sweeps", json=body)
    assert answer.status_code == 202, answer.text
    sweep = answer.json()
    assert sweep["count"] == 2 and sweep["fields"] == ["disturbance.amplitude", "disturbance.phases[2]"]

    done = wait_group(client, f"/api/sweeps/{sweep['id']}")
    rows = done["table"]["rows"]
    assert [r["values"]["disturbance.amplitude"] for r in rows] == [5.0, 20.0]
    assert all(r["status"] == "succeeded" for r in rows)
    configs = [client.get(f"/api/jobs/{r['job_id']}/config").json()["disturbance"] for r in rows]
    assert configs[0]["amplitude"] == [5.0] * 6 and configs[1]["amplitude"] == [20.0] * 6
    assert configs[0]["phases"][2] == 0.0 and configs[0]["phases"][1] != 0.0
    summary = done["table"]["summary"]["final_error_m"]
    assert summary["count"] == 2 and summary["min"] <= summary["mean"] <= summary["max"]


def test_monte_carlo_is_seeded_and_bounded(client):
    body = {
        **SCENARIO,
        "mode": "monte_carlo",
        "samples": 2,
        "seed": 7,
        "parameters": [
            {"field": "allocator.k_T2", "low": 1400, "high": 1800},
            {"field": "fttsmc.k1", "low": 0.2, "high": 0.4},
        ],
    }
    first = client.post("/api/sweeps", json=body).json()
    points = [r["values"] for r in first["table"]["rows"]]
    assert all(1400 <= p["allocator.k_T2"] <= 1800 and p["allocator.k_T2"] == int(p["allocator.k_T2"]) for p in points)
    assert all(0.2 <= p["fttsmc.k1"] <= 0.4 for p in points)
    done = wait_group(client, f"/api/sweeps/{first['id']}")
    assert done["done"] == 2 and all(r["status"] == "succeeded" for r in done["table"]["rows"])

    too_big = client.post("/api/sweeps", json={**body, "samples": 10_000})
    assert too_big.status_code == 422 and too_big.json()["detail"][0]["loc"] == ["body", "samples"]
    assert "limit" in too_big.json()["detail"][0]["msg"]


def test_a_study_varies_seeds_phases_heading_and_start(client):
    """The fields a docking study draws (an integer seed, a vector entry, an angle, a start offset)
    through a Monte Carlo sweep; an integer range with no integer in it is refused, naming it."""
    body = {
        **SCENARIO,
        "mode": "monte_carlo",
        "samples": 2,
        "seed": 1,
        "parameters": [
            {"field": "navigation.seed", "low": 0, "high": 9},
            {"field": "disturbance.phases[1]", "low": 0.0, "high": 1.0},
            {"field": "current.heading", "low": -1.0, "high": 1.0},
            {"field": "initial.eta0[2]", "low": -0.5, "high": 0.0},
        ],
    }
    answer = client.post("/api/sweeps", json=body)
    assert answer.status_code == 202, answer.text
    rows = answer.json()["table"]["rows"]
    assert all(isinstance(r["values"]["navigation.seed"], int) for r in rows), rows
    done = wait_group(client, f"/api/sweeps/{answer.json()['id']}")
    for row in done["table"]["rows"]:
        cfg = client.get(f"/api/jobs/{row['job_id']}/config").json()
        v = row["values"]
        assert cfg["navigation"]["seed"] == v["navigation.seed"] and cfg["current"]["heading"] == v["current.heading"]
        assert cfg["disturbance"]["phases"][1] == v["disturbance.phases[1]"]
        assert cfg["initial"]["eta0"][2] == v["initial.eta0[2]"] and cfg["initial"]["eta0"][0] == 0.0
    light = client.get(f"/api/sweeps/{done['id']}", params={"rows": "false"}).json()
    assert light["table"]["rows"] == [] and light["table"]["summary"] == done["table"]["summary"]

    empty = {**body, "parameters": [{"field": "navigation.seed", "low": 0.2, "high": 0.7}]}
    refused = client.post("/api/sweeps", json=empty)
    assert refused.status_code == 422, refused.text
    (error,) = refused.json()["detail"]
    assert error["loc"] == ["body", "parameters", 0] and "navigation.seed" in error["msg"], error
    assert "holds no integer" in error["msg"]
