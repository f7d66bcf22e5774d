#!/usr/bin/env bash
# The off-policy learner where PPO did not learn (issue 16): SAC on sorting_vegetables'
# wrong_broccoli_receptacle, on which no PPO entry finished a recovery in any training rollout
# on any of 10 seeds at 122,880 env steps (ranking.md) and no PPO entry recovered a trial with
# the perfect detector (README.md, sorting). Resumable like run_task.sh: rerun the same command
# after an interruption.
#
#   bash docs/results/run_sac.sh [SAC_LIBRARY]
#
# Fixed on 24 Dec 2026 before any SAC entry was trained: SAC's `cpu` preset (docs/training.md:
# (128, 128) MLPs, one env, buffer 100k, batch 256, learning starts 1000, lr 3e-4, gamma 0.99,
# VecNormalize on observations), the same 122,880 env steps per entry as PPO, M3 and M4 on
# seeds 0-2 (the paired learning check), then M2 on seeds 0-2. The evaluation puts every trial
# in wrong_broccoli_receptacle (env seed 10000 + i for trial i, the same scenes for every
# method, seed and learner), 100 trials per method and seed, with the perfect detector and with
# detector confusion on, for the SAC entries and, on the same scenes, the PPO entries of
# library/ (README.md's sorting run), so that the two learners are compared trial for trial.
# Only this failure is trained with SAC, so under the simulator-state detector a trial that it
# reports as wrong_corn_receptacle runs the SAC library's base alone for that interval, and
# the PPO library's corn policy; the perfect detector is the like-for-like comparison.
set -euo pipefail
LIB=${1:-runs/results/library_sac}
PPO_LIB=${PPO_LIB:-docs/results/library}
TASK=sorting_vegetables F=wrong_broccoli_receptacle BUDGET=122880
OUT=docs/results/sac
mkdir -p "$OUT"
COMMON=(--task "$TASK" --failure "$F" --algo sac --steps "$BUDGET" --checkpoint-every 8192
        --log-every 4096 --library "$LIB" --workers 2 --resume)

recospec rank "examples/ranking/$F" --task "$TASK" --failure "$F" --require M4

recospec train "${COMMON[@]}" --variant M3 M4 --seed 0 1 2
CMP=(--library "$LIB" --task "$TASK" --failure "$F" --variants M3 M4 --budget "$BUDGET"
     --window 16384)
recospec library compare "${CMP[@]}" --json > "$OUT/${TASK}_sac_learning_check.json"
recospec library compare "${CMP[@]}" > "$OUT/${TASK}_sac_learning_check.txt"

recospec train "${COMMON[@]}" --variant M2 --seed 0 1 2
recospec library curves --library "$LIB" --task "$TASK" --out "$OUT" --bin 8192

EV=(--task "$TASK" --failure "$F" --method M1 M2 M3 M4 --seed 0 1 2 --trials 100
    --interval 10 --workers 2 --out "$OUT")
recospec evaluate "${EV[@]}" --library "$LIB" --detector declared --name "${TASK}_sac_declared"
recospec evaluate "${EV[@]}" --library "$PPO_LIB" --detector declared --name "${TASK}_ppo_declared"
recospec evaluate "${EV[@]}" --library "$LIB" --confusion on --name "${TASK}_sac"
recospec evaluate "${EV[@]}" --library "$PPO_LIB" --confusion on --name "${TASK}_ppo"
