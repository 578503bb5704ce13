"""schemathesis against the running service's own OpenAPI document (bounded, so CI stays fast).

The operations are driven through hypothesis directly rather than through
schemathesis' pytest plugin, which does not load under the pytest this project
pins.
"""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from tests.integration.test_service import service

pytestmark = pytest.mark.service

EXAMPLES = 12  # per operation


def test_no_server_error_and_responses_match_the_schema(tmp_path):
    with service(tmp_path, workers=1) as url:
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
                case.call_and_validate(checks=[not_a_server_error, response_schema_conformance])

            check()
