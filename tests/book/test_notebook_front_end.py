"""Running the chapters locally: `make lab` starts JupyterLab on notebooks/, and it serves every chapter.

(That each notebook executes top to bottom with its own folder as the working directory is what
scripts/book/execute.py checks in scripts/test.sh: it starts each kernel in the notebook's folder, as Jupyter
does; tests/book/test_execute.py tests that.)
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO_ROOT / "notebooks"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def get_json(url: str):
    with urllib.request.urlopen(url, timeout=5) as response:
        return json.load(response)


def test_make_lab_opens_jupyterlab_on_the_notebooks():
    makefile = (REPO_ROOT / "Makefile").read_text()
    assert "jupyter lab --notebook-dir=notebooks" in makefile


def test_jupyterlab_server_starts_and_lists_every_chapter(tmp_path):
    port, token = free_port(), "spinup-lite-test"
    server = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
         f"--ServerApp.token={token}", f"--ServerApp.root_dir={NOTEBOOKS}", "--allow-root"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={"JUPYTER_CONFIG_DIR": str(tmp_path / "config"), "JUPYTER_RUNTIME_DIR": str(tmp_path / "run"),
             "HOME": str(tmp_path), "PATH": str(Path(sys.executable).parent)})
    base = f"http://127.0.0.1:{port}"
    try:
        deadline, status = time.monotonic() + 90, None
        while time.monotonic() < deadline and status is None:
            assert server.poll() is None, "jupyter lab exited at start-up"
            try:
                status = get_json(f"{base}/api/status?token={token}")
            except OSError:
                time.sleep(0.5)
        assert status is not None, "jupyter lab did not answer within 90 s"
        with urllib.request.urlopen(f"{base}/lab?token={token}", timeout=10) as response:
            assert response.status == 200 and b"JupyterLab" in response.read()
        for language in ("en", "zh"):
            listed = {item["name"] for item in get_json(f"{base}/api/contents/{language}?token={token}")["content"]}
            expected = {path.name for path in (NOTEBOOKS / language).glob("*.ipynb")}
            assert expected and expected <= listed, f"notebooks/{language} not served: {sorted(expected - listed)}"
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
