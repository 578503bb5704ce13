"""The web page in headless Chromium (Debian's package; .ci/run installs it and requires this test)."""

from __future__ import annotations

import os
import shutil
import subprocess

import httpx
import pytest

from tests.integration.test_service import service, wait_final

pytestmark = pytest.mark.service

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def chromium(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=10000",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("PLATOON_REQUIRE_BROWSER"),
    reason="chromium is not installed (apt-get install chromium); .ci/run installs it",
)
def test_page_lists_runs_and_shows_a_finished_runs_plots(tmp_path):
    assert CHROMIUM is not None, "PLATOON_REQUIRE_BROWSER is set but chromium is missing"
    with service(tmp_path, workers=1) as url, httpx.Client(base_url=url, timeout=10) as c:
        rid = c.post("/v1/runs", json={"builtin": "hu2020-platoon-pf", "set": {"duration": 12.0}}).json()["id"]
        assert wait_final(c, rid)["status"] == "succeeded"
        page = f"{url}/?run={rid}"
        dom = chromium("--dump-dom", page)
        shot = chromium(f"--screenshot={tmp_path / 'page.png'}", "--window-size=1200,1600", page)
    assert "hu2020-platoon-pf (succeeded)" in dom.stdout
    assert '<img alt="overview.png" src="blob:' in dom.stdout
    assert '"max_abs_spacing_error_m"' in dom.stdout
    assert (tmp_path / "page.png").stat().st_size > 20_000
    console = [ln for ln in dom.stderr.splitlines() + shot.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console
