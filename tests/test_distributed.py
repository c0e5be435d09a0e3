"""kr16_models.distributed on a local cluster of two worker processes: the lazy batch methods
equal the numpy calls bit for bit, the workloads equal their in-memory counterparts, and a task
whose worker dies is recomputed to the same result."""

import os
import re
import subprocess
import sys
from pathlib import Path

import cloudpickle
import dask
import dask.array as da
import numpy as np
import pytest
from distributed import Client, LocalCluster

from kr16_models import KR16
from kr16_models import distributed as kd
from kr16_models import identification, workspace

#: The out-of-core fit against the in-memory one (relative).
FIT_TOLERANCE = 1e-10

# The workers import this module's functions by value (the tests folder is not on their path).
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def robots():
    """The KR16 as shipped (its specialised kernels) and one whose payload, base and gravity
    were changed (the general kernels, the state carried to the workers)."""
    loaded = KR16().with_payload(8.0, [0.0, 0.02, 0.1])
    loaded.base = np.array([[0, -1, 0, 0.5], [1, 0, 0, 0.1], [0, 0, 1, 0.3], [0, 0, 0, 1.0]])
    loaded.gravity = [0.3, 0.0, -9.8]
    return {"nominal": KR16(), "loaded": loaded}


def _states(robot, count, seed):
    rng = np.random.default_rng(seed)
    q = robot.random_q(count, rng)
    qd = rng.uniform(-1, 1, (count, robot.n)) * robot.qd_max
    qdd = rng.uniform(-1, 1, (count, robot.n)) * robot.qdd_max
    tau = rng.uniform(-200, 200, (count, robot.n))
    return {"q": q, "qd": qd, "qdd": qdd, "tau": tau, "T": robot.fkine(q)}


@pytest.mark.parametrize("which", ["nominal", "loaded"])
@pytest.mark.parametrize("method", sorted(kd.BATCH_METHODS))
def test_batch_method_equals_numpy_call(client, robots, which, method):
    robot = robots[which]
    values = _states(robot, 700, 1)
    names = [name for name in kd.BATCH_METHODS[method] if not name.endswith("?")]
    arrays = [values[name] for name in names]
    # Uneven chunks, different for each argument: the others are rechunked to the first.
    lazy_arrays = [da.from_array(a, chunks=((250, 250, 200) if k == 0 else (100, 600),)
                                 + a.shape[1:]) for k, a in enumerate(arrays)]
    result = getattr(kd.lazy(robot), method)(*lazy_arrays)
    expected = getattr(robot, method)(*arrays)
    if isinstance(expected, tuple):
        assert type(result) is type(expected)
        computed = client.compute(list(result), sync=True)
    else:
        assert isinstance(result, da.Array) and result.chunks[0] == (250, 250, 200)
        computed, expected = [client.compute(result, sync=True)], [expected]
    for got, want in zip(computed, expected):
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got, want, equal_nan=True)


def test_optional_arguments_per_state_or_constant(client, robots):
    robot = robots["loaded"]
    values = _states(robot, 300, 2)
    f_ext = np.random.default_rng(3).normal(0, 20, (300, 6))
    Q, QD, QDD = (da.from_array(values[k], chunks=(100, 6)) for k in ("q", "qd", "qdd"))
    lazy = kd.lazy(robot)
    per_state = lazy.rne(Q, QD, QDD, f_ext=da.from_array(f_ext, chunks=(150, 6)))
    assert np.array_equal(client.compute(per_state, sync=True),
                          robot.rne(values["q"], values["qd"], values["qdd"], f_ext))
    # What the numpy call refuses is refused when the graph is built, not in every chunk.
    with pytest.raises(ValueError, match="^f_ext"):
        robot.rne(values["q"], values["qd"], values["qdd"], f_ext[0])
    with pytest.raises(ValueError, match="^f_ext"):
        lazy.rne(Q, QD, QDD, f_ext[0])
    q_ref = np.zeros(robot.n)
    solution = lazy.ikine(da.from_array(values["T"], chunks=(120, 4, 4)), q_ref=q_ref)
    assert np.array_equal(client.compute(solution.q, sync=True),
                          robot.ikine(values["T"], q_ref).q, equal_nan=True)


def test_nothing_is_computed_until_asked(monkeypatch, robots):
    robot = robots["nominal"]
    calls = []

    original = kd._call_block

    def counted(*args):
        calls.append(args[1])  # the method's name
        return original(*args)

    monkeypatch.setattr(kd, "_call_block", counted)
    T = da.from_array(_states(robot, 400, 4)["T"], chunks=(100, 4, 4))
    solution = kd.lazy(robot).ikine(T)
    assert calls == []
    dask.compute(*solution, scheduler="sync")
    assert calls == ["ikine"] * 4  # the four fields from one kernel call per chunk


