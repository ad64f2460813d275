#!/usr/bin/env bash
# Issue 17 item 5 on one GPU lease: the re-runs on the default model (servo dynamixel_mid, rubber sole).
#   bash experiments/gpu_rerun.sh OUT LIMIT_S first|last
# Both GPU tuning jobs resume from runs/<job>/ (tuning/gpu_jobs.sh, --no-interim-heldout: the held-out
# comparison only in the call that completes the 40 generations). Beside them on the same card and the
# host's CPU cores:
#   first: experiments/baseline.py (256 rollouts per controller), mjx_vs_c.py (open loop and robotis),
#          robot_standin.py (both default presets, MuJoCo C on the host CPU), heldout_hard.py (OPC, E.7,
#          zero and the quickstart export);
#   last:  after the jobs, experiments/heldout_hard.py ranks OPC, E.7, zero and robotis_default_gait's export.
# Outputs: OUT/runs.tgz (the run directories) and OUT/results.tgz (every *.txt, *.json, *.log; the
# device hands back at most 8 files a call).
# INTERIM=1: the first call also does the held-out comparison when its budget stops the jobs (when a
# second lease is uncertain).
set -u
out=$1; limit=$2; phase=$3
tf=--no-interim-heldout; [ "${INTERIM:-0}" = 1 ] && tf=
export XLA_PYTHON_CLIENT_PREALLOCATE=false JAXWALK_JAX_CACHE=${JAXWALK_JAX_CACHE:-/tmp/jaxwalk_jax_cache}
side=()
if [ "$phase" = first ]; then
  ( timeout $((limit + 20)) python3 experiments/baseline.py --batch 256 --json "$out/baseline_gpu.json" > "$out/baseline_gpu.txt" 2>&1 ) &
  side+=($!)
  ( for c in open_loop robotis; do timeout $((limit / 2)) python3 experiments/mjx_vs_c.py --controller $c --json "$out/mjx_vs_c_$c.json"; done \
      > "$out/mjx_vs_c.txt" 2>&1 ) &
  side+=($!)
  ( JAX_PLATFORMS=cpu timeout $((limit + 20)) python3 experiments/robot_standin.py --defaults both > "$out/robot_standin.txt" 2>&1 ) &
  side+=($!)
  ( timeout $((limit + 20)) python3 experiments/heldout_hard.py --rollouts 64 \
      --tuned "quickstart export (z-force)=experiments/results/tuning/quickstart_cpu_zforce/export" \
      --out "$out/heldout_hard.txt" --json "$out/heldout_hard.json" > "$out/heldout_hard.log" 2>&1 ) &
  side+=($!)
  TUNE_FLAGS=$tf bash tuning/gpu_jobs.sh "$out" "$limit" robotis_default_gait thesis_stairs
else
  TUNE_FLAGS=--no-interim-heldout bash tuning/gpu_jobs.sh "$out" "$((limit - 150))" robotis_default_gait thesis_stairs
  r=/tmp/heldout_runs; mkdir -p $r && tar xzf "$out/runs.tgz" -C $r
  tuned=(); e=$r/robotis_default_gait/export   # thesis_stairs tunes the thesis controller: not in this robotis mix
  [ -f $e/jaxwalk_params.yaml ] && tuned=(--tuned "tuned (robotis_default_gait)=$e")
  timeout 140 python3 experiments/heldout_hard.py --rollouts 64 "${tuned[@]}" --out "$out/heldout_hard.txt" --json "$out/heldout_hard.json" \
      > "$out/heldout_hard.log" 2>&1; echo "heldout_hard exit $?" >> "$out/heldout_hard.log"
fi
[ ${#side[@]} -gt 0 ] && { wait "${side[@]}"; grep -v -i warp "$out"/*.txt | tail -n 60; }
du -sh "$JAXWALK_JAX_CACHE" 2>/dev/null
( cd "$out" && tar czf results.tgz $(ls *.txt *.json *.log 2>/dev/null) && rm -f *.txt *.json *.log )
