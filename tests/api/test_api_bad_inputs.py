"""Bad input: 422 naming the field and the reason (an unknown preset too), 404 for unknown things, 413 for
huge bodies."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.timeout(60)
UNKNOWN = "0123456789abcdef0123456789abcdef"


def detail(response) -> list[dict]:
    return response.json()["detail"]


def post_raw(client, path: str, text: str):
    return client.post(path, content=text.encode(), headers={"content-type": "application/json"})


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_numbers_in_raw_json(client, literal):
    answer = post_raw(client, "/api/jobs", f'{{"preset": "case2", "overrides": {{"pmpc.P1": {literal}}}}}')
    assert answer.status_code == 422, answer.text
    (error,) = detail(answer)
    assert error["loc"][-1] == "pmpc.P1" and "finite" in error["msg"], error


def test_non_finite_number_in_a_full_config(client):
    answer = post_raw(client, "/api/jobs", '{"config": {"duration": NaN}}')
    assert answer.status_code == 422
    assert detail(answer)[0]["loc"] == ["body", "config", "duration"]


def test_nc_above_np(client):
    answer = client.post("/api/jobs", json={"preset": "case2", "overrides": {"pmpc.Np": 5, "pmpc.Nc": 10}})
    assert answer.status_code == 422
    (error,) = detail(answer)
    assert error["loc"][-1] == "pmpc" and "Nc (10) must not exceed Np (5)" in error["msg"], error


@pytest.mark.parametrize(
    ("overrides", "field", "words"),
    [
        ({"pmpc.Np": 201}, "pmpc.Np", "less than or equal to 200"),
        ({"T": 0}, "T", "greater than or equal"),
        ({"duration": 601}, "duration", "less than or equal to 600"),
        ({"pmpc.Np": "many"}, "pmpc.Np", "integer"),
        ({"pmpc.Nq": 3}, "pmpc.Nq", "unknown field"),
        ({"disturbance.amplitude": [1, 2]}, "disturbance.amplitude", "at least 6"),
        ({"controller": "warp-drive"}, "controller", "Input should be"),
    ],
)
def test_bounds_and_types(client, overrides, field, words):
    answer = client.post("/api/jobs", json={"preset": "case2", "overrides": overrides})
    assert answer.status_code == 422, answer.text
    error = detail(answer)[0]
    assert error["loc"][-1] == field and words in error["msg"], error


def test_request_shape_errors(client):
    unknown = client.post("/api/jobs", json={"preset": "case2", "colour": "red"})
    assert unknown.status_code == 422 and detail(unknown)[0]["loc"] == ["body", "colour"]
    wrong_type = client.post("/api/jobs", json={"preset": "case2", "overrides": [1, 2]})
    assert wrong_type.status_code == 422 and detail(wrong_type)[0]["loc"] == ["body", "overrides"]
    both = client.post("/api/jobs", json={"preset": "case2", "config": {}})
    assert both.status_code == 422 and "exactly one" in detail(both)[0]["msg"]
    not_json = post_raw(client, "/api/jobs", "{preset: case2")
    assert not_json.status_code == 422
    bad_sweep = client.post(
        "/api/sweeps",
        json={"preset": "case2", "mode": "grid", "parameters": [{"field": "trajectory.kind", "values": [1]}]},
    )
    assert bad_sweep.status_code == 422 and "not a numeric field" in detail(bad_sweep)[0]["msg"]
    bad_point = client.post(
        "/api/sweeps",
        json={"preset": "case2", "mode": "grid", "parameters": [{"field": "pmpc.Np", "values": [10, 500]}]},
    )
    assert bad_point.status_code == 422 and detail(bad_point)[0]["loc"] == ["body", "points", 1, "pmpc.Np"]


@pytest.mark.parametrize("path", ["/api/jobs", "/api/comparisons"])
def test_unknown_preset_is_a_bad_field(client, path):
    answer = client.post(
        path, json={"preset": "case9", "controllers": ["pmpc-fttsmc"]} if "comp" in path else {"preset": "case9"}
    )
    assert answer.status_code == 422, answer.text
    (error,) = detail(answer)
    assert error["loc"] == ["body", "preset"] and "unknown preset 'case9'" in error["msg"], error


def test_shorthands_are_reported_where_given(client):
    job = client.post("/api/jobs", json={"preset": "case2", "controller": "pid"})
    assert job.status_code == 422 and [e["loc"] for e in detail(job)] == [["body", "controller"]], job.text
    solver = client.post("/api/jobs", json={"preset": "case2", "solver": "cplex"})
    assert solver.status_code == 422 and [e["loc"] for e in detail(solver)] == [["body", "solver"]], solver.text
    cmp = client.post("/api/comparisons", json={"preset": "case2", "controllers": ["mpc-smc", "pid"]})
    assert cmp.status_code == 422 and [e["loc"] for e in detail(cmp)] == [["body", "controllers", 1]], cmp.text


def test_a_scalar_for_a_vector_field_gives_one_error(client):
    answer = client.post("/api/jobs", json={"preset": "case2", "overrides": {"fttsmc.k1": -1}})
    assert answer.status_code == 422, answer.text
    errors = detail(answer)
    assert len(errors) == 1 and errors[0]["loc"] == ["body", "overrides", "fttsmc.k1"], errors
    entries = client.post("/api/jobs", json={"preset": "case2", "overrides": {"fttsmc.k1": [1, -1, 1, 1, -1, 1]}})
    assert [e["loc"][-1] for e in detail(entries)] == ["fttsmc.k1[1]", "fttsmc.k1[4]"], entries.text


def test_unknown_things_are_404(client):
    assert client.get("/api/presets/case9").status_code == 404
    for path in (
        f"/api/jobs/{UNKNOWN}",
        f"/api/jobs/{UNKNOWN}/metrics",
        f"/api/jobs/{UNKNOWN}/timeseries",
        "/api/jobs/not-an-id",
        f"/api/comparisons/{UNKNOWN}",
        f"/api/sweeps/{UNKNOWN}",
    ):
        assert client.get(path).status_code == 404, path
    assert client.post(f"/api/jobs/{UNKNOWN}/cancel").status_code == 404
    assert client.delete(f"/api/jobs/{UNKNOWN}").status_code == 404


def test_figure_names_cannot_escape_the_job_folder(client, tmp_path):
    job = client.post("/api/jobs", json={"preset": "case2", "overrides": {"duration": 0.1}, "figures": False}).json()
    secret = client.app.state.store.root / "secret.png"
    secret.write_bytes(b"\x89PNG secret")
    base = f"/api/jobs/{job['id']}/figures"
    for name in (
        "..%2F..%2Fsecret",
        "../../secret",
        "%2e%2e%2f%2e%2e%2fsecret",
        "..",
        "..%5C..%5Csecret",
        "path_3d%00",
    ):
        answer = client.get(f"{base}/{name}.png")
        assert answer.status_code == 404 and not answer.content.startswith(b"\x89PNG"), (name, answer.status_code)
    assert client.get(f"{base}/nothing.png").status_code == 404


def test_huge_bodies_are_refused(client):
    limit = client.app.state.settings.max_body_bytes
    padding = "x" * (limit + 1)
    declared = post_raw(client, "/api/jobs", f'{{"preset": "case2", "config": null, "solver": "{padding}"}}')
    assert declared.status_code == 413 and "too large" in declared.json()["detail"]

    def chunks():
        yield b'{"preset": "case2", "solver": "'
        for _ in range(limit // 65536 + 2):
            yield b"x" * 65536
        yield b'"}'

    streamed = client.post("/api/jobs", content=chunks(), headers={"content-type": "application/json"})
    assert streamed.status_code == 413
