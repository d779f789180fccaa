#!/bin/bash
# Times the controller and a 5 s walk on both internal-model backends, alternating.
#
#   [KERNELS=numba|numpy] benchmarks/backends.sh [ROUNDS] [OUT]
#
# For the package this Python imports: after one warm-up walk of 0.05 s per
# backend (it fills numba's compile cache; output discarded), each of ROUNDS
# (default 3) rounds runs, one core each and in this order, controller.py
# --case walking --duration 3 with --backend drake then --backend mujoco, and
# rollout.py --repeats 3 with --backend drake then --backend mujoco, writing
# their JSON to OUT (default out/backends) as ctrl_{drake,mujoco}_R.json and
# roll_{drake,mujoco}_R.json.
# Alternating backends within each round spreads a noisy machine's load over
# both. KERNELS, if set, is passed as --kernels to every run. Each JSON holds
# its own plant step (plant_step_ms) and the ratios to it
# (controller_update_in_plant_steps, controller_update_p95_in_plant_steps,
# rollout_in_plant_steps), the figures to compare; the controller's also the
# update split (update_split).
set -euo pipefail
rounds=${1:-3}
out=$(realpath -m "${2:-out/backends}")
args=()
if [ -n "${KERNELS:-}" ]; then args+=(--kernels "$KERNELS"); fi
mkdir -p "$out"
cd "$(dirname "$0")"
echo "warm-up" >&2
for backend in drake mujoco; do
  python rollout.py --duration 0.05 --repeats 1 --backend "$backend" "${args[@]}" > /dev/null
done
for r in $(seq 1 "$rounds"); do
  echo "round $r of $rounds" >&2
  for backend in drake mujoco; do
    python controller.py --case walking --duration 3 --backend "$backend" "${args[@]}" \
      > "$out/ctrl_${backend}_$r.json"
  done
  for backend in drake mujoco; do
    python rollout.py --repeats 3 --backend "$backend" "${args[@]}" > "$out/roll_${backend}_$r.json"
  done
done
echo "wrote $out" >&2
