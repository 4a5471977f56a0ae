"""schemathesis against our own OpenAPI schema, on a live server, bounded in count and time: no 5xx,
and every 4xx carries a readable JSON detail."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.probe import SHORT, ServiceProcess

pytestmark = [pytest.mark.timeout(170), pytest.mark.slow]
EXAMPLES = 25  # per operation and generation mode
BUDGET_S = 120.0  # the whole run stops generating after this


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    """One worker and a tiny queue, so the valid jobs that fuzzing submits cannot pile up work."""
    with ServiceProcess(
        tmp_path_factory.mktemp("fuzz") / "data", workers=1, extra=["--max-queue", "2", "--max-jobs-per-client", "3"]
    ) as server:
        yield server


def readable_error(response) -> str | None:
    """None if a 4xx body is JSON with a non-empty detail; otherwise what is wrong with it."""
    try:
        detail = response.json()["detail"]
    except (ValueError, KeyError, TypeError):
        return f"not JSON with a detail: {response.text[:200]!r}"
    if isinstance(detail, str):
        return None if detail.strip() else "empty detail"
    if isinstance(detail, list) and detail and all(isinstance(e, dict) and e.get("msg") for e in detail):
        return None
    return f"unreadable detail: {detail!r:.200}"


def test_schemathesis_finds_no_server_errors(fuzzed):
    schema = schemathesis.openapi.from_url(f"{fuzzed.base}/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    operations.sort(key=lambda op: (op.method.upper() != "GET", op.method.upper() == "DELETE"))  # reads first
    assert len(operations) >= 15, "the schema lists the service's operations"
    known = fuzzed.submit({**SHORT, "figures": True})["id"]
    fuzzed.wait_ended(known, 90)
    deadline = time.monotonic() + BUDGET_S
    problems: list[str] = []
    calls: dict[int, int] = {}

    for operation in operations:
        strategies = [
            operation.as_strategy(schemathesis.GenerationMode.POSITIVE),
            operation.as_strategy(schemathesis.GenerationMode.NEGATIVE),
        ]
        if "{job_id}" in operation.path:  # random ids only reach the 404; a real one reaches the route
            strategies.append(operation.as_strategy(path_parameters={"job_id": known}))
        strategy = st.one_of(*strategies)

        @settings(
            max_examples=2 * EXAMPLES,
            deadline=None,
            database=None,
            derandomize=True,
            phases=[Phase.explicit, Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        @given(case=strategy)
        def check(case) -> None:
            if time.monotonic() > deadline:
                return
            response = case.call(timeout=30)
            calls[response.status_code] = calls.get(response.status_code, 0) + 1
            where = f"{case.method} {case.formatted_path} query={case.query} body={str(case.body)[:200]}"
            if response.status_code >= 500:
                problems.append(f"{response.status_code} from {where}: {response.text[:300]}")
            elif response.status_code >= 400 and (why := readable_error(response)):
                problems.append(f"{response.status_code} from {where}: {why}")

        check()
    print(f"schemathesis: {sum(calls.values())} calls, by status {dict(sorted(calls.items()))}")
    assert not problems, "\n".join(problems[:20])
    assert sum(calls.values()) >= 100, f"too few calls made: {calls}"
    assert fuzzed.http.get("/api/health").json()["status"] == "ok"
