"""Past one host: one process per host on JAX's multi-controller runtime (``jax.distributed``).

Every process runs the same program (``jaxwalk tune JOB --distributed``): the same seed gives every
process the same candidates, :func:`jaxwalk.sim.shard` lays each device call's rollouts over the
global 1-D mesh ``"batch"`` (every device of every process, ``jax.devices()``), each device simulates
its slice, and :func:`jaxwalk.sim.gather` replicates the outcome to every process, so every process
tells its optimizer the same ranks and stays in step. Only process 0 writes (the run directory, the
console); see ``docs/scaling.md``.

Where the processes learn about each other, in this order:

* ``JAXWALK_COORDINATOR=host:port``, ``JAXWALK_NUM_PROCESSES=N``, ``JAXWALK_PROCESS_ID=i`` (all three,
  the same coordinator and N on every host; the coordinator is process 0's host, any free port);
* else SLURM (``srun``): JAX reads ``SLURM_*`` itself (coordinator = the first node of the step, port
  from the job id). With one task per node the process takes every device of its node; with one task
  per GPU (JAX's SLURM default) each process takes the GPU of its ``SLURM_LOCALID``;
* ``JAXWALK_INIT_TIMEOUT`` [s] (default 300): how long a process waits for the others.

``import jaxwalk.distributed`` does not import JAX (the CLI validates the settings first).
"""

from __future__ import annotations

import itertools
import os
import re
import socket
import time
from typing import Mapping, Optional

ENV_COORDINATOR, ENV_NUM_PROCESSES = "JAXWALK_COORDINATOR", "JAXWALK_NUM_PROCESSES"
ENV_PROCESS_ID = "JAXWALK_PROCESS_ID"
ENV_TIMEOUT = "JAXWALK_INIT_TIMEOUT"
DEFAULT_TIMEOUT_S = 300
# s a process waits at :func:`barrier` for the slowest one (its compilation, its share of the rollouts);
# a process that dies ends the others sooner, through JAX's 100 s heartbeat
BARRIER_TIMEOUT_S = 3600
_SLURM = ("SLURM_JOB_ID", "SLURM_STEP_NODELIST", "SLURM_NTASKS", "SLURM_PROCID", "SLURM_LOCALID")  # what JAX needs
_HOST_PORT = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]+)$")


class DistributedError(ValueError):
    """The multi-process settings are wrong or the processes cannot meet: one line, exit status 2."""


def _int(env: Mapping, name: str) -> int:
    v = env[name].strip()
    try:
        return int(v)
    except ValueError:
        raise DistributedError(f"{name}={v!r}: must be an integer") from None


def settings(env: Optional[Mapping] = None) -> dict:
    """Keyword arguments of ``jax.distributed.initialize`` from the environment (see the module
    docstring); adds ``"source"`` (``"env"`` or ``"slurm"``). Raises :class:`DistributedError` naming
    the value and its limit: a coordinator that is not ``host:port``, a port outside 1..65535, N < 1,
    a process id outside [0, N), a timeout <= 0, one of the three variables without the others."""
    env = os.environ if env is None else env
    names = (ENV_COORDINATOR, ENV_NUM_PROCESSES, ENV_PROCESS_ID)
    given = [n for n in names if env.get(n, "").strip()]
    kw: dict = {}
    if ENV_TIMEOUT in env:
        t = _int(env, ENV_TIMEOUT)
        if t <= 0:
            raise DistributedError(f"{ENV_TIMEOUT}={t}: must be > 0 seconds")
        kw["initialization_timeout"] = t
    else:
        kw["initialization_timeout"] = DEFAULT_TIMEOUT_S
    if given:
        missing = [n for n in names if n not in given]
        if missing:
            raise DistributedError(f"{', '.join(given)} set but {', '.join(missing)} not: a multi-host run needs "
                                   f"all of {', '.join(names)} on every host")
        addr = env[ENV_COORDINATOR].strip()
        m = _HOST_PORT.match(addr)
        if m is None:
            raise DistributedError(f"{ENV_COORDINATOR}={addr!r}: expected host:port (process 0's host, e.g. "
                                   "node01:6123)")
        port = int(m.group(2))
        if not 1 <= port <= 65535:
            raise DistributedError(f"{ENV_COORDINATOR}={addr!r}: port {port} outside 1..65535")
        n, i = _int(env, ENV_NUM_PROCESSES), _int(env, ENV_PROCESS_ID)
        if n < 1:
            raise DistributedError(f"{ENV_NUM_PROCESSES}={n}: must be >= 1")
        if not 0 <= i < n:
            raise DistributedError(f"{ENV_PROCESS_ID}={i}: must be in [0, {n}) ({ENV_NUM_PROCESSES}={n})")
        # no cluster auto-detection: inside a SLURM allocation JAX would fill local_device_ids from SLURM_LOCALID
        return dict(kw, coordinator_address=addr, num_processes=n, process_id=i, cluster_detection_method="deactivate",
                    source="env")
    if all(k in env for k in _SLURM):
        n, i = _int(env, "SLURM_NTASKS"), _int(env, "SLURM_PROCID")
        if not 0 <= i < n:
            raise DistributedError(f"SLURM_PROCID={i}: must be in [0, {n}) (SLURM_NTASKS={n})")
        nodes = env.get("SLURM_STEP_NUM_NODES") or env.get("SLURM_NNODES") or env.get("SLURM_JOB_NUM_NODES")
        if nodes is not None and nodes.strip().isdigit() and int(nodes) == n and "JAX_LOCAL_DEVICE_IDS" not in env:
            kw["local_device_ids"] = []  # one task per node: every device of the node (JAX would take one)
        return dict(kw, source="slurm")
    raise DistributedError(f"--distributed: no coordinator: set {ENV_COORDINATOR}=host:port, {ENV_NUM_PROCESSES}=N "
                           f"and {ENV_PROCESS_ID}=i (0 on the coordinator's host) on every host, or launch with "
                           "srun under SLURM (docs/scaling.md)")


