"""schemathesis against the running service's own OpenAPI document (bounded, so CI stays fast).

The operations are driven through hypothesis directly rather than through
schemathesis' pytest plugin, which does not load under the pytest this project
pins.
"""

from __future__ import annotations

import re

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from tests.integration.test_service import SHORT, service, wait_final

pytestmark = pytest.mark.service

EXAMPLES = 12  # per operation
RFC3339 = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)$")


def timestamps(node):
    """Every value under a key ending in ``_at``, anywhere in a JSON document."""
    if isinstance(node, dict):
        for key, value in node.items():
            if key.endswith("_at") and value is not None:
                yield key, value
            yield from timestamps(value)
    elif isinstance(node, list):
        for item in node:
            yield from timestamps(item)


@schemathesis.check
def rfc3339_date_times(ctx, response, case) -> None:
    """schemathesis checks a response's schema but not its formats: every timestamp is RFC 3339 with an offset."""
    if "json" not in response.headers.get("content-type", [""])[0]:
        return
    for key, value in timestamps(response.json()):
        assert isinstance(value, str) and RFC3339.match(value), f"{key} = {value!r} is no RFC 3339 date-time"


def test_no_server_error_and_responses_match_the_schema(tmp_path, database_url):
    with service(tmp_path, workers=1, database_url=database_url) as url:
        # Listings then hold a run and a scenario, so their timestamps are checked too.
        wait_final(httpx.Client(base_url=url, timeout=10), httpx.post(f"{url}/v1/runs", json=SHORT).json()["id"])
        body = httpx.get(f"{url}/v1/builtins/hu2020-platoon-tpf").json()
        assert httpx.post(f"{url}/v1/scenarios", json=body).status_code == 201
        schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
        operations = [op.ok() for op in schema.get_all_operations()]
        assert len(operations) >= 12
        for operation in operations:

            @given(case=operation.as_strategy())
            @settings(
                max_examples=EXAMPLES,
                deadline=None,
                suppress_health_check=list(HealthCheck),
                database=None,
                derandomize=True,
            )
            def check(case) -> None:
                case.call_and_validate(checks=[not_a_server_error, response_schema_conformance, rfc3339_date_times])

            check()
