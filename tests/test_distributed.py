"""Past one host (jax.distributed, CPU): two processes on localhost, 2 forced host devices each,
run one generation of a tiny tuning job (and its held-out comparison) with the rollouts sharded
over the 4 global devices; the outcomes, the optimizer state, the best and the report equal a
single-process run of the same seed on 4 forced devices, bit for bit. Only process 0 writes."""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from jaxwalk import distributed as D

ROOT = Path(__file__).resolve().parents[1]
TICKS = 40  # ticks per rollout (no start-up: the gains on at t = 0) keep the test short on CPU

JOB = """
name = "distributed"
controller = "robotis"
preset = "robotis"
robot = "johnny5"
seed = 3

[[search]]
path = "balance.foot_roll_torque_p_gain"
lower = 0.0001
upper = 0.0015
scale = "log"

[[search]]
path = "balance.foot_roll_torque_cut_off_frequency"
lower = 2.0
upper = 40.0

[[scenarios]]
name = "stand"
rollouts = 2
noise = "thesis"

[objective]
mode = "lexicographic"

[[objective.terms]]
metric = "success_rate"
tolerance = 0.01

[[objective.terms]]
metric = "cob_rms_error"
tolerance = 0.0001

[optimizer]
kind = "cmaes"
generations = 1
population = 4
sigma0 = 0.3

[heldout]
rollouts = 1
seed = 11
baselines = ["robotis"]
"""

