"""Throughput of the batch kernels on Dask: states per second of fkine, M (inertia) and rne.

Run from the repository root (the dask extra installed, the extensions built in place)::

    nice .venv/bin/python benchmarks/distributed.py [--states 1e7] [--chunk 2**18]

Three ways of doing the same work, each state drawn, passed through the kernel and summed:

* in process: a loop over chunks of numpy calls (``robot.fkine`` ...), one thread;
* a local cluster of 1 process with 2 threads (the kernels release the GIL);
* a local cluster of 2 processes with 1 thread each.

On the clusters the states are drawn on the workers (``dask.array.random``), the kernels run
through :func:`kr16_models.distributed.lazy` and the results are summed on the workers (dask's
tree reduction): only sums travel, so the figure is compute, not transfer. The per-chunk
overhead is the time per task of the same graph on chunks of 16 states (scheduling, not
compute), from which the chosen chunk size keeps the overhead below a few per cent. Each figure
is the best of ``--repeats`` runs after a warm-up run on one or two chunks.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

# This file's name is that of the dask.distributed package: take its folder off the path.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [entry for entry in sys.path if Path(entry or ".").resolve() != _HERE]

import dask  # noqa: E402
import dask.array as da  # noqa: E402
import numpy as np  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

# The extensions are built in place: import the package from this checkout.
sys.path.insert(0, str(_HERE.parent))
from kr16_models import KR16  # noqa: E402
from kr16_models.distributed import lazy  # noqa: E402

MODELS = ("fkine", "inertia", "rne")
#: States per chunk of the overhead measurement, and its number of chunks.
TINY_CHUNK = 16
TINY_CHUNKS = 400


def _count(text: str) -> int:
    base, _, power = text.partition("**")
    return int(base) ** int(power) if power else int(float(text))


def _ranges(robot):
    low = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    high = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    return low, high


def lazy_work(robot, model, states, chunk, seed=0):
    """The summed result of ``model`` over ``states`` random states, as a dask array."""
    rng = da.random.default_rng(seed)
    low, high = _ranges(robot)
    shape, chunks = (states, robot.n), (chunk, robot.n)

    def uniform(low, high):
        # Scaled in the graph: dask.array.random broadcasts array bounds to the full shape.
        return low + (high - low) * rng.random(size=shape, chunks=chunks)

    q = uniform(low, high)
    if model == "rne":
        qd, qdd = uniform(-robot.qd_max, robot.qd_max), uniform(-robot.qdd_max, robot.qdd_max)
        return lazy(robot).rne(q, qd, qdd).sum(axis=0)
    return getattr(lazy(robot), model)(q).sum(axis=0)


def in_process(robot, model, states, chunk, seed=0):
    """The same work as :func:`lazy_work` in a loop of numpy calls."""
    rng = np.random.default_rng(seed)
    low, high = _ranges(robot)
    total = 0.0
    for start in range(0, states, chunk):
        size = min(chunk, states - start)
        q = rng.uniform(low, high, (size, robot.n))
        if model == "rne":
            qd = rng.uniform(-robot.qd_max, robot.qd_max, (size, robot.n))
            qdd = rng.uniform(-robot.qdd_max, robot.qdd_max, (size, robot.n))
            total = total + robot.rne(q, qd, qdd).sum(axis=0)
        else:
            total = total + getattr(robot, model)(q).sum(axis=0)
    return total


def best_time(function, repeats, warm_up):
    warm_up()  # imports, the robot unpickled on the workers, the kernels' pages touched
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=_count, default=10**7)
    parser.add_argument("--chunk", type=_count, default=2**18)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args(argv)
    robot = KR16()
    print(f"{platform.platform()}, {os.cpu_count()} CPUs, load average "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"dask {dask.__version__}; {args.states:.3g} states, chunks of {args.chunk} states "
          f"({-(-args.states // args.chunk)} chunks); best of {args.repeats}\n")
    rows = {model: {"in process": best_time(
        lambda: in_process(robot, model, args.states, args.chunk), args.repeats,
        lambda: in_process(robot, model, args.chunk, args.chunk))} for model in MODELS}
    overheads = {}
    clusters = {"2 threads": dict(n_workers=1, threads_per_worker=2, processes=False),
                "2 processes": dict(n_workers=2, threads_per_worker=1, processes=True)}
    for label, options in clusters.items():
        with LocalCluster(dashboard_address=None, **options) as cluster, Client(cluster):
            for model in MODELS:
                work = lazy_work(robot, model, args.states, args.chunk)
                warm_up = lazy_work(robot, model, 2 * args.chunk, args.chunk)
                rows[model][label] = best_time(work.compute, args.repeats, warm_up.compute)
            tiny = lazy_work(robot, "fkine", TINY_CHUNK * TINY_CHUNKS, TINY_CHUNK)
            overheads[label] = best_time(tiny.compute, args.repeats, tiny.compute) / TINY_CHUNKS
    header = ["model", "in process", *clusters]
    print(" | ".join(f"{h:>22}" for h in header))
    for model, times in rows.items():
        cells = [f"{args.states / times[h] / 1e6:8.2f} M states/s ({times[h]:5.2f} s)"
                 for h in header[1:]]
        print(" | ".join([f"{model:>22}", *cells]))
    print()
    for label, overhead in overheads.items():
        share = {model: overhead / (rows[model][label] / -(-args.states // args.chunk))
                 for model in MODELS}
        print(f"overhead per chunk, {label}: {overhead * 1e3:.2f} ms (time per task of "
              f"{TINY_CHUNKS} chunks of {TINY_CHUNK} states); at {args.chunk} states per chunk: "
              + ", ".join(f"{model} {100 * s:.1f}%" for model, s in share.items())
              + " of the time per chunk")
    return 0


if __name__ == "__main__":
    sys.exit(main())
