"""A headless Chromium driven over the DevTools protocol, for tests of pages taskqp serves.

Chromium comes from the system's packages (Debian: ``apt-get install chromium``);
the protocol is spoken over a websocket with tornado, which the viewer's
``meshcat`` already depends on. :func:`find_chromium` says where the browser
is, or why there is none, so a test can skip with that reason.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

#: Names the browser goes by on Debian, Ubuntu and elsewhere.
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> tuple[str | None, str]:
    """``(path, "")`` of a Chromium executable, or ``(None, reason)``."""
    env = os.environ.get("TASKQP_CHROMIUM")
    if env:
        return (env, "") if Path(env).is_file() else (None, f"TASKQP_CHROMIUM={env} is no file")
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path, ""
    return None, (
        "no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) + "); on Debian: "
        "apt-get install chromium"
    )


class HeadlessChromium:
    """One headless Chromium showing one page; ``evaluate`` JS in it, take ``screenshot``\\ s.

    Args:
        executable: Path of the browser.
        url: Page to open.
        size: Window size (pixels).
        timeout: Seconds to wait for the browser's DevTools endpoint.
    """

    def __init__(
        self, executable: str, url: str, size: tuple[int, int] = (1000, 700), timeout: float = 30
    ) -> None:
        self._profile = tempfile.TemporaryDirectory(prefix="taskqp-chromium-")
        args = [
            executable,
            "--headless",
            "--no-sandbox",  # tests run as root in CI containers
            "--no-first-run",
            "--disable-dev-shm-usage",
            # WebGL without a GPU: SwiftShader, Chromium's software renderer
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--window-size={size[0]},{size[1]}",
            "--remote-debugging-port=0",
            f"--user-data-dir={self._profile.name}",
            url,
        ]
        # Its own process group: Chromium's helpers (renderer, GPU, crash handler) keep
        # writing into the profile after the main process exits unless they stop too.
        self._proc = subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        self._loop = asyncio.new_event_loop()
        self._next_id = 0
        self._ws: Any = None
        try:
            port = self._devtools_port(timeout)
            page = self._page_socket(port, timeout)
            self._ws = self._loop.run_until_complete(self._connect(page))
        except BaseException:
            self.close()
            raise

    def _devtools_port(self, timeout: float) -> int:
        marker = Path(self._profile.name) / "DevToolsActivePort"
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise RuntimeError(f"chromium exited with status {self._proc.returncode}")
            if marker.is_file():
                lines = marker.read_text().split()
                if lines:
                    return int(lines[0])
            time.sleep(0.1)
        raise TimeoutError("chromium did not open its DevTools port")

    def _page_socket(self, port: int, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                targets = json.loads(r.read())
            pages = [t for t in targets if t.get("type") == "page"]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
            time.sleep(0.1)
        raise TimeoutError("chromium opened no page")

    async def _connect(self, url: str) -> Any:
        from tornado.websocket import websocket_connect

        return await websocket_connect(url, max_message_size=256 * 1024 * 1024)

    async def _call(self, method: str, params: dict[str, Any]) -> dict[str, Any]:
        self._next_id += 1
        msg_id = self._next_id
        await self._ws.write_message(json.dumps({"id": msg_id, "method": method, "params": params}))
        while True:
            raw = await self._ws.read_message()
            if raw is None:
                raise RuntimeError("chromium closed the DevTools connection")
            reply = json.loads(raw)
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one DevTools command and return its result."""
        return self._loop.run_until_complete(asyncio.wait_for(self._call(method, params), 60))

    def evaluate(self, expression: str) -> Any:
        """The JSON value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"JS error: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 60.0, poll: float = 0.25) -> Any:
        """Evaluate ``expression`` until it is truthy; return its value."""
        deadline = time.monotonic() + timeout
        value = None
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(poll)
        raise TimeoutError(f"{expression!r} still {value!r} after {timeout} s")

    def screenshot(self, path: str | Path | None = None) -> bytes:
        """A PNG of the page (written to ``path`` too, if given)."""
        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        if path is not None:
            Path(path).write_bytes(png)
        return png

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        if self._ws is not None:
            self._ws.close()
        self._stop_group(signal.SIGTERM)
        try:
            self._proc.wait(10)
        except subprocess.TimeoutExpired:
            self._stop_group(signal.SIGKILL)
            self._proc.wait()
        self._stop_group(signal.SIGKILL)  # helpers that outlived the main process
        self._loop.close()
        # A helper may still be flushing its last file: retry, then leave what remains
        # (a temporary folder) rather than fail a test that has already passed.
        for _ in range(20):
            shutil.rmtree(self._profile.name, ignore_errors=True)
            if not os.path.exists(self._profile.name):
                break
            time.sleep(0.1)
        with contextlib.suppress(OSError):
            self._profile.cleanup()

    def _stop_group(self, sig: int) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):  # the group is gone
            os.killpg(self._proc.pid, sig)

    def __enter__(self) -> HeadlessChromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
