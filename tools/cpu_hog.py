#!/usr/bin/env python3
"""Load the machine: N busy processes (one per core to fill) until killed.

Used to check that the test suite holds on a loaded machine::

    python tools/cpu_hog.py 2 &          # both cores of a 2-core machine busy
    HOG=$!
    tools/run_tests.sh -q -p no:cacheprovider
    kill $HOG                            # SIGTERM (or Ctrl-C) stops every worker

The workers spin in pure Python (no sleep, no I/O), at the default scheduling priority,
so they compete with the tests as another build or test run would.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys


def _spin() -> None:
    """Busy loop of one worker, until the process is terminated."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0x7FFFFFFF


def main(argv: list[str] | None = None) -> int:
    """Start the workers and wait; SIGTERM or SIGINT stops them all. Exit code 0, 2 for bad usage."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("workers", nargs="?", type=int, default=os.cpu_count() or 1,
                        help="number of busy processes (default: one per core)")
    options = parser.parse_args(argv)
    if options.workers < 1:
        print("cpu_hog: error: workers must be at least 1", file=sys.stderr)
        return 2
    workers = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(options.workers)]
    for worker in workers:
        worker.start()

    def _stop(signum: int, _frame: object) -> None:
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.join(5.0)
        sys.exit(0)

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    print(f"cpu_hog: {options.workers} busy processes (pid {os.getpid()}); kill {os.getpid()} to stop", flush=True)
    for worker in workers:
        worker.join()
    return 0


if __name__ == "__main__":
    sys.exit(main())
