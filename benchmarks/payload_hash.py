"""The recorded payloads of distributed runs, hashed: one line per system, the same across refactorings.

Runs `hybridlab run` for each system under one fixed run id (every lab role its own zenoh process,
recorded to MCAP) and prints the recording's lockstep digest (`hybridlab.recorder.replay.
lockstep_digest`, as `hybridlab replay` does): the SHA-256 of every Command, Achieved, MeasuredForce
and NodeState payload by key and step, byte for byte, with the wall clock left out. Two code versions
that print the same lines recorded the same runs.

    python benchmarks/payload_hash.py --systems HS1,HS2,HS3 --duration 2
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import lockstep_digest


def main(systems: list[str], duration: float, omega: float) -> int:
    for system in systems:
        with tempfile.TemporaryDirectory() as out:
            cmd = [str(Path(sys.executable).parent / "hybridlab"), "run", "--system", system]
            cmd += ["--omega", str(omega), "--duration", str(duration), "--run-id", f"hash-{system}"]
            done = subprocess.run([*cmd, "--out", out], capture_output=True, text=True, timeout=900)
            if done.returncode != 0:
                print(f"{system}: run failed ({done.returncode}): {done.stderr.strip().splitlines()[-1:]}")
                return 1
            (mcap,) = Path(out).glob("*/run.mcap")
            digest, n = lockstep_digest(read_run(mcap))
            print(f"{system} omega={omega} duration={duration}: {n} lockstep messages, SHA-256 {digest}")
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--systems", default="HS1,HS2,HS3")
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--omega", type=float, default=1.75)
    a = p.parse_args()
    raise SystemExit(main(a.systems.split(","), a.duration, a.omega))
