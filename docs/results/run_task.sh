#!/usr/bin/env bash
# One task of the results run (docs/results/README.md): resumable; rerun the same command after
# an interruption and every finished step is kept (train --resume skips finished entries and
# continues unfinished ones from their last checkpoint; the other steps rewrite their files).
#
#   bash docs/results/run_task.sh TASK CHECK_FAILURE OTHER_FAILURE [LIBRARY]
#   PART=check bash docs/results/run_task.sh TASK CHECK_FAILURE OTHER_FAILURE [LIBRARY]
#
# PART=check stops after the learning check (rank gate, M3/M4 training, paired comparison); a
# later full run reuses its finished entries.
#
# CHECK_FAILURE gets the learning check (M3 and M4 on 4 paired seeds, issue 13) and M2 on 3;
# OTHER_FAILURE gets M2, M3 and M4 on 3 seeds. Then the paired comparison, the evaluation with
# the dispatcher and the policy library in the loop (detector confusion on and off, and the
# perfect detector) and the training curves. BUDGET is fixed before any run is read: 122,880
# env steps (120 rollouts of the cpu preset's 2 x 512 steps), the order of the ~120k steps
# residual PPO needed to learn a fixable weakness here (shared/facts.md). TRIALS, fixed before any evaluation: 100 per method
# and seed, the failures in turn (50 each), so each method meets 150 scenes per failure over its
# 3 seeds (the issue: at least 20 per method, seed and failure; about 100 scenes, not 20).
set -euo pipefail
TASK=$1 CHECK=$2 OTHER=$3 LIB=${4:-runs/results/library}
BUDGET=${BUDGET:-122880}
OUT=docs/results
# a check at another budget is written beside the 122,880-step one, not over it
CHECK_OUT="$OUT/${TASK}_learning_check$([ "$BUDGET" = 122880 ] || echo "_$BUDGET")"
COMMON=(--task "$TASK" --steps "$BUDGET" --checkpoint-every 8192 --log-every 4096
        --library "$LIB" --workers 2 --resume)

# the ranking gate: M4 must rank the recovery first on the shipped reference set of each failure
for F in "$CHECK" "$OTHER"; do
  recospec rank "examples/ranking/$F" --task "$TASK" --failure "$F" --require M4
done

recospec train "${COMMON[@]}" --failure "$CHECK" --variant M3 M4 --seed 0 1 2 3

recospec library compare --library "$LIB" --task "$TASK" --failure "$CHECK" \
  --variants M3 M4 --budget "$BUDGET" --window 16384 --json > "$CHECK_OUT.json"
recospec library compare --library "$LIB" --task "$TASK" --failure "$CHECK" \
  --variants M3 M4 --budget "$BUDGET" --window 16384 > "$CHECK_OUT.txt"
[ "${PART:-all}" = check ] && exit 0

recospec train "${COMMON[@]}" --failure "$CHECK" --variant M2 --seed 0 1 2
recospec train "${COMMON[@]}" --failure "$OTHER" --variant M2 M3 M4 --seed 0 1 2

# the curves first: they need only the training, and a session can end during the evaluations
recospec library curves --library "$LIB" --task "$TASK" --out "$OUT" --bin 8192

EV=(--task "$TASK" --failure "$CHECK" "$OTHER" --method M1 M2 M3 M4 --seed 0 1 2
    --trials 100 --interval 10 --library "$LIB" --workers 2 --out "$OUT")  # 50 per failure (in turn)
recospec evaluate "${EV[@]}" --confusion on --name "$TASK"
recospec evaluate "${EV[@]}" --confusion off --name "${TASK}_confusion_off"
# added 22 Dec 2026, before soda's run: the perfect detector, so that the table also says what
# the residuals do when detection does not switch them off (docs/results/README.md, toolbox)
recospec evaluate "${EV[@]}" --detector declared --name "${TASK}_declared"
