"""What the fault tests share: running the CLI, fingerprints of a folder, Ctrl-C on cue."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from lizard_mj import ownership


def cli(*argv, env=None, check=True):
    r = subprocess.run(
        [sys.executable, "-m", "lizard_mj.cli", *map(str, argv)],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=600,
    )
    if check and r.returncode != 0:
        raise AssertionError(r.stderr)
    return r


def stable(o):
    """A result JSON without what depends on when and where it ran (times, command line)."""
    if isinstance(o, dict):
        return {
            k: stable(v)
            for k, v in o.items()
            if k != "command"
            and "wall" not in k
            and not k.startswith("t_")
            and k != "cmaes_time_to_1pct_s"
        }
    if isinstance(o, list):
        return [stable(v) for v in o]
    return o


def hashes(folder: Path, names) -> dict[str, str | None]:
    """Each file's fingerprint: its bytes, or for JSON its content less times and paths."""
    out = {}
    for n in names:
        p = folder / n
        if not p.exists():
            out[n] = None
        elif p.suffix == ".json":
            out[n] = json.dumps(stable(json.loads(p.read_text())), sort_keys=True)
        else:
            out[n] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def tree_bytes(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (but the lock) by relative path: its bytes' sha256."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ownership.LOCK_NAME
    }


def start(*argv, **popen) -> subprocess.Popen:
    """Start ``lizard-mj argv`` in a child process (``popen``: Popen's keywords)."""
    return subprocess.Popen([sys.executable, "-m", "lizard_mj.cli", *map(str, argv)], **popen)


def start_until(marker: bytes, *argv) -> subprocess.Popen:
    """Start ``lizard-mj argv`` and return once its stderr has shown ``marker``."""
    proc = start(*argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = b""
    while marker not in err:  # os.read returns what is there: tqdm writes without newlines
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, err.decode()
        err += chunk
    return proc


def interrupt_when(out: Path, pattern: str, *argv, timeout: float = 120.0):
    """Start ``lizard-mj`` and send it SIGINT once its stderr matches ``pattern``."""
    import re
    import threading

    proc = start(*argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err: list[str] = []
    fd = proc.stderr.fileno()  # os.read returns what is there: tqdm writes without newlines
    chunks = iter(lambda: os.read(fd, 4096), b"")
    reader = threading.Thread(target=lambda: err.extend(c.decode(errors="replace") for c in chunks))
    reader.start()
    deadline = time.monotonic() + timeout
    while not re.search(pattern, "".join(err)) and time.monotonic() < deadline:
        assert proc.poll() is None, "".join(err)
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=600)
    reader.join()
    proc.stderr.close()
    return rc, "".join(err)
