"""A real ``mlflow server`` on 127.0.0.1 for a test, optionally behind MLflow's basic-auth app."""

from __future__ import annotations

import contextlib
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

#: The admin the basic-auth app creates on first start (MLflow ships no default password).
ADMIN, PASSWORD = "admin", "symsweep-test-Passw0rd!"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def mlflow_server(root: Path, auth: bool = False) -> Iterator[str]:
    """Serve a sqlite-backed tracking server from ``root``; yields its URL, stops it after."""
    port = _free_port()
    mlflow = Path(sys.executable).with_name("mlflow")
    cmd = [str(mlflow) if mlflow.exists() else "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
           "--backend-store-uri", f"sqlite:///{root / 'server.db'}",
           "--artifacts-destination", str(root / "server-artifacts"), "--workers", "1"]
    env = {**os.environ, "MLFLOW_TRACKING_URI": ""}
    if auth:
        cmd += ["--app-name", "basic-auth"]
        env.update(MLFLOW_AUTH_ADMIN_USERNAME=ADMIN, MLFLOW_AUTH_ADMIN_PASSWORD=PASSWORD,
                   MLFLOW_FLASK_SERVER_SECRET_KEY=secrets.token_hex(16))  # for the auth app's CSRF tokens
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.DEVNULL, stderr=(root / "server.log").open("w"),
                            start_new_session=True, env=env)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            try:
                with urllib.request.urlopen(f"{url}/health", timeout=2) as resp:
                    if resp.status == 200:
                        break
            except urllib.error.HTTPError:
                break  # it answers (the auth app guards even /health on some versions)
            except OSError:
                if proc.poll() is not None:
                    raise RuntimeError(f"mlflow server exited: {(root / 'server.log').read_text()[-2000:]}") from None
                time.sleep(0.5)
        else:
            raise RuntimeError("mlflow server did not come up in 120 s")
        yield url
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, 15)
        proc.wait(timeout=30)
