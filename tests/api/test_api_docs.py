"""The API describes itself: error answers and typed bodies in /openapi.json, and /docs served offline."""

from __future__ import annotations

import re

import pytest

from tests.support import SHORT, submit, wait_ended

pytestmark = pytest.mark.timeout(180)  # above the longest wait inside (120 s)


@pytest.fixture(scope="module")
def openapi(client) -> dict:
    answer = client.get("/openapi.json")
    assert answer.status_code == 200, answer.text
    return answer.json()


def responses(openapi: dict, method: str, path: str) -> dict:
    return openapi["paths"][path][method]["responses"]


@pytest.mark.parametrize(
    ("method", "path", "codes"),
    [
        ("get", "/api/jobs/{job_id}", {"404"}),
        ("post", "/api/jobs", {"422", "429"}),
        ("post", "/api/jobs/{job_id}/cancel", {"404", "409"}),
        ("post", "/api/jobs/{job_id}/rerun", {"404", "409", "429"}),
        ("delete", "/api/jobs/{job_id}", {"404", "409"}),
        ("post", "/api/jobs/{job_id}/updates", {"404", "409", "422"}),
        ("get", "/api/jobs/{job_id}/timeseries", {"404"}),
        ("post", "/api/comparisons", {"422", "429"}),
        ("get", "/api/sweeps/{sweep_id}", {"404"}),
        ("get", "/api/presets/{name}", {"404"}),
    ],
)
def test_error_answers_are_documented(openapi, method, path, codes):
    documented = responses(openapi, method, path)
    assert codes <= set(documented), f"{method.upper()} {path} documents {sorted(documented)}, not all of {codes}"
    for code in codes - {"422"}:
        schema = documented[code]["content"]["application/json"]["schema"]
        assert schema == {"$ref": "#/components/schemas/ErrorPublic"}, (code, schema)
    if "429" in codes:
        assert "Retry-After" in documented["429"]["headers"]


@pytest.mark.parametrize(
    ("path", "model"),
    [
        ("/api/jobs/{job_id}/timeseries", "TimeseriesPublic"),
        ("/api/jobs/{job_id}/metrics", "MetricsPublic"),
        ("/api/jobs/{job_id}/config", "RunConfig"),
    ],
)
def test_result_bodies_have_schemas(openapi, path, model):
    schema = responses(openapi, "get", path)["200"]["content"]["application/json"]["schema"]
    name = schema["$ref"].rsplit("/", 1)[-1]
    assert name.startswith(model), f"{path} answers {schema}, not the {model} model"
    assert openapi["components"]["schemas"][name]["properties"], f"{name} has no properties"


def test_typed_bodies_parse_real_answers(client):
    """What the schemas promise is what a finished job answers."""
    from app.api.schemas import MetricsPublic, TimeseriesPublic
    from app.config.loader import validate

    job = submit(client, {**SHORT, "preset": "case1"})
    wait_ended(client, job["id"])
    metrics = MetricsPublic.model_validate(client.get(f"/api/jobs/{job['id']}/metrics").json())
    assert metrics.samples == 50 and metrics.iterations is not None, metrics
    series = TimeseriesPublic.model_validate(client.get(f"/api/jobs/{job['id']}/timeseries?every=10").json())
    assert series.count == 5 and len(series.data["t"]) == 5, series.count
    config = validate(client.get(f"/api/jobs/{job['id']}/config").json())
    assert config.duration == 0.5 and config.name == "case1"
    read = client.get(f"/api/jobs/{job['id']}").json()
    assert read["prescribed_transition_s"] == pytest.approx(config.prescribed_transition_s)


def test_mpc_is_labelled_with_the_solver_it_runs(client):
    """The mpc baseline solves its NLP with ipopt whatever ``solver.name`` says."""
    answer = client.post("/api/jobs", json={**SHORT, "overrides": {"duration": 0.02}, "controller": "mpc"})
    assert answer.status_code == 202, answer.text
    assert answer.json()["solver"] == "ipopt", answer.json()
    wait_ended(client, answer.json()["id"], timeout=120)


def test_docs_load_everything_from_this_server(client):
    page = client.get("/docs")
    assert page.status_code == 200 and "swagger" in page.text.lower(), page.text[:300]
    urls = re.findall(r"""(?:src|href|url)\s*[=:]\s*['"]([^'"]+)['"]""", page.text)
    assert urls, page.text
    external = [u for u in urls if re.match(r"^(https?:)?//", u)]
    assert external == [], f"/docs refers to other hosts: {external}"
    for url in urls:
        answer = client.get(url)
        assert answer.status_code == 200 and answer.content, (url, answer.status_code)
    assert client.get("/favicon.ico").headers["content-type"].startswith("image/")


def test_every_operation_is_listed_once(openapi):
    """Swagger UI lists an operation under each of its tags: one tag each, and no operation id twice."""
    operations = [(path, method, op) for path, item in openapi["paths"].items() for method, op in item.items()]
    ids = [op["operationId"] for _, _, op in operations]
    assert len(ids) == len(set(ids)), f"duplicate operation ids: {sorted(i for i in ids if ids.count(i) > 1)}"
    tagged = {
        f"{method.upper()} {path}": op.get("tags") for path, method, op in operations if len(op.get("tags", [])) != 1
    }
    assert tagged == {}, f"operations without exactly one tag: {tagged}"


def request_examples(openapi: dict, method: str, path: str) -> list[dict]:
    schema = openapi["paths"][path][method]["requestBody"]["content"]["application/json"]["schema"]
    return openapi["components"]["schemas"][schema["$ref"].rsplit("/", 1)[-1]]["examples"]


def test_the_job_examples_run_as_swagger_sends_them(client, openapi):
    """Swagger's "Try it out" starts from the first example: a preset body; the second is a config body."""
    bodies = request_examples(openapi, "post", "/api/jobs")
    assert [("preset" in b, "config" in b) for b in bodies] == [(True, False), (False, True)], bodies
    for body in bodies:
        answer = client.post("/api/jobs", json=body)
        assert answer.status_code == 202, (body, answer.text)
        assert wait_ended(client, answer.json()["id"], timeout=120)["status"] == "succeeded", body


@pytest.mark.parametrize("path", ["/api/comparisons", "/api/sweeps"])
def test_the_group_examples_are_accepted(client, openapi, path):
    for body in request_examples(openapi, "post", path):
        answer = client.post(path, json=body)
        assert answer.status_code == 202, (body, answer.text)
        for job in answer.json().get("jobs", []) or []:
            client.post(f"/api/jobs/{job['id']}/cancel")
        if path == "/api/sweeps":
            for point in answer.json()["table"]["rows"]:
                client.post(f"/api/jobs/{point['job_id']}/cancel")


def test_the_live_edit_example_is_a_valid_edit(openapi):
    from app.api.schemas import LiveUpdateCreate
    from app.config.loader import apply_overrides
    from app.config.presets import PRESETS

    (body,) = request_examples(openapi, "post", "/api/jobs/{job_id}/updates")
    apply_overrides(PRESETS["case2"], LiveUpdateCreate.model_validate(body).overrides)
