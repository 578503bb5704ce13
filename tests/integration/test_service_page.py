"""The web page in headless Chromium (Debian's package; .ci/run installs it and requires this test)."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import time
from collections.abc import Iterator

import httpx
import pytest

from tests.integration.test_service import SHORT, service, wait_final

pytestmark = pytest.mark.service

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SAYS = "document.getElementById('message')?.textContent"  # the page's visible message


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
        sweep = {"name": "page-sweep", "base": "hu2020-platoon-pf", "set": {"duration": 1.0}, "seeds": 2}
        bid = c.post("/v1/batches", json=sweep).json()["id"]
        assert wait_final(c, rid)["status"] == "succeeded"
        page = f"{url}/?run={rid}"
        dom = chromium("--dump-dom", page)
        shot = chromium(f"--screenshot={tmp_path / 'page.png'}", "--window-size=1200,1600", page)
    assert "hu2020-platoon-pf (succeeded)" in dom.stdout
    assert f'<tr data-id="{bid}"><td>{bid[:8]}</td><td>page-sweep</td><td>2</td>' in dom.stdout
    assert '<img alt="overview.png" src="blob:' in dom.stdout
    assert '"max_abs_spacing_error_m"' in dom.stdout
    assert (tmp_path / "page.png").stat().st_size > 20_000
    console = [ln for ln in dom.stderr.splitlines() + shot.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console


class Page:
    """One headless Chromium tab driven over the DevTools protocol on a pipe (fds 3 and 4: no extra package)."""

    def __init__(self) -> None:
        to_chrome, self._w = os.pipe()
        self._r, from_chrome = os.pipe()
        # Above 4, so that putting them at 3 and 4 in the child cannot overwrite one with the other.
        high = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (to_chrome, from_chrome)]
        os.close(to_chrome)
        os.close(from_chrome)

        def at_3_and_4() -> None:
            os.dup2(high[0], 3)
            os.dup2(high[1], 4)

        args = ["--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe", "about:blank"]
        self.proc = subprocess.Popen(
            [CHROMIUM, *args],
            preexec_fn=at_3_and_4,
            pass_fds=(3, 4),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for fd in high:
            os.close(fd)
        self._buf, self._next, self.errors, self.session = b"", 0, [], None
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.call("Runtime.enable")

    def call(self, method: str, **params) -> dict:
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params}
        if self.session is not None:
            msg["sessionId"] = self.session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self._buf:
                chunk = os.read(self._r, 1 << 16)
                assert chunk, "chromium closed its pipe"
                self._buf += chunk
            raw, self._buf = self._buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("method") == "Runtime.exceptionThrown":
                self.errors.append(reply["params"]["exceptionDetails"])
            if reply.get("id") == self._next:
                assert "error" not in reply, reply
                return reply["result"]

    def js(self, expression: str):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        assert "exceptionDetails" not in result, result
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 30.0):
        deadline = time.monotonic() + timeout
        # False until the page has loaded far enough to evaluate it at all.
        guarded = f"(() => {{ try {{ return {expression}; }} catch (e) {{ return null; }} }})()"
        while not (value := self.js(guarded)):
            assert time.monotonic() < deadline, f"never true: {expression}; the page says {self.js(SAYS)!r}"
            time.sleep(0.1)
        return value

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait()
        os.close(self._r)
        os.close(self._w)


@pytest.fixture
def page() -> Iterator[Page]:
    if CHROMIUM is None:
        if os.environ.get("PLATOON_REQUIRE_BROWSER"):
            pytest.fail("PLATOON_REQUIRE_BROWSER is set but chromium is missing")
        pytest.skip("chromium is not installed (apt-get install chromium); .ci/run installs it")
    p = Page()
    yield p
    p.close()


def test_with_a_key_set_the_page_asks_for_it_and_keeps_it_out_of_the_url(tmp_path, page):
    key = "s3cret-page-key"
    with service(tmp_path, workers=1, api_key=key) as url:
        with httpx.Client(base_url=url, timeout=10, headers={"X-API-Key": key}) as c:
            rid = c.post("/v1/runs", json=SHORT).json()["id"]
            assert wait_final(c, rid)["status"] == "succeeded"
        page.call("Page.navigate", url=f"{url}/")
        shown = "!document.getElementById('key-form').hidden && document.getElementById('message').textContent"
        assert "needs an API key (401)" in page.wait_for(shown)
        assert page.js("document.querySelectorAll('#runs tr').length") == 0

        def enter(text: str) -> None:
            page.js(f"document.getElementById('key').value = {json.dumps(text)};")
            page.js("document.getElementById('key-form').requestSubmit();")

        enter("wrong")
        page.wait_for("document.getElementById('message').textContent.includes('refused this API key (401)')")
        enter(key)
        page.wait_for(f"!!document.querySelector('#runs tr[data-id={json.dumps(rid)}]')")
        assert page.js("document.getElementById('key-form').hidden && document.getElementById('message').hidden")
        assert page.js(f"sessionStorage.getItem('platoon.api-key') === {json.dumps(key)}")
        assert key not in page.js("location.href") and page.js("location.href") == f"{url}/"
        assert page.js("history.length") <= 2  # about:blank, then the page: no navigation carried the key
    # The server is gone: the next refresh says so instead of leaving the last list unexplained.
    assert "Cannot reach the service (network error)" in page.wait_for(
        "!document.getElementById('message').hidden && document.getElementById('message').textContent"
    )
    assert not page.errors, page.errors
