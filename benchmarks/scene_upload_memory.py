"""Peak memory of the real server while an admin uploads one large binary PLY scene.

    python benchmarks/scene_upload_memory.py [--points 10000000] [--base REV]

Writes a binary little-endian PLY of ``--points`` points (x, y, z float32 and red, green,
blue uchar: 15 bytes a point, 150 MB for 10 M; written in chunks, never held whole) in a
throw-away folder, starts ``python -m server.cli serve`` (SQLite, no worker: the
segmentation job waits in the queue) from this tree on a fresh data folder, logs in as the
first admin and uploads the file (``POST /api/v1/admin/scenes``, streamed from disk),
while a probe asks ``/api/v1/utils/health`` every 0.2 s. Reported: the server process's
resident memory after start-up and its peak (``VmHWM`` of ``/proc/PID/status``, the
kernel's high-water mark), the upload's status and seconds, the points the scene kept
(and ``downsampled_from``), the probe's slowest answer. ``--base REV`` runs the same
against a copy of revision REV (``git archive``) first, for the figure before.

The LAST line is one JSON object (``peak_rss_mb``, ``baseline_rss_mb``, ``upload_s``,
``health_max_ms``, ``n_points``...; with ``--base`` the same under ``base``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx2 as httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PASSWORD = "benchmark-admin-password"
CHUNK = 1_000_000


def write_ply(path: Path, points: int, seed: int = 0) -> None:
    """A scan-like cloud: a counter plane and a box on it, with colours, in chunks."""
    rng = np.random.default_rng(seed)
    dtype = np.dtype(
        [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")]
    )
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {points}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    with path.open("wb") as out:
        out.write(header.encode())
        for start in range(0, points, CHUNK):
            n = min(CHUNK, points - start)
            records = np.zeros(n, dtype=dtype)
            on_box = rng.random(n) < 0.3
            records["x"] = np.where(on_box, rng.uniform(-0.1, 0.1, n), rng.uniform(-0.6, 0.6, n))
            records["y"] = np.where(on_box, rng.uniform(-0.1, 0.1, n), rng.uniform(-0.4, 0.4, n))
            records["z"] = np.where(on_box, rng.uniform(0.0, 0.3, n), rng.normal(0, 0.002, n))
            for name in ("red", "green", "blue"):
                records[name] = rng.integers(0, 256, n)
            out.write(records.tobytes())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _status_kb(pid: int, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def _probe(base: str, stop: threading.Event, worst: list[float]) -> None:
    with httpx.Client(timeout=120) as client:
        while not stop.is_set():
            started = time.perf_counter()
            with contextlib.suppress(httpx.HTTPError):
                client.get(f"{base}/api/v1/utils/health")
            worst.append((time.perf_counter() - started) * 1000)
            stop.wait(0.2)


def measure(tree: Path, ply: Path, data_dir: Path) -> dict[str, Any]:
    port = _free_port()
    env = {
        **os.environ,
        "PYTHONPATH": str(tree),
        "ROBOBARISTA_DATA_DIR": str(data_dir),
        "ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD,
    }
    server = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--port", str(port)],
        cwd=tree,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        with httpx.Client(timeout=1800) as client:
            for _ in range(600):
                try:
                    if client.get(f"{base}/api/v1/utils/health").status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.2)
            baseline = _status_kb(server.pid, "VmRSS")
            token = client.post(
                f"{base}/api/v1/admin/login", json={"username": "admin", "password": PASSWORD}
            ).json()["access_token"]
            stop, worst = threading.Event(), [0.0]
            probe = threading.Thread(target=_probe, args=(base, stop, worst))
            probe.start()
            started = time.perf_counter()
            with ply.open("rb") as handle:
                response = client.post(
                    f"{base}/api/v1/admin/scenes",
                    headers={"Authorization": f"Bearer {token}"},
                    files={"file": (ply.name, handle, "application/octet-stream")},
                    data={"object": "big-scan", "up": "z"},
                )
            seconds = time.perf_counter() - started
            stop.set()
            probe.join()
            peak = _status_kb(server.pid, "VmHWM")
        body = (
            response.json()
            if response.headers.get("content-type", "").startswith("application/json")
            else {}
        )
        scene = body.get("scene", {}) if isinstance(body, dict) else {}
        return {
            "status": response.status_code,
            "detail": None if response.status_code < 300 else str(body)[:300],
            "baseline_rss_mb": round(baseline / 1024, 1),
            "peak_rss_mb": round(peak / 1024, 1),
            "upload_s": round(seconds, 1),
            "health_max_ms": round(max(worst), 1),
            "n_points": scene.get("n_points"),
            "downsampled_from": scene.get("downsampled_from"),
        }
    finally:
        server.terminate()
        server.wait(timeout=60)


def _export(rev: str, folder: Path) -> Path:
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", rev], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000_000)
    parser.add_argument("--base", help="a revision to measure first (git archive)")
    args = parser.parse_args()
    result: dict[str, Any] = {"points_in_file": args.points}
    with tempfile.TemporaryDirectory(prefix="scene-upload-memory-") as folder:
        ply = Path(folder) / "big.ply"
        write_ply(ply, args.points)
        result["file_mb"] = round(ply.stat().st_size / 1024**2, 1)
        print(f"file: {ply.stat().st_size / 1024**2:.0f} MB, {args.points} points", file=sys.stderr)
        if args.base:
            (Path(folder) / "base").mkdir()
            tree = _export(args.base, Path(folder) / "base")
            result["base"] = measure(tree, ply, Path(folder) / "base-data")
            print(f"base {args.base}: {result['base']}", file=sys.stderr)
        result.update(measure(ROOT, ply, Path(folder) / "data"))
        print(f"this tree: {result}", file=sys.stderr)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