def test_lazy_methods_start_no_cluster():
    """Building and computing lazy arrays leaves no client behind (a fresh interpreter: this
    module's cluster would be the default client here)."""
    code = ("import dask.array as da\n"
            "from distributed import default_client\n"
            "from kr16_models import KR16\n"
            "from kr16_models.distributed import lazy\n"
            "T = lazy(KR16()).fkine(da.zeros((10, 6), chunks=5))\n"
            "assert T.compute().shape == (10, 4, 4)\n"
            "try:\n"
            "    default_client()\n"
            "except ValueError:\n"
            "    print('no client')\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=os.environ, check=True)
    assert result.stdout.strip() == "no client"


def test_workloads_start_a_threaded_local_cluster_when_no_client_is_active():
    """Without a client, a workload runs on a local cluster of one process with a thread per
    core, closed after it (a fresh interpreter: this module's cluster would be used here)."""
    code = ("import os\n"
            "from distributed import default_client\n"
            "from kr16_models.distributed import connected\n"
            "with connected() as client:\n"
            "    workers = client.scheduler_info()['workers'].values()\n"
            "    assert [w['nthreads'] for w in workers] == [os.cpu_count()]\n"
            "    assert client.cluster.processes is False\n"
            "try:\n"
            "    default_client()\n"
            "except ValueError:\n"
            "    print('closed')\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=os.environ, check=True)
    assert result.stdout.strip() == "closed"


def test_sequential_and_malformed_input_errors(robots):
    lazy = kd.lazy(robots["nominal"])
    with pytest.raises(TypeError, match="sequential"):
        lazy.ikine_path(da.zeros((4, 4, 4)), np.zeros(6))
    with pytest.raises(ValueError, match=r"^q: expected a batch of shape \(N, 6\)"):
        lazy.fkine(da.zeros((10, 5)))
    with pytest.raises(ValueError, match=r"^q: expected a batch"):
        lazy.fkine(da.zeros(6))
    with pytest.raises(ValueError, match=r"^qd: expected 10 states"):
        lazy.coriolis(da.zeros((10, 6)), da.zeros((9, 6)))
    with pytest.raises(ValueError, match="unknown"):
        q = da.zeros((10, 6), chunks=5)
        lazy.fkine(q[q[:, 0] > 1])
    with pytest.raises(TypeError, match="missing argument 'qdd'"):
        lazy.rne(da.zeros((10, 6)), da.zeros((10, 6)))


def test_workspace_equals_the_in_memory_rasterisation(client, robots):
    robot = robots["nominal"]
    samples, chunk, cell, seed = 400_000, 90_000, 0.04, 7
    result = kd.workspace(robot, samples, cell, chunk, seed, client=client)
    frame = workspace.section_frame(robot, cell)
    occupied = frame.empty()
    for index, start in enumerate(range(0, samples, chunk)):
        size = min(chunk, samples - start)
        workspace.rasterise(robot, frame, kd.workspace_samples(robot, frame, index, size, seed),
                            occupied)
    assert np.array_equal(result.section.occupied, occupied)
    section = workspace.ArmSection(frame.x_edges, frame.z_edges, occupied, cell)
    assert result.volume == workspace.working_volume(robot, section=section)
    assert np.array_equal(result.top.occupied, workspace.top_section(robot, section).occupied)
    # The sampled cells are among those the joint grid of arm_section reaches; a few of the
    # grid's cells (a boundary clipped by a corner) may be missed by the samples.
    grid = workspace.arm_section(robot, cell).occupied
    assert occupied.sum() > 0.98 * grid.sum()


def test_dataset_chunks_are_seeded_by_their_index(client, robots, tmp_path):
    robot = robots["loaded"]
    kd.write_dataset(robot, tmp_path / "set.zarr", 2500, chunk=1000, seed=5, noise=0.2,
                     client=client)
    arrays, attributes = kd.open_dataset(tmp_path / "set.zarr")
    assert attributes["distribution"] == kd.DISTRIBUTION and attributes["seed"] == 5
    assert arrays["q"].chunks == ((1000, 1000, 500), (6,))
    stored = dask.compute(*(arrays[name] for name in ("q", "qd", "qdd", "tau")))
    for index, (start, size) in enumerate([(0, 1000), (1000, 1000), (2000, 500)]):
        for array, expected in zip(stored, kd.dataset_chunk(robot, index, size, 5, 0.2)):
            assert np.array_equal(array[start:start + size], expected)
    # Within a chunk the states are those of observation_states; the torques are rne plus noise.
    q, qd, qdd, tau = stored
    assert np.all(robot.within_limits(q))
    noise = tau - robot.rne(q, qd, qdd)
    assert 0.18 < noise.std() < 0.22
    with pytest.raises(ValueError, match="^path: .* is not a data set"):
        kd.open_dataset(tmp_path)


def test_identification_by_tsqr_equals_the_in_memory_fit(client, robots, tmp_path):
    robot = robots["nominal"]
    kd.write_dataset(robot, tmp_path / "set.zarr", 6000, chunk=1500, seed=11, noise=0.5,
                     client=client)
    fit = kd.identify_dataset(tmp_path / "set.zarr", chunk=700, client=client)
    arrays, _ = kd.open_dataset(tmp_path / "set.zarr")
    q, qd, qdd, tau = dask.compute(*(arrays[name] for name in ("q", "qd", "qdd", "tau")))
    reference = identification.identify(robot, q, qd, qdd, tau)
    assert np.array_equal(fit.base.independent, reference.base.independent)
    # beta relative to its norm: a base parameter of near zero value is noise in both fits.
    assert (np.linalg.norm(fit.beta - reference.beta)
            <= FIT_TOLERANCE * np.linalg.norm(reference.beta))
    np.testing.assert_allclose(fit.standard_deviation, reference.standard_deviation,
                               rtol=FIT_TOLERANCE, atol=0)
    for name in ("residual_rms", "relative_error", "condition_number"):
        assert getattr(fit, name) == pytest.approx(getattr(reference, name), rel=FIT_TOLERANCE)
    # The estimates are the parameters that made the data, within their uncertainty.
    true = reference.base.project(robot.parameters)
    assert np.all(np.abs(fit.beta - true) < 6 * fit.standard_deviation)
    with pytest.raises(ValueError, match="^tau: need more than"):
        kd.identify(robot, q[:5], qd[:5], qdd[:5], tau[:5], client=client)


def _kill_worker_once(block, marker, block_id=None):
    """Kill this worker's process the first time block 1 is computed (the marker file records
    that it was); pass the block through otherwise."""
    if block_id[0] == 1 and not Path(marker).exists():
        Path(marker).touch()
        os._exit(1)
    return block


def test_a_killed_worker_is_retried_to_the_same_result(client, robots, tmp_path):
    robot = robots["loaded"]
    values = _states(robot, 900, 8)
    Q, QD, QDD = (da.from_array(values[k], chunks=(300, 6)) for k in ("q", "qd", "qdd"))
    marker = tmp_path / "killed"
    tau = kd.lazy(robot).rne(Q, QD, QDD).map_blocks(_kill_worker_once, str(marker),
                                                    dtype=float)
    result = client.compute(tau, sync=True)
    assert marker.exists()
    assert np.array_equal(result, robot.rne(values["q"], values["qd"], values["qdd"]))
    # A data set chunk recomputed after its worker died gives the same numbers.
    marker.unlink()
    arrays = kd.dataset_arrays(robot, 900, chunk=300, seed=3, noise=0.1)
    torques = arrays["tau"].map_blocks(_kill_worker_once, str(marker), dtype=float)
    result = client.compute(torques, sync=True)
    assert marker.exists()
    assert np.array_equal(result[300:600], kd.dataset_chunk(robot, 1, 300, 3, 0.1)[3])


def test_command_line_on_a_running_scheduler(client, tmp_path, capsys):
    from kr16_models.generator.cli import main

    address = client.scheduler.address
    store = tmp_path / "set.zarr"
    assert main(["dataset", str(store), "--samples", "3e3", "--chunk", "2**10", "--noise",
                 "0.3", "--seed", "2", "--scheduler", address, "--quiet"]) == 0
    arrays, attributes = kd.open_dataset(store)
    assert arrays["tau"].chunks[0] == (1024, 1024, 952) and attributes["noise"] == 0.3
    assert main(["identify", str(store), "--scheduler", address, "--quiet"]) == 0
    residual = re.search(r"residual RMS: (\S+) N m", capsys.readouterr().out)
    assert 0.27 < float(residual.group(1)) < 0.33  # the noise the data set was made with
    assert main(["workspace", "--samples", "1e5", "--cell", "0.05", "--scheduler", address,
                 "--quiet"]) == 0
    assert "working volume:" in capsys.readouterr().out
    assert main(["workspace", "--samples", "0.5"]) == 2
    assert "--samples: expected a positive whole number, got '0.5'" in capsys.readouterr().err
    assert main(["identify", str(tmp_path), "--scheduler", address]) == 2
    assert "is not a data set" in capsys.readouterr().err
