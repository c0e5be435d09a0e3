"""The batch kernels on Dask: lazy arrays, a workspace from 10^9 states, data sets in Zarr and
identification from data larger than memory.

Needs the ``dask`` extra (``pip install kr16-models[dask]``: dask.array, dask.distributed, Zarr);
the rest of the package does not import this module.

Lazy arrays
-----------
:func:`lazy` wraps a robot: ``lazy(robot).fkine(q)`` takes a ``dask.array`` of states (N, n)
chunked along N and returns a dask array (N, 4, 4) with one task per chunk, each a call of the
robot's compiled batch method on that chunk; several state arguments are rechunked to the
chunks of the first. Nothing is computed until asked (``.compute()``, ``dask.compute``, or a
client), and no cluster is started: the user's scheduler runs the graph. Each chunk's result is
the numpy call on that chunk, and a batch kernel's result for a state does not depend on its
neighbours in the batch, so the computed array equals ``robot.fkine(q.compute())`` bit for bit.

Why a wrapper rather than Robot methods that detect a dask array: while a robot keeps its
description's constants, its methods are the compiled functions themselves, set on the instance
(see :attr:`Robot.specialised`), so the per-call cost of one state stays about a microsecond;
a type check there would tax every call of the real-time path to serve the batch path, and a
lazy result where a numpy array is expected is better asked for by name.

The robot travels to the workers pickled, with its run-time state (parameters, payload,
gravity, base, tool), once per graph: the graph holds its pickle as a data node, each process
unpickles it once (:func:`_robot_from`).

Workloads and clusters
----------------------
:func:`workspace`, :func:`write_dataset` and :func:`identify` run on the client given as
``client=``, else on the scheduler at ``scheduler=`` (an address), else on the client already
active in the process, else on a local cluster they start for the call and close after it:
one process with one thread per core (the kernels release the GIL, so threads scale and nothing
is copied between processes). The command line has the same commands (``kr16-models workspace``,
``dataset``, ``identify``) with ``--scheduler ADDRESS``.

Random chunks are seeded by their index: chunk ``k`` of a workload with seed ``s`` draws from
``numpy.random.SeedSequence(s, spawn_key=(k,))`` (the ``k``-th child of ``SeedSequence(s)``),
so a chunk that Dask recomputes, after a worker is lost, gives the same numbers, and the
result does not depend on how many workers ran it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import pickle
import time
from dataclasses import dataclass, replace

import dask
import dask.array as da
import numpy as np

from . import identification as _identification
from . import validation
from . import workspace as _workspace
from .progress import SILENT, Progress

#: Most tasks one workload is split into: beyond it the graph itself (a key and a chunk size per
#: task) outgrows what a scheduler handles, and ``chunk`` should be larger.
MAX_TASKS = 10**5

# Lazy arrays ----------------------------------------------------------------------------------

#: Per-state arguments of each batch method, in the order of its parameters; a name ending in
#: ``?`` is optional (a constant or None is passed to every chunk as it is).
BATCH_METHODS = {
    "fkine": ("q",), "link_frames": ("q",), "pose_rpy": ("q",), "jacob0": ("q",),
    "jacobe": ("q",), "jacob_analytic": ("q",), "jdot_qd": ("q", "qd"), "inertia": ("q",),
    "coriolis": ("q", "qd"), "gravload": ("q",), "friction_torque": ("qd",),
    "rne": ("q", "qd", "qdd", "f_ext?"), "accel": ("q", "qd", "tau", "f_ext?"),
    "regressor": ("q", "qd", "qdd"), "energy": ("q", "qd"),
    "ikine": ("T", "q_ref?"), "ikine_all": ("T", "q_ref?"),
}


def _is_dask_array(value) -> bool:
    return isinstance(value, da.Array)


def _payload(robot) -> bytes:
    """The robot pickled, with its run-time state (a shipped robot by name, an arm of one's own
    with its description's text: see :class:`~kr16_models.robot.Robot`)."""
    return pickle.dumps(robot, protocol=pickle.HIGHEST_PROTOCOL)


@functools.lru_cache(maxsize=16)
def _robot_from(payload: bytes):
    """The robot of a pickle, unpickled once per process (the compiled module is imported and
    the description's metadata parsed once, not once per chunk)."""
    return pickle.loads(payload)


def _robot_node(robot):
    """The robot's pickle as a data node of a graph, keyed by its content."""
    payload = _payload(robot)
    return dask.delayed(payload, name=f"robot-{hashlib.sha256(payload).hexdigest()[:32]}")


def _call_block(payload, method, template, *blocks):
    """One chunk: ``robot.method(...)`` with the chunk's blocks where ``template`` has a slot
    ``("block",)`` and the constant of ``("value", v)`` elsewhere."""
    blocks = iter(blocks)
    arguments = [next(blocks) if entry[0] == "block" else entry[1] for entry in template]
    return getattr(_robot_from(payload), method)(*arguments)


def _pick(packed, index):
    """Output ``index`` of a chunk's tuple."""
    return packed[index]


class LazyRobot:
    """A robot whose batch methods take and return dask arrays (see the module docstring).

    Parameters
    ----------
    robot : Robot
        Its run-time state (parameters, gravity, base, tool) is taken at each call: changing
        the robot afterwards does not change the arrays already built.

    Notes
    -----
    Each method takes the arguments of the :class:`~kr16_models.robot.Robot` method of the same
    name. Per-state arguments are batches: a dask array (N, ...) chunked along N, or a numpy
    batch (split like the first argument). The first one sets the chunks, the others are
    rechunked to them; an optional argument (``f_ext``, ``q_ref``) may also be one value for
    every state. A method returning several arrays (``ikine``, ``ikine_all``) returns the
    same named tuple of dask arrays; computing its fields together (``dask.compute(*result)``)
    runs the kernel once per chunk.
    """

    def __init__(self, robot):
        validation.robot(robot)
        self.robot = robot

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def name(self) -> str:
        return self.robot.name

    def __repr__(self) -> str:
        return f"<LazyRobot over {self.robot!r}>"

    def ikine_path(self, Ts, q0):
        """Not chunked: raises TypeError (see the message)."""
        raise TypeError("ikine_path: each pose of a path starts from the previous pose's "
                        "solution, so a path is sequential and is not chunked; call "
                        "Robot.ikine_path on the computed poses, or lazy(robot).ikine for "
                        "independent poses")

    def _width(self, name):
        return (4, 4) if name == "T" else (6,) if name == "f_ext" else (self.robot.n,)

    def _states(self, value, name, rows=None):
        """``value`` as a dask array (N, *width) with one chunk across the trailing axes and,
        if given, the chunks ``rows`` along N."""
        width = self._width(name)
        # Real numbers only: a dask array by its dtype (never computed), other values whole.
        if not _is_dask_array(value):
            value = np.asarray(validation.array(value, name))
        elif np.dtype(value.dtype).kind not in validation.REAL_KINDS:
            raise TypeError(f"{name}: expected real numbers, got a dask array of dtype "
                            f"{value.dtype}")
        if value.ndim != 1 + len(width) or tuple(value.shape[1:]) != width:
            raise ValueError(f"{name}: expected a batch of shape (N, {', '.join(map(str, width))}) "
                             f"chunked along N, got shape {tuple(value.shape)}")
        if not _is_dask_array(value):
            chunks = ("auto" if rows is None else rows,) + tuple((w,) for w in width)
            return da.from_array(value, chunks=chunks)
        if any(math.isnan(c) for c in value.chunks[0]):
            raise ValueError(f"{name}: the chunk sizes along N are unknown; call "
                             f"{name}.compute_chunk_sizes() first")
        if rows is not None and value.shape[0] != sum(rows):
            raise ValueError(f"{name}: expected {sum(rows)} states, as many as the first "
                             f"argument, got {value.shape[0]}")
        return value.rechunk((value.chunks[0] if rows is None else rows,)
                             + tuple((w,) for w in width))

    def _probe(self, name, first):
        """One state (a batch of one) of argument ``name``, for the output shapes."""
        low, high = _workspace._ranges(self.robot)
        middle = (low + high) / 2
        if name == "T":
            return self.robot.fkine(middle[None])
        return middle[None] if name == "q" and first else np.zeros((1,) + self._width(name))

    def _map(self, method, values):
        """The lazy call of ``method`` on ``values`` (one per argument of BATCH_METHODS)."""
        specification = BATCH_METHODS[method]
        names = [name.rstrip("?") for name in specification]
        first = self._states(values[0], names[0])
        rows = first.chunks[0]
        template, blocks, probe = [], [], []
        for position, (name, value) in enumerate(zip(names, values)):
            optional = specification[position].endswith("?")
            if value is not None and not _is_dask_array(value):
                value = np.asarray(validation.array(value, name))
            per_state = position == 0 or _is_dask_array(value) or (
                value is not None and np.ndim(value) == 1 + len(self._width(name)))
            if not per_state:
                if not optional:
                    raise ValueError(f"{name}: expected a batch of shape (N, "
                                     f"{', '.join(map(str, self._width(name)))}), got "
                                     f"{np.shape(value)}")
                constant = None if value is None else np.asarray(validation.array(value, name))
                template.append(("value", constant))
                probe.append(constant)
                continue
            blocks.append(first if position == 0 else self._states(value, name, rows))
            template.append(("block",))
            probe.append(self._probe(name, position == 0))
        # A batch of one in this process gives the shapes and dtypes of the outputs (and raises
        # here what the kernel would raise in every chunk, e.g. ikine_all without a closed form).
        result = getattr(self.robot, method)(*probe)
        outputs = list(result) if isinstance(result, tuple) else [result]
        payload = _robot_node(self.robot)
        inputs = []
        letters = iter("mnopqrstuvwxyz")  # one index per trailing axis of every input
        for block in blocks:
            inputs += [block, "i" + "".join(next(letters) for _ in range(block.ndim - 1))]
        token = dask.base.tokenize(payload.key, method, template, *blocks)

        def trailing(output):
            letters = "abcdefgh"[:np.ndim(output) - 1]
            return "i" + letters, dict(zip(letters, np.shape(output)[1:]))

        if not isinstance(result, tuple):
            index, new_axes = trailing(result)
            return da.blockwise(_call_block, index, payload, None, method, None, template, None,
                                *inputs, new_axes=new_axes, concatenate=True,
                                name=f"{method}-{token}",
                                meta=np.empty((0,) * np.ndim(result), result.dtype))
        packed = da.blockwise(_call_block, "i", payload, None, method, None, template, None,
                              *inputs, concatenate=True, name=f"{method}-{token}",
                              meta=np.empty((0,), dtype=object))
        arrays = []
        for k, output in enumerate(outputs):
            output = np.asarray(output)
            index, new_axes = trailing(output)
            arrays.append(da.blockwise(_pick, index, packed, "i", k, None, new_axes=new_axes,
                                       name=f"{method}-{k}-{token}",
                                       meta=np.empty((0,) * output.ndim, output.dtype)))
        return type(result)._make(arrays) if hasattr(type(result), "_make") else tuple(arrays)


def _lazy_method(method):
    names = [name.rstrip("?") for name in BATCH_METHODS[method]]
    optional = [name.rstrip("?") for name in BATCH_METHODS[method] if name.endswith("?")]

    def call(self, *args, **kwargs):
        if len(args) > len(names):
            raise TypeError(f"{method}: takes {len(names)} arguments ({', '.join(names)}), "
                            f"got {len(args)}")
        values = dict(zip(names, args))
        for key, value in kwargs.items():
            if key not in names or key in values:
                raise TypeError(f"{method}: unexpected or repeated argument {key!r}")
            values[key] = value
        missing = [name for name in names if name not in values and name not in optional]
        if missing:
            raise TypeError(f"{method}: missing argument {missing[0]!r}")
        return self._map(method, [values.get(name) for name in names])

    call.__name__ = method
    call.__doc__ = (f"Lazy :meth:`Robot.{method}` ({', '.join(names)}): per-state arguments "
                    "are dask arrays chunked along N; returns "
                    + ("a named tuple of dask arrays." if method.startswith("ikine")
                       else "a dask array."))
    return call


for _method in BATCH_METHODS:
    setattr(LazyRobot, _method, _lazy_method(_method))
del _method


def lazy(robot) -> LazyRobot:
    """The robot's batch methods on dask arrays (see :class:`LazyRobot`).

    Examples
    --------
    >>> import dask.array as da
    >>> from kr16_models import KR16
    >>> robot = KR16()
    >>> q = da.from_array(robot.random_q(1000, rng=0), chunks=(250, 6))
    >>> T = lazy(robot).fkine(q)
    >>> T.shape, T.numblocks
    ((1000, 4, 4), (4, 1, 1))
    >>> bool((T.compute(scheduler="threads") == robot.fkine(q.compute())).all())
    True
    """
    validation.robot(robot)
    return LazyRobot(robot)


# Clusters ---------------------------------------------------------------------------------


@contextlib.contextmanager
def connected(client=None, scheduler=None):
    """The client a workload runs on (see the module docstring), closed on exit if this call
    started it.

    Parameters
    ----------
    client : distributed.Client, optional
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``), when ``client`` is not given.
    """
    from distributed import Client, LocalCluster, default_client

    if client is not None:
        validation.instance(client, "client", Client, "a distributed.Client")
        if scheduler is not None:
            raise ValueError(f"scheduler: give a client or a scheduler address, not both "
                             f"(got {scheduler!r})")
        yield client
        return
    if scheduler is not None:
        validation.text(scheduler, "scheduler")
        with Client(scheduler) as own:
            yield own
        return
    try:
        active = default_client()
    except ValueError:  # no client in this process
        active = None
    if active is not None:
        yield active
        return
    with LocalCluster(n_workers=1, threads_per_worker=os.cpu_count() or 1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as own:
        yield own


def _compute(client, collections, progress, title):
    """Compute ``collections`` (a list) on ``client`` as a step of ``progress``, with a bar
    over the graph's tasks where it draws bars."""
    with progress.step(title):
        futures = client.compute(collections)
        if progress.draws_bars:
            with progress.bar("tasks", total=0) as bar:
                _follow_tasks(futures, bar)
            # The scheduler feeds the bar until its next write finds the bar's connection
            # closed; a cluster closed before that logs the feed's cancellation as an error.
            time.sleep(0.3)
        return client.gather(futures)


def _follow_tasks(futures, bar):
    """Follow the scheduler's count of the tasks ``futures`` need, on ``bar`` (tqdm), until
    they are done: dask.distributed's console progress bar, drawn by tqdm on stderr."""
    from distributed.diagnostics.progressbar import TextProgressBar

    class Bar(TextProgressBar):
        def _draw_bar(self, remaining, all, **kwargs):
            bar.total = all
            bar.update(all - remaining - bar.n)

        def _draw_stop(self, **kwargs):
            pass

    return Bar(futures, interval="100ms")


def _chunk_sizes(samples, chunk, name="samples"):
    samples = validation.integer(samples, name, minimum=1)
    chunk = validation.integer(chunk, "chunk", minimum=1)
    tasks = -(-samples // chunk)
    if tasks > MAX_TASKS:
        raise ValueError(f"chunk: {samples} states in chunks of {chunk} make {tasks} tasks, more "
                         f"than the {MAX_TASKS} of kr16_models.distributed.MAX_TASKS; take larger "
                         "chunks")
    return (chunk,) * (samples // chunk) + ((samples % chunk,) if samples % chunk else ())


def chunk_generator(seed: int, index: int) -> np.random.Generator:
    """The random generator of chunk ``index``: child ``index`` of ``SeedSequence(seed)``."""
    seed = validation.integer(seed, "seed", minimum=0)
    index = validation.integer(index, "index", minimum=0)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


# Workspace --------------------------------------------------------------------------------


def workspace_samples(robot, frame, index: int, size: int, seed: int = 0) -> np.ndarray:
    """Chunk ``index`` of the sampled states of :func:`workspace`: (size, n).

    A2 and A3 uniform within their limits (the wrist point's side section depends on nothing
    else), A1 and A4..A6 those of ``frame.q_rest``.
    """
    validation.robot(robot)
    validation.instance(frame, "frame", _workspace.SectionFrame)
    size = validation.integer(size, "size", minimum=1)
    validation.result_size(size, 8 * robot.n, "size", "the states")
    rng = chunk_generator(seed, index)
    low, high = _workspace._ranges(robot)
    states = np.tile(frame.q_rest, (size, 1))
    states[:, 1:3] = rng.uniform(low[1:3], high[1:3], (size, 2))
    return states


def _section_block(payload, wrist_payload, frame, seed, sizes, block_id=None):
    """The cells reached by one chunk of samples: bool, (1, nx, nz)."""
    robot = _robot_from(payload)
    frame = replace(frame, wrist=_robot_from(wrist_payload))
    index = block_id[0]
    states = workspace_samples(robot, frame, index, sizes[index], seed)
    return _workspace.rasterise(robot, frame, states)[None]


@dataclass(frozen=True)
class SampledWorkspace:
    """The envelope and working volume of the wrist point from sampled states.

    Attributes
    ----------
    section : ArmSection
        The cells of the arm plane the samples reached.
    volume : WorkspaceVolume
        :func:`kr16_models.workspace.working_volume` of that section.
    top : TopSection
        :func:`kr16_models.workspace.top_section` of that section.
    samples, chunk, seed : int
    """

    section: object
    volume: object
    top: object
    samples: int
    chunk: int
    seed: int

    def report(self) -> str:
        v, top, section = self.volume, self.top, self.section
        z = section.z_edges[np.flatnonzero(section.occupied.any(axis=0))]
        return "\n".join([
            f"samples: {self.samples:.4g} in chunks of {self.chunk} (seed {self.seed})",
            f"cell: {v.cell * 1000:g} mm, {int(section.occupied.sum())} cells reached",
            f"working volume: {v.volume:.4f} m^3 (+- {v.error:.4f}; extrapolated "
            f"{v.extrapolated:.4f})",
            f"reach from axis 1: {top.rho_min:.3f} .. {top.rho_max:.3f} m",
            f"height: {z.min():.3f} .. {z.max() + v.cell:.3f} m"])


def workspace(robot, samples=10**9, cell=0.005, chunk=2**19, seed=0, q_rest=None, *,
              client=None, scheduler=None, progress=SILENT) -> SampledWorkspace:
    """Envelope and working volume of the wrist point from ``samples`` random states.

    The states (:func:`workspace_samples`) are drawn and rasterised on the workers, chunk by
    chunk; the sections of the chunks are or-ed on the workers, so only cell grids travel.

    Parameters
    ----------
    samples : int
        Number of sampled states (10^9 fills millimetre cells).
    cell : float
        Cell size (m) of the section.
    chunk : int
        States per task (about 170 bytes each while it runs).
    seed : int
    q_rest : array_like, shape (n,), optional
        A4..A6 (A1 is set to 0), as in :func:`kr16_models.workspace.arm_section`.
    client, scheduler
        See :func:`connected`.
    progress : Progress, optional
        Where to report the computation (:mod:`kr16_models.progress`); silent by default.

    Returns
    -------
    SampledWorkspace
        Its section is what :func:`kr16_models.workspace.rasterise` gives for the same samples
        in one process (the cells of :func:`kr16_models.workspace.section_frame`), so the
        volume and envelope agree with the in-memory functions exactly.
    """
    validation.robot(robot)
    seed = validation.integer(seed, "seed", minimum=0)
    validation.instance(progress, "progress", Progress)
    sizes = _chunk_sizes(samples, chunk)
    frame = _workspace.section_frame(robot, cell, q_rest)
    shape = frame.empty().shape
    robot_node, wrist_node = _robot_node(robot), _robot_node(frame.wrist)
    token = dask.base.tokenize(robot_node.key, wrist_node.key, samples, cell, chunk, seed)
    blocks = da.map_blocks(_section_block, robot_node, wrist_node, replace(frame, wrist=None),
                           seed, sizes, chunks=((1,) * len(sizes), (shape[0],), (shape[1],)),
                           meta=np.empty((0, 0, 0), dtype=bool), name=f"workspace-{token}")
    with connected(client, scheduler) as active:
        (occupied,) = _compute(active, [blocks.any(axis=0)], progress,
                               f"workspace: {samples:.3g} states in {len(sizes)} chunks")
    section = _workspace.ArmSection(frame.x_edges, frame.z_edges, occupied, frame.cell)
    return SampledWorkspace(section, _workspace.working_volume(robot, section=section),
                            _workspace.top_section(robot, section), int(samples), int(chunk),
                            int(seed))


# Data sets --------------------------------------------------------------------------------

#: The state distribution of :func:`dataset_chunk`, as the data sets record it.
DISTRIBUTION = ("q uniform within the joint limits (an endless joint in [-pi, pi]), qd uniform "
                "in [-qd_max, qd_max], qdd uniform in [-qdd_max, qdd_max], independent per "
                "joint and state; tau = rne(q, qd, qdd) + noise * N(0, 1) per joint (N m)")


def dataset_chunk(robot, index: int, size: int, seed: int = 0, noise: float = 0.0):
    """Chunk ``index`` of a data set: (q, qd, qdd, tau), (size, n) each (see DISTRIBUTION).

    The states are drawn as :func:`kr16_models.identification.observation_states` draws them,
    then the noise, from :func:`chunk_generator` ``(seed, index)``.
    """
    validation.robot(robot)
    rng = chunk_generator(seed, index)
    noise = validation.real(noise, "noise", minimum=0.0)
    size = validation.integer(size, "size", minimum=1)
    validation.result_size(size, 8 * robot.n * 4, "size", "the chunk")
    q, qd, qdd = _identification.observation_states(robot.q_min, robot.q_max,
                                                    *_identification._scales(robot), size, rng)
    tau = robot.rne(q, qd, qdd)
    if noise:
        tau = tau + noise * rng.standard_normal(tau.shape)
    return q, qd, qdd, tau


def _dataset_block(payload, seed, noise, sizes, block_id=None):
    index = block_id[0]
    return dataset_chunk(_robot_from(payload), index, sizes[index], seed, noise)


def dataset_arrays(robot, samples, chunk=2**16, seed=0, noise=0.0) -> dict:
    """A data set as lazy dask arrays ``{"q", "qd", "qdd", "tau"}``, (samples, n), chunked by
    ``chunk`` states, chunk ``k`` being :func:`dataset_chunk` ``(robot, k, ...)``."""
    validation.robot(robot)
    noise = validation.real(noise, "noise", minimum=0.0)
    seed = validation.integer(seed, "seed", minimum=0)
    sizes = _chunk_sizes(samples, chunk)
    robot_node = _robot_node(robot)
    token = dask.base.tokenize(robot_node.key, samples, chunk, seed, noise)
    packed = da.map_blocks(_dataset_block, robot_node, seed, noise, sizes,
                           chunks=(sizes,), meta=np.empty((0,), dtype=object),
                           name=f"dataset-{token}")
    return {name: packed.map_blocks(_pick, k, new_axis=[1], chunks=(sizes, (robot.n,)),
                                    meta=np.empty((0, 0)), name=f"dataset-{name}-{token}")
            for k, name in enumerate(("q", "qd", "qdd", "tau"))}


def write_dataset(robot, path, samples, chunk=2**16, seed=0, noise=0.0, *, client=None,
                  scheduler=None, progress=SILENT):
    """Generate a data set on the workers and write it to a Zarr store, chunk by chunk.

    Parameters
    ----------
    robot : Robot
        Its parameters, gravity, base and tool give tau.
    path : str or path-like
        A new Zarr store (a folder); an existing one is replaced.
    samples, chunk, seed, noise
        See :func:`dataset_arrays` and DISTRIBUTION.

    Returns
    -------
    zarr.Group
        Arrays ``q, qd, qdd, tau`` (samples, n), one Zarr chunk per dask chunk; attributes: the
        robot's name and title, its parameters, gravity, base and tool, the distribution, the
        seed, chunk and noise.

    Notes
    -----
    Zarr rather than Parquet: the data are n-dimensional arrays, and Zarr stores them as such,
    in independently compressed chunks that each worker writes without a lock (a Zarr chunk per
    dask chunk) and that :func:`open_dataset` reads back lazily with the same chunks; Parquet
    is a table format (a column per joint and quantity, in row groups), heavier to depend on.
    """
    validation.robot(robot)
    import zarr

    path = validation.path(path, "path")
    validation.instance(progress, "progress", Progress)
    arrays = dataset_arrays(robot, samples, chunk, seed, noise)
    # One Zarr chunk per dask chunk (a chunk larger than the data set is the data set).
    rows = arrays["q"].chunks[0][0]
    group = zarr.open_group(str(path), mode="w")
    group.attrs.update({
        "robot": robot.name, "title": robot.model.title, "samples": int(samples),
        "chunk": int(rows), "seed": int(seed), "noise": float(noise),
        "distribution": DISTRIBUTION, "parameters": robot.parameters.tolist(),
        "gravity": robot.gravity.tolist(), "base": robot.base.tolist(),
        "tool": robot.tool.tolist()})
    targets = [group.create_array(name, shape=array.shape, chunks=(rows, robot.n),
                                  dtype="float64") for name, array in arrays.items()]
    stored = da.store(list(arrays.values()), targets, lock=False, compute=False)
    with connected(client, scheduler) as active:
        _compute(active, [stored], progress,
                 f"data set: {samples:.3g} states in {len(arrays['q'].chunks[0])} chunks")
    return group


def open_dataset(path) -> tuple:
    """A data set written by :func:`write_dataset`: ``(arrays, attributes)``, the arrays
    ``{"q", "qd", "qdd", "tau"}`` lazy dask arrays with the store's chunks."""
    import zarr

    path = validation.path(path, "path")
    try:
        group = zarr.open_group(str(path), mode="r")
    except (FileNotFoundError, zarr.errors.GroupNotFoundError):
        raise ValueError(f"path: {path} is not a data set (no Zarr group)") from None
    missing = [name for name in ("q", "qd", "qdd", "tau") if name not in group]
    if missing:
        raise ValueError(f"path: {path} is not a data set (no array {missing[0]!r})")
    return {name: da.from_zarr(group[name]) for name in ("q", "qd", "qdd", "tau")}, \
        dict(group.attrs)


# Identification ---------------------------------------------------------------------------


def _observation_block(payload, independent, q, qd, qdd, tau):
    """Rows of [W | y] of one chunk: the base regressor and the torques, (m n, r + 1)."""
    W = _robot_from(payload).regressor(q, qd, qdd)[..., independent]
    return np.column_stack([W.reshape(-1, len(independent)), tau.reshape(-1)])


def identify(robot, q, qd, qdd, tau, base=None, *, chunk=2**13, client=None, scheduler=None,
             progress=SILENT):
    """:func:`kr16_models.identification.identify` on dask arrays, by a TSQR over chunks.

    Parameters
    ----------
    q, qd, qdd, tau : dask array or array_like, shape (N, n)
        Rechunked to ``chunk`` states (the regressor of a chunk, 8 n^2 13 bytes a state, is
        what a task holds).
    base : BaseParameters, optional
        Computed from ``robot`` as the in-memory function does if not given.

    Returns
    -------
    Fit
        As the in-memory function gives it (to rounding: 1e-10 relative in the tests).

    Notes
    -----
    The observation matrix [W | y] (W the base regressor stacked over the states) is reduced
    by dask's TSQR to its triangular factor R = [[R11, r12], [0, r22]] without ever being held
    whole: each chunk is factored where it lies and only the (r + 1)^2 factors are combined.
    Then, with S the column norms of W (those of R11) as the in-memory fit scales them,

    * beta = S^-1 (R11 S^-1)^-1 r12, the least-squares solution;
    * |y - W beta| = |r22| and |y|^2 = |r12|^2 + r22^2;
    * cov(beta) = sigma^2 (W^T W)^-1 = sigma^2 R11^-1 R11^-T, sigma^2 = r22^2 / (N n - r);
    * the condition number of W S^-1 is that of R11 S^-1 (same singular values).

    Normal equations (W^T W beta = W^T y, summed over chunks) would be as parallel but square
    the condition number.
    """
    validation.robot(robot)
    import scipy.linalg

    if base is None:
        base = _identification.base_parameters(robot)
    elif not isinstance(base, _identification.BaseParameters) or \
            len(base.names) != len(_identification.parameter_names(robot.n)):
        raise TypeError(f"base: expected the BaseParameters of a {robot.n}-joint robot, got "
                        f"{type(base).__name__}")
    validation.instance(progress, "progress", Progress)
    lazy_robot = LazyRobot(robot)
    arrays = [lazy_robot._states(value, name) for value, name in
              zip((q, qd, qdd, tau), ("q", "qd", "qdd", "tau"))]
    rows = _chunk_sizes(arrays[0].shape[0], chunk, "q")
    arrays = [lazy_robot._states(value, name, rows) for value, name in
              zip(arrays, ("q", "qd", "qdd", "tau"))]
    n, rank = robot.n, base.rank
    if arrays[0].shape[0] * n <= rank:
        raise ValueError(f"tau: need more than {rank // n + 1} samples to identify {rank} base "
                         f"parameters, got {arrays[0].shape[0]}")
    observations = da.map_blocks(_observation_block, _robot_node(robot), base.independent,
                                 *arrays, chunks=(tuple(m * n for m in rows), (rank + 1,)),
                                 meta=np.empty((0, 0)))
    _, R = da.linalg.tsqr(observations)
    with connected(client, scheduler) as active:
        (R,) = _compute(active, [R], progress,
                        f"identification: TSQR over {len(rows)} chunks")
    R11, r12, r22 = R[:rank, :rank], R[:rank, rank], abs(R[rank, rank])
    scale = np.linalg.norm(R11, axis=0)
    scaled = R11 / scale
    beta = scipy.linalg.solve_triangular(scaled, r12) / scale
    count = observations.shape[0]
    variance = r22 ** 2 / (count - rank)
    inverse = scipy.linalg.solve_triangular(scaled, np.eye(rank)) / scale[:, None]
    singular = np.linalg.svd(scaled, compute_uv=False)
    return _identification.Fit(base, beta, np.sqrt(variance * np.sum(inverse ** 2, axis=1)),
                               float(r22 / np.sqrt(count)),
                               float(r22 / np.hypot(np.linalg.norm(r12), r22)),
                               float(singular[0] / singular[-1]))


def identify_dataset(path, robot=None, *, chunk=2**13, client=None, scheduler=None,
                     progress=SILENT):
    """:func:`identify` on a data set of :func:`write_dataset` (its robot by default, with the
    gravity, base and tool it was written with)."""
    from .robot import Robot

    arrays, attributes = open_dataset(path)
    if robot is not None:
        validation.robot(robot)
    if robot is None:
        robot = Robot(attributes["robot"])
        robot.gravity, robot.base = attributes["gravity"], attributes["base"]
        robot.tool = attributes["tool"]
    return identify(robot, arrays["q"], arrays["qd"], arrays["qdd"], arrays["tau"],
                    chunk=chunk, client=client, scheduler=scheduler, progress=progress)
