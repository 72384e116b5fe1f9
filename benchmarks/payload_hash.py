"""The recorded payloads of distributed runs, hashed: one line per system, the same across refactorings.

Runs `hybridlab run` for each system (every lab role its own zenoh process, recorded to MCAP), decodes
every interface-signal and node-state message of the recording and hashes what the physics decides:
the topic without the run id, the step, the time and the values. Control messages (Hello, Start, Done)
carry wall-clock times and are left out. Two code versions that give the same lines record the same run.

    python benchmarks/payload_hash.py --systems HS1,HS2,HS3 --duration 2
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from hybridlab.interface import codec, keys


def payload_hash(mcap: Path) -> tuple[str, int]:
    """sha256 of the recording's signal and state messages (run id removed), and their count.

    Messages are hashed topic by topic in step order: the order in which the recorder received the
    topics interleaved is the network's, not the run's."""
    rows: list[tuple[str, int, bytes]] = []
    with mcap.open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            parts = channel.topic.split("/")
            if len(parts) < 3 or parts[2] not in ("sig", "state"):
                continue
            m = codec.decode(keys.parse(channel.topic).kind or "", message.data)
            h = hashlib.sha256()
            for f_ in dataclasses.fields(m):
                v = getattr(m, f_.name)
                if f_.name == "run_id":
                    continue
                h.update(f_.name.encode())
                h.update(np.ascontiguousarray(v).tobytes() if isinstance(v, np.ndarray) else repr(v).encode())
            rows.append(("/".join(parts[2:]), int(getattr(m, "step", 0)), h.digest()))
    total = hashlib.sha256()
    for topic, step, digest in sorted(rows):
        total.update(topic.encode() + step.to_bytes(8, "little") + digest)
    return total.hexdigest(), len(rows)


def main(systems: list[str], duration: float, omega: float) -> int:
    for system in systems:
        with tempfile.TemporaryDirectory() as out:
            cmd = [
                str(Path(sys.executable).parent / "hybridlab"),
                "run",
                "--system",
                system,
                "--omega",
                str(omega),
                "--duration",
                str(duration),
                "--out",
                out,
            ]
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
            if done.returncode != 0:
                print(f"{system}: run failed ({done.returncode}): {done.stderr.strip().splitlines()[-1:]}")
                return 1
            (mcap,) = Path(out).glob("*/run.mcap")
            digest, n = payload_hash(mcap)
            print(f"{system} omega={omega} duration={duration}: {n} messages sha256 {digest}")
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--systems", default="HS1,HS2,HS3")
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--omega", type=float, default=1.75)
    a = p.parse_args()
    raise SystemExit(main(a.systems.split(","), a.duration, a.omega))
