"""Headless Chromium for the report tests: load a local HTML file and return the DOM after its load event."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

# Flags: no sandbox (CI runs as root), no network chatter (this machine's network is closed; without these flags
# Chromium retries refused connections at every start), a fresh profile per call.
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync",
          "--allow-file-access-from-files"]


def chromium() -> str:
    """The Chromium executable: $CHROMIUM, else `chromium` on PATH; an error says how to install it."""
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        raise RuntimeError("headless Chromium not found: `make browser` installs Debian's chromium "
                           "(or set CHROMIUM=/path/to/chromium)")
    return exe


def dump_dom(page: str | os.PathLike, timeout: float = 60.0) -> str:
    """The page's DOM as Chromium serialises it once the page (and its images) has loaded."""
    url = Path(page).resolve().as_uri()
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        out = subprocess.run([chromium(), *_FLAGS, f"--user-data-dir={profile}", "--virtual-time-budget=10000",
                              "--dump-dom", url], capture_output=True, text=True, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"chromium failed on {url} (exit {out.returncode}): {out.stderr[-2000:]}")
    return out.stdout
