#!/usr/bin/env bash
# Run several tuning jobs side by side on one GPU (each job's batch is too small to fill an H100/H200,
# so two share the card well), resuming each from RUNS/<job>/ when a checkpoint is there.
#   bash tuning/gpu_jobs.sh OUT_DIR LIMIT_S JOB [JOB ...]      (JOB = name in tuning/jobs/)
# e.g. on the device: bash tuning/gpu_jobs.sh $OUT 510 robotis_default_gait thesis_stairs
# Each job: OUT_DIR/<job>/ (the run directory) and OUT_DIR/<job>.log. `--max-wall LIMIT_S` stops the
# generations in time for the held-out comparison (report.json says so); `timeout` (+40 s) is the hard
# stop; `--resume` later continues at the last completed generation. TUNE_FLAGS: extra `jaxwalk tune` flags,
# e.g. TUNE_FLAGS=--no-interim-heldout for a run split over several leases (held-out only in the last one).
set -u
out=$1; limit=$2; shift 2
export XLA_PYTHON_CLIENT_PREALLOCATE=false   # several processes on one card
pids=()
for job in "$@"; do
  mkdir -p "$out/$job"
  [ -f "runs/$job/checkpoint.npz" ] && cp -r "runs/$job/." "$out/$job/"
  ( t0=$SECONDS; timeout $((limit + 40)) python3 -m jaxwalk.cli tune "tuning/jobs/$job.toml" \
      --out "$out/$job" --resume --max-wall "$limit" --progress plain ${TUNE_FLAGS:-} > "$out/$job.log" 2>&1
    echo "$job exit $? wall $((SECONDS - t0)) s" >> "$out/$job.log" ) &
  pids+=($!)
done
wait "${pids[@]}"
for job in "$@"; do echo "=== $job"; grep -v -i warp "$out/$job.log" | tail -n 25; done
# one archive of the run directories (the device hands back only a few files per call):
#   mkdir -p runs && tar xzf OUT/runs.tgz -C runs     then `jaxwalk tune ... --resume` or `jaxwalk replay runs/<job>`
tar czf "$out/runs.tgz" -C "$out" "$@" && rm -rf "${@/#/$out/}"