# one process of the run: the job's own sim evaluator (jaxwalk.sim.evaluate), its plans cut to
# TICKS ticks without the 2 s start-up; the generation is 4 candidates x 2 rollouts = 8 = 2 rollouts
# on each of 4 devices
WORKER = r"""
import json, os, sys
if os.environ.get("JAXWALK_COORDINATOR"):
    from jaxwalk import distributed
    try:
        print("joined", distributed.initialize(), file=sys.stderr, flush=True)
    except distributed.DistributedError as e:
        print(f"JOIN FAILED: {e}", flush=True)
        sys.exit(3)
import functools
import jax, numpy as np
from jaxwalk import sim
from tuning import evaluators as EV, job as J, optimizers as OPT, runner as RUN

TICKS = int(os.environ["TEST_TICKS"])
sim.SimConfig = functools.partial(sim.SimConfig, startup=0.0)
build = sim.build_rollouts
def short(*a, **k):
    scen, n, names = build(*a, **k)
    return scen, min(n, TICKS), names
sim.build_rollouts = short
replay = RUN.replay_rollouts  # no logged re-run (a second compilation) in the single process either
RUN.replay_rollouts = lambda *a, **k: replay(*a, **dict(k, defer=k.get("defer") or "test"))

job = J.load(sys.argv[1])
ev = EV.sim_evaluator(job)
outcomes = []
def evaluator(*a, **k):
    o = ev(*a, **k)
    outcomes.append({f: np.asarray(getattr(o, f)).tolist() for f in o._fields})
    return o
import time
t0 = time.time()
res = RUN.run(job, sys.argv[2], evaluator=evaluator, progress="none")
print(f"run: {time.time() - t0:.1f} s", file=sys.stderr, flush=True)
o, _, info = sim.simulate("stand", controller="robotis", noise="thesis", batch=8, seed=2, n_ticks=TICKS, startup=0.0)
rec = dict(process=jax.process_index(), processes=jax.process_count(), devices=jax.device_count(),
           outcomes=outcomes, best_unit=res.best_unit.tolist(), best_key=res.best_key.tolist(),
           state=[np.asarray(a).tolist() for a in OPT.state_to_arrays(res.state)],
           report={k: res.report[k] for k in ("verdict", "exported", "heldout", "best")},
           simulate={f: np.asarray(getattr(o, f)).tolist() for f in o._fields})
print(f"run + simulate: {time.time() - t0:.1f} s", file=sys.stderr, flush=True)
print("RESULT " + json.dumps(rec), flush=True)
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _env(n_dev: int, **extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu", TEST_TICKS=str(TICKS),
               XLA_FLAGS=f"--xla_force_host_platform_device_count={n_dev}")
    for k in (D.ENV_COORDINATOR, D.ENV_NUM_PROCESSES, D.ENV_PROCESS_ID):
        env.pop(k, None)
    env.update(extra)
    return env


def _results(procs: dict) -> dict:
    """{name: the worker's RESULT record, or the reason it could not join} once every worker ended
    (their output goes to files: a worker blocked on a full pipe would stall the others' barriers)."""
    for name, (proc, _) in procs.items():
        proc.wait(timeout=900)
    res, bad = {}, []
    for name, (proc, log) in procs.items():
        out, err = log.with_suffix(".out").read_text(), log.with_suffix(".err").read_text()
        lines = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode == 3 and "JOIN FAILED" in out:
            res[name] = out.split("JOIN FAILED: ", 1)[1].strip()
        elif proc.returncode != 0 or not lines:
            bad.append(f"{name} exited {proc.returncode}:\n" + "\n".join(
                ln for ln in err.splitlines() if not ln.lstrip().startswith("@"))[-3000:])
        else:
            res[name] = json.loads(lines[-1][len("RESULT "):])
            print(name, [ln for ln in err.splitlines() if ln.startswith(("run", "joined"))])
    assert not bad, "\n\n".join(bad)
    return res


def test_two_processes_equal_one(tmp_path):
    """The two-process distributed test (issue #20 item 4)."""
    job = tmp_path / "job.toml"
    job.write_text(JOB)
    port = _free_port()
    common = {D.ENV_COORDINATOR: f"localhost:{port}", D.ENV_NUM_PROCESSES: "2", D.ENV_TIMEOUT: "240"}

    def run(out, env):
        log = tmp_path / f"{out}.log"
        with open(log.with_suffix(".out"), "w") as o, open(log.with_suffix(".err"), "w") as e:
            return subprocess.Popen([sys.executable, "-c", WORKER, str(job), str(tmp_path / out)], env=env, cwd=ROOT,
                                    stdout=o, stderr=e), log

    t0 = time.time()
    procs = {f"process {i}": run(f"p{i}", _env(2, **common, **{D.ENV_PROCESS_ID: str(i)})) for i in (0, 1)}
    procs["single process"] = run("single", _env(4))
    res = _results(procs)
    p0, p1, single = res["process 0"], res["process 1"], res["single process"]
    for r in (p0, p1):
        if isinstance(r, str):
            pytest.skip(f"jax.distributed could not start on this platform: {r}")
    wall = time.time() - t0

    assert (p0["process"], p1["process"], p0["processes"], p0["devices"]) == (0, 1, 2, 4)
    assert (single["processes"], single["devices"]) == (1, 4)
    # one generation of 8 rollouts and the held-out comparison (3 candidates x 1 rollout, padded to 8)
    assert len(single["outcomes"]) == 2 and np.shape(single["outcomes"][0]["success"]) == (4, 2)
    # bit for bit: every device runs the same program on the same 2 rollouts in both layouts
    for r in (p0, p1):
        for key in ("outcomes", "best_unit", "best_key", "state", "report", "simulate"):
            np.testing.assert_equal(r[key], single[key], err_msg=key)
    # the rollouts are not trivial: they ran and differ between candidates
    cob = np.asarray(single["outcomes"][0]["cob_rms_error"])
    assert np.all(np.isfinite(cob)) and np.ptp(cob[:, 0]) > 0

    # only process 0 writes; what it writes is the single-process run's
    assert not (tmp_path / "p1").exists()
    names = {"job.json", "log.jsonl", "checkpoint.npz", "report.json", "export", "replay"}
    assert names <= {p.name for p in (tmp_path / "p0").iterdir()}
    assert (tmp_path / "p0" / "replay" / "replay_request.json").exists()
    rep = json.loads((tmp_path / "p0" / "report.json").read_text())
    assert "multi-process" in rep["replay"]["method"]
    drop = lambda rec: {k: v for k, v in rec.items() if k != "wall_s"}  # noqa: E731
    logs = [[drop(json.loads(ln)) for ln in (tmp_path / d / "log.jsonl").read_text().splitlines()]
            for d in ("p0", "single")]
    assert logs[0] == logs[1] and len(logs[0]) == 1
    print(f"two processes + one process, concurrently: {wall:.0f} s")


@pytest.mark.parametrize("env, match", [
    ({D.ENV_COORDINATOR: "node01", D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "0"}, r"'node01': expected host:port"),
    ({D.ENV_COORDINATOR: "node01:70000", D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "0"},
     r"port 70000 outside 1\.\.65535"),
    ({D.ENV_COORDINATOR: "node01:6123", D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "2"},
     r"JAXWALK_PROCESS_ID=2: must be in \[0, 2\)"),
    ({D.ENV_COORDINATOR: "node01:6123", D.ENV_NUM_PROCESSES: "0", D.ENV_PROCESS_ID: "0"}, r"=0: must be >= 1"),
    ({D.ENV_COORDINATOR: "node01:6123", D.ENV_NUM_PROCESSES: "two", D.ENV_PROCESS_ID: "0"},
     r"'two': must be an integer"),
    ({D.ENV_COORDINATOR: "node01:6123"}, r"JAXWALK_NUM_PROCESSES, JAXWALK_PROCESS_ID not"),
    ({D.ENV_COORDINATOR: "node01:6123", D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "0", D.ENV_TIMEOUT: "0"},
     r"JAXWALK_INIT_TIMEOUT=0: must be > 0"),
    ({}, r"no coordinator"),
])
def test_settings_refused_with_value_and_limit(env, match):
    with pytest.raises(D.DistributedError, match=match):
        D.settings(env)


def test_settings_env_and_slurm():
    kw = D.settings({D.ENV_COORDINATOR: "node01:6123", D.ENV_NUM_PROCESSES: "4", D.ENV_PROCESS_ID: "3"})
    assert (kw["coordinator_address"], kw["num_processes"], kw["process_id"]) == ("node01:6123", 4, 3)
    assert kw["source"] == "env"
    assert kw["cluster_detection_method"] == "deactivate" and kw["initialization_timeout"] == D.DEFAULT_TIMEOUT_S
    slurm = dict(SLURM_JOB_ID="77", SLURM_STEP_NODELIST="gpu[01-02]", SLURM_NTASKS="2", SLURM_PROCID="1",
                 SLURM_LOCALID="0", SLURM_STEP_NUM_NODES="2")
    kw = D.settings(slurm)  # one task per node: every GPU of the node, the rest JAX's own SLURM detection
    assert kw["source"] == "slurm" and kw["local_device_ids"] == [] and "coordinator_address" not in kw
    kw = D.settings(dict(slurm, SLURM_NTASKS="16"))  # one task per GPU: JAX's default (the GPU of SLURM_LOCALID)
    assert "local_device_ids" not in kw


def _cli(env_extra, tmp_path):
    job = tmp_path / "job.toml"
    job.write_text(JOB)
    env = _env(1, **env_extra)
    return subprocess.run([sys.executable, "-m", "jaxwalk.cli", "tune", str(job), "--out", str(tmp_path / "o"),
                           "--distributed", "--evaluator", "analytic"], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("extra, match", [
    ({D.ENV_COORDINATOR: "localhost:6123", D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "5"},
     "jaxwalk tune: JAXWALK_PROCESS_ID=5: must be in [0, 2)"),
    ({D.ENV_NUM_PROCESSES: "2", D.ENV_PROCESS_ID: "1", D.ENV_TIMEOUT: "2"},
     "jaxwalk tune: cannot reach the coordinator localhost:{port} within 2 s"),
])
def test_cli_bad_distributed_settings_one_line_exit_2(tmp_path, extra, match):
    port = _free_port()
    extra = dict(extra)
    extra.setdefault(D.ENV_COORDINATOR, f"localhost:{port}")
    r = _cli(extra, tmp_path)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(match.format(port=port)), r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def test_cli_two_processes_write_once_resume_and_refuse_another_job(tmp_path):
    """``jaxwalk tune --distributed`` (analytic evaluator: the runner's plumbing, no simulator):
    process 0 alone prints and writes the run; ``--resume`` of the finished run says so on process 0
    and does nothing on either; a process with another job file is refused on both."""
    job = tmp_path / "job.toml"
    job.write_text(JOB)
    other = tmp_path / "other.toml"
    other.write_text(JOB.replace("seed = 3", "seed = 4"))
    out = tmp_path / "run"

    def tune(jobs, *flags):
        port = _free_port()
        procs = []
        for i, jf in enumerate(jobs):
            env = _env(1, **{D.ENV_COORDINATOR: f"localhost:{port}", D.ENV_NUM_PROCESSES: "2",
                             D.ENV_PROCESS_ID: str(i), D.ENV_TIMEOUT: "120"})
            procs.append(subprocess.Popen([sys.executable, "-m", "jaxwalk.cli", "tune", str(jf), "--out", str(out),
                                           "--distributed", "--evaluator", "analytic", "--progress", "plain", *flags],
                                          env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        return [(p.wait(timeout=300), *p.communicate()) for p in procs]

    (r0, o0, e0), (r1, o1, e1) = tune([job, job])
    assert (r0, r1) == (0, 0), e0[-2000:] + e1[-2000:]
    assert "generation 1/1" in o0 and "verdict:" in o0 and "jax.distributed: process 0 of 2, 2 devices" in o0
    assert o1.strip() == "jax.distributed: process 1 of 2, 2 devices in all"  # process 1 prints nothing else
    rep = json.loads((out / "report.json").read_text())
    assert "multi-process" in rep["replay"]["method"] and (out / "replay" / "replay_request.json").exists()
    (r0, o0, e0), (r1, o1, e1) = tune([job, job], "--resume")
    assert (r0, r1) == (0, 0) and "already finished" in o0 and "already finished" not in o1
    (r0, o0, e0), (r1, o1, e1) = tune([job, other], "--resume")
    for r, e in ((r0, e0), (r1, e1)):
        assert r == 2 and "jaxwalk tune: process 1 runs another job than process 0" in e, e[-2000:]
