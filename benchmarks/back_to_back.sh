#!/bin/bash
# Times the controller and a 5 s walk for two versions of the package, back to back.
#
#   [BACKEND=drake|mujoco] [KERNELS=numba|numpy] benchmarks/back_to_back.sh BEFORE [ROUNDS] [OUT]
#
# BEFORE is a checkout of the code to compare with (e.g. `git worktree add
# /tmp/before <commit>`); the code after is the package this Python imports.
# Both run this checkout's benchmark scripts (PYTHONPATH=BEFORE puts the code
# before first on the path). Each of ROUNDS (default 3) rounds runs, one core
# each and in this order, controller.py --case walking --duration 3 and
# rollout.py --repeats 3 on the code before and after, writing their JSON to
# OUT (default out/back_to_back) as ctrl_{before,after}_R.json and
# roll_{before,after}_R.json. Alternating rounds spread a noisy machine's load
# over both versions.
#
# The code before runs its defaults (the Drake internal model and the kernels
# its configuration has). BACKEND and KERNELS, if set, choose the controller's
# internal model and iLQG kernels of the runs after (--backend, --kernels of
# the two benchmarks); every JSON says what ran in its keys backend and kernels.
# To compare the two backends of one version, see benchmarks/backends.sh.
set -euo pipefail
before=$(realpath "${1:?usage: benchmarks/back_to_back.sh BEFORE [ROUNDS] [OUT]}")
rounds=${2:-3}
out=$(realpath -m "${3:-out/back_to_back}")
[ -d "$before/rwalk_drake" ] || { echo "error: $before has no rwalk_drake/ package" >&2; exit 2; }
after_args=()
[ -n "${BACKEND:-}" ] && after_args+=(--backend "$BACKEND")
[ -n "${KERNELS:-}" ] && after_args+=(--kernels "$KERNELS")
mkdir -p "$out"
cd "$(dirname "$0")"
for r in $(seq 1 "$rounds"); do
  echo "round $r of $rounds" >&2
  PYTHONPATH="$before" python controller.py --case walking --duration 3 > "$out/ctrl_before_$r.json"
  python controller.py --case walking --duration 3 "${after_args[@]}" > "$out/ctrl_after_$r.json"
  PYTHONPATH="$before" python rollout.py --repeats 3 > "$out/roll_before_$r.json"
  python rollout.py --repeats 3 "${after_args[@]}" > "$out/roll_after_$r.json"
done
echo "wrote $out" >&2
