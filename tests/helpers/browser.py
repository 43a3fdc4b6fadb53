"""Headless Chromium for the viewer tests: play a `treegen view --check` page and wait for
the report the page posts back (no DevTools protocol, no timing guesses)."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                  "--enable-unsafe-swiftshader", "--window-size=800,600", "--no-first-run",
                  "--no-default-browser-check", "--disable-extensions",
                  "--disable-background-networking", "--disable-component-update",
                  "--mute-audio"]


def chromium() -> str:
    """Debian's chromium (or $TREEGEN_CHROMIUM). Missing is a failure, not a skip: make test
    installs it (apt-get install -y chromium) when it runs as root."""
    found = os.environ.get("TREEGEN_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser")
    if found is None:
        pytest.fail("chromium not found: the viewer tests need Debian's chromium package "
                    "(apt-get install -y chromium, which make test does when it is "
                    "missing), or TREEGEN_CHROMIUM=/path/to/chromium")
    return found


def first_url(proc: subprocess.Popen, timeout: float, lines: list | None = None) -> str:
    """The URL `treegen view` prints first (read on a thread, so a hang cannot block). The
    lines up to it are read a byte at a time, straight from the pipe, and appended to
    ``lines``: a buffered reader would also swallow the lines printed just after it, which
    ``communicate()`` (reading the pipe's descriptor itself) then never sees."""
    found: list[str] = []
    done = threading.Event()
    lines = [] if lines is None else lines

    def read():
        fd, line = proc.stdout.fileno(), b""
        while True:
            byte = os.read(fd, 1)
            if not byte:
                break
            line += byte
            if byte == b"\n":
                lines.append(line.decode("utf-8", "replace"))
                m = re.search(r"http://127\.0\.0\.1:\d+/", lines[-1])
                line = b""
                if m:
                    found.append(m.group(0))
                    break
        done.set()

    threading.Thread(target=read, daemon=True).start()
    done.wait(timeout)
    if not found:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"treegen view printed no URL:\n{''.join(lines)}{out}\n{err}")
    return found[0]


def play(view_cmd: list, env: dict, work: Path, timeout: float, cwd=None):
    """Start ``view_cmd`` (a `treegen view FILE --no-browser --check DIR` command line),
    open its URL in headless Chromium, wait until the command ends (the page reported) or
    the browser dies; (exit status, stdout, stderr, chromium's log)."""
    browser = chromium()
    view = subprocess.Popen([str(c) for c in view_cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
    first_lines: list[str] = []
    url = first_url(view, 60, first_lines)
    chrome_log = work / "chromium.log"
    with open(chrome_log, "w") as log:
        chrome = subprocess.Popen([browser, *CHROMIUM_FLAGS,
                                   f"--user-data-dir={work / 'profile'}", url],
                                  stdout=log, stderr=subprocess.STDOUT,
                                  start_new_session=True)
    try:
        deadline = time.monotonic() + timeout + 10
        while view.poll() is None and time.monotonic() < deadline:
            if chrome.poll() is not None:           # the browser died: no report will come
                time.sleep(1)
                break
            time.sleep(0.2)
        if view.poll() is None:
            view.kill()
        out, err = view.communicate()
        out = "".join(first_lines) + out
    finally:
        try:
            os.killpg(chrome.pid, signal.SIGTERM)    # the browser we started, and its helpers
            chrome.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(chrome.pid, signal.SIGKILL)
            chrome.wait()
    return view.returncode, out, err, chrome_log.read_text()


# The tree every viewer test shows: small, with every part the viewer draws (one extra
# level of detail, the shader-wind vertex data and the impostor far level).
VIEWER_TREE = ["--seed", "4", "--lod", "1", "--set", "shader_wind=true", "--set",
               "impostor=true"]


def view_check(command: list, glb: Path, shots: Path, tmp: Path, *, env: dict, cwd=None,
               timeout: float = 120) -> dict:
    """Run ``COMMAND view GLB --no-browser --check SHOTS`` (COMMAND: how treegen is
    started) and play it in headless Chromium until the page has reported; the report,
    the command's exit status and output."""
    shutil.rmtree(shots, ignore_errors=True)
    status, out, err, chrome_log = play(
        [*command, "view", glb, "--no-browser", "--check", shots, "--timeout", timeout],
        env, tmp, timeout, cwd=cwd)
    report_file = shots / "report.json"
    assert report_file.is_file(), (
        f"no report from the page (treegen view exit {status}):\n{out}\n{err}\n"
        f"chromium:\n{chrome_log[-3000:]}")
    return {"report": json.loads(report_file.read_text()), "status": status,
            "stdout": out, "stderr": err}


def assert_page_loaded(seen: dict) -> None:
    """What every door's viewer run must show: the tree loaded, no check failed, no
    console error, WebGL, exit status 0."""
    report = seen["report"]
    assert report["loaded"] is True
    assert report["errors"] == [], report["errors"]
    assert seen["status"] == 0, seen["stdout"]
    assert [c for c in report["console"] if c["level"] == "error"] == []
    assert report["webgl"]["version"].startswith("WebGL")
