#!/usr/bin/env bash
# Issue 17 item 5 over several GPU leases: resume both GPU tuning jobs, carrying the run directories and
# the JAX compilation cache from one lease to the next (a fresh lease is bare; a cold cache costs ~140 s).
#   bash experiments/gpu_resume.sh OUT LIMIT_S [final]
# Reads runs/<job>/ (else the last archived runs.tgz) and .gpucache/jax.tgz when present; writes
# OUT/runs.tgz and OUT/jax.tgz. Here, after the call: mkdir -p runs .gpucache; tar xzf FILES/runs.tgz -C runs;
# cp FILES/jax.tgz .gpucache/   and carry ["runs", ".whl", ".gpucache"] in the next call.
# final: the held-out comparison runs when the jobs reach their planned generations (--no-interim-heldout
# otherwise), then experiments/heldout_hard.py ranks OPC, E.7, zero and robotis_default_gait's export.
set -u
out=$1; limit=$2; phase=${3:-}
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false JAXWALK_JAX_CACHE=/tmp/jaxwalk_jax_cache
mkdir -p runs "$JAXWALK_JAX_CACHE"
[ -d runs/robotis_default_gait ] || tar xzf experiments/results/tuning/gpu_h100_s7/runs.tgz -C runs
[ -f .gpucache/jax.tgz ] && tar xzf .gpucache/jax.tgz -C "$JAXWALK_JAX_CACHE"
nvidia-smi -L
hh=0; [ "$phase" = final ] && hh=150
TUNE_FLAGS=--no-interim-heldout bash tuning/gpu_jobs.sh "$out" "$((limit - hh))" robotis_default_gait thesis_stairs
if [ "$phase" = final ]; then
  r=/tmp/heldout_runs; mkdir -p $r && tar xzf "$out/runs.tgz" -C $r
  tuned=(); e=$r/robotis_default_gait/export
  [ -f $e/jaxwalk_params.yaml ] && tuned=(--tuned "tuned (robotis_default_gait)=$e")
  timeout 140 python3 experiments/heldout_hard.py --rollouts 64 "${tuned[@]}" --out "$out/heldout_hard.txt" \
      --json "$out/heldout_hard.json" > "$out/heldout_hard.log" 2>&1; echo "heldout_hard exit $?" >> "$out/heldout_hard.log"
fi
tar czf "$out/jax.tgz" -C "$JAXWALK_JAX_CACHE" . && du -sh "$out/jax.tgz"
