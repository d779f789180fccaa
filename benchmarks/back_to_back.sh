#!/bin/bash
# Times the controller and a 5 s walk for two versions of the package, back to back.
#
#   [BACKEND=drake|mujoco] [KERNELS=numba|numpy] [NO_SPLIT=1] \
#     benchmarks/back_to_back.sh BEFORE [ROUNDS] [OUT]
#
# BEFORE is a checkout of the code to compare with (e.g. `git worktree add
# /tmp/before <commit>`); the code after is the package this Python imports.
# Both run this checkout's benchmark scripts. The code before is put first on
# the path through OUT/before_path (PYTHONPATH): a folder rwalk_drake/ of
# links to BEFORE/rwalk_drake/* with models -> BEFORE/models, so that the code
# before also loads its own robot files (an editable install maps
# rwalk_drake.models to the models/ of the code after, whatever PYTHONPATH
# says). One warm-up walk of 0.05 s per version fills numba's compile cache
# first (output discarded). Then each of ROUNDS (default 3) rounds runs, one
# core each and in this order, controller.py --case walking --duration 3 and
# rollout.py --repeats 3 on the code before and after, writing their JSON to
# OUT (default out/back_to_back) as ctrl_{before,after}_R.json and
# roll_{before,after}_R.json. Alternating rounds spread a noisy machine's load
# over both versions.
#
# The code before runs its defaults (the Drake internal model and the kernels
# its configuration has). BACKEND and KERNELS, if set, choose the controller's
# internal model and iLQG kernels of the runs after (--backend, --kernels of
# the two benchmarks); every JSON says what ran in its keys backend and
# kernels. NO_SPLIT=1 runs the controller benchmark without its update split
# (--no-split), for code before that lacks a function the split wraps (the
# benchmark names it). To compare the two backends of one version, see
# benchmarks/backends.sh.
set -euo pipefail
before=$(realpath "${1:?usage: benchmarks/back_to_back.sh BEFORE [ROUNDS] [OUT]}")
rounds=${2:-3}
out=$(realpath -m "${3:-out/back_to_back}")
[ -d "$before/rwalk_drake" ] || { echo "error: $before has no rwalk_drake/ package" >&2; exit 2; }
after_args=()
if [ -n "${BACKEND:-}" ]; then after_args+=(--backend "$BACKEND"); fi
if [ -n "${KERNELS:-}" ]; then after_args+=(--kernels "$KERNELS"); fi
ctrl_args=(--case walking --duration 3)
if [ "${NO_SPLIT:-0}" = 1 ]; then ctrl_args+=(--no-split); fi
overlay="$out/before_path"
rm -rf "$overlay" && mkdir -p "$overlay/rwalk_drake"
ln -s "$before"/rwalk_drake/* "$overlay/rwalk_drake/"
if [ -d "$before/models" ]; then ln -sfn "$before/models" "$overlay/rwalk_drake/models"; fi
cd "$(dirname "$0")"
echo "warm-up" >&2
PYTHONPATH="$overlay" python rollout.py --duration 0.05 --repeats 1 > /dev/null
python rollout.py --duration 0.05 --repeats 1 "${after_args[@]}" > /dev/null
for r in $(seq 1 "$rounds"); do
  echo "round $r of $rounds" >&2
  PYTHONPATH="$overlay" python controller.py "${ctrl_args[@]}" > "$out/ctrl_before_$r.json"
  python controller.py "${ctrl_args[@]}" "${after_args[@]}" > "$out/ctrl_after_$r.json"
  PYTHONPATH="$overlay" python rollout.py --repeats 3 > "$out/roll_before_$r.json"
  python rollout.py --repeats 3 "${after_args[@]}" > "$out/roll_after_$r.json"
done
echo "wrote $out" >&2