def _check_coordinator(addr: str, process_id: int, timeout: float) -> None:
    """Fail with one line where JAX would abort the process (its client ends a failed connection
    with a C++ check failure, no Python exception): an unknown host, a coordinator port already in
    use on process 0's host, a coordinator that no other process can reach within ``timeout``."""
    host, port = addr.rsplit(":", 1)
    host, port = host.strip("[]"), int(port)
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise DistributedError(f"{ENV_COORDINATOR}={addr!r}: unknown host {host!r} ({e.strerror})") from None
    if process_id == 0:  # process 0 serves the coordinator on every address of its host at this port
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind(("", port))
            except OSError as e:
                raise DistributedError(f"{ENV_COORDINATOR}={addr!r}: port {port} cannot be served on this host "
                                       f"(process 0's): {e.strerror}; choose another port") from None
        return
    deadline, err = time.monotonic() + timeout, None
    while True:
        try:
            with socket.create_connection((host, port), timeout=min(2.0, timeout)):
                return
        except OSError as e:
            err = e.strerror or str(e)
        if time.monotonic() >= deadline:
            raise DistributedError(f"cannot reach the coordinator {addr} within {timeout:g} s ({ENV_TIMEOUT}): {err}; "
                                   "is process 0 running there?")
        time.sleep(0.25)


def initialize(env: Optional[Mapping] = None) -> tuple:
    """Join the multi-process job (:func:`settings`) before any JAX computation; returns
    ``(process_index, process_count, global device count)``.

    Raises :class:`DistributedError` when JAX has already computed in this process, or (settings
    from the ``JAXWALK_*`` variables) the coordinator's host is unknown, its port taken, or it is
    unreachable within the timeout. Past that point JAX itself ends a process whose peers do not
    come or die (a C++ check failure naming DEADLINE_EXCEEDED, after the timeout, or after its
    100 s heartbeat once running)."""
    import jax  # JAX boundary: the CLI imports this module; JAX loads when a process joins or asks
    from jax._src import xla_bridge  # the backends must not exist yet (jax.distributed's own rule)

    kw = settings(env)
    source = kw.pop("source")
    if xla_bridge.backends_are_initialized():
        raise DistributedError("jax.distributed must start before any JAX computation in the process "
                               "(call jaxwalk.distributed.initialize() first)")
    if source == "env":
        _check_coordinator(kw["coordinator_address"], kw["process_id"], kw["initialization_timeout"])
    try:
        jax.distributed.initialize(**kw)
        n_dev = jax.device_count()
    except Exception as e:  # what JAX raises in Python (the settings, a second initialize, ...)
        where = (f"coordinator {kw['coordinator_address']} as process {kw['process_id']} of {kw['num_processes']}"
                 if source == "env" else "the SLURM job step (coordinator from SLURM_STEP_NODELIST)")
        raise DistributedError(f"cannot join {where}: {' '.join(str(e).split())[:300]}") from None
    return jax.process_index(), jax.process_count(), n_dev


def is_writer() -> bool:
    """Whether this process writes files and the console: process 0 (every single-process run)."""
    import jax  # JAX boundary: the CLI imports this module; JAX loads when a process joins or asks

    return jax.process_index() == 0


_BARRIERS = itertools.count()


def barrier(tag: str) -> None:
    """Wait until every process is here (no-op with one process), before a collective.

    The coordination service's barrier, with :data:`BARRIER_TIMEOUT_S`: the collectives themselves
    wait less for a late peer (on CPU, Gloo gives up after 30 s, and one process may still be
    compiling while another is done). Every process calls the barriers in the same order."""
    import jax  # JAX boundary: the CLI imports this module; JAX loads when a process joins or asks

    if jax.process_count() == 1:
        return
    from jax._src import distributed as jd  # JAX's coordination client (set by jax.distributed.initialize)

    jd.global_state.client.wait_at_barrier(f"jaxwalk:{tag}:{next(_BARRIERS)}", BARRIER_TIMEOUT_S * 1000)
