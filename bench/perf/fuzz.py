"""Benchmark: the long fuzz. The suite's hypothesis fuzzers of every decoder and parser
(tests/protocols/test_fuzz_codecs.py, tests/bench/test_fuzz_parsers.py) at 10 times their
examples (LOSBENCH_FUZZ_SCALE=10, about 85,000 inputs); prints the pass count and the time, and
the examples per second against the suite's short run measured here too.

atheris (coverage-guided, libFuzzer) is not a dependency: it has a wheel for this Python, but a
fresh machine must build or fetch it; hypothesis's structured inputs reach the same code."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FILES = ["tests/protocols/test_fuzz_codecs.py", "tests/bench/test_fuzz_parsers.py"]


def _run(scale: int) -> tuple[int, float, str]:
    env = {**os.environ, "LOSBENCH_FUZZ_SCALE": str(scale)}
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-o", "addopts=--import-mode=importlib",
         "-p", "no:cacheprovider", *FILES],
        cwd=ROOT, env=env, capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-500:]
    return r.returncode, wall, last


def main() -> None:
    print("Fuzz (hypothesis) of every decoder and parser")
    rc1, short, line1 = _run(1)
    print(f"  suite scale (x1):  {short:6.1f} s  {line1}")
    rc10, long, line10 = _run(10)
    print(f"  long run (x10):    {long:6.1f} s  {line10}")
    passed = re.search(r"(\d+) passed", line10)
    print(
        f"  time ratio long/short: {long / short:.1f}x for 10x the examples; "
        f"{'every target held' if rc10 == 0 and passed else 'FAILURES: see above'}"
    )
    if rc1 or rc10:
        sys.exit(1)


if __name__ == "__main__":
    main()
