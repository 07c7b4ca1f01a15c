#!/usr/bin/env bash
# Regenerate the shipped checkpoints and every number in docs/RESULTS.md and the README's
# benchmark table, in order. Stages (default: all but train):
#   train     collect the frames, train both recognizers (110 min each, one core each, side by
#             side; resumable: rerun to continue)                                   ~2 h
#   export    fp16 checkpoints into checkpoints/, single-view val metrics            ~3 min
#   bench     recognizer throughput, eager and compiled                              ~3 min
#   eval      the full test split: fixation alone (timed), then every agent x 5 seeds
#             with both recognizers on the same rollouts (resumes fixation's chunks;
#             parts of other checkpoints are discarded)                             ~45 min
#   report    Tables 1-2, figures and filmstrips of that evaluation                  ~1 min
# Usage: benchmarks/shipped_results.sh [STAGE ...]
set -euo pipefail
cd "$(dirname "$0")/.."
EVAR=${EVAR:-.venv/bin/evar}
stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(export bench eval report)

for stage in "${stages[@]}"; do
  echo "== $stage =="
  case $stage in
    train)
      $EVAR recognizer collect --out runs/frames-256x320
      OMP_NUM_THREADS=1 $EVAR recognizer train --config configs/recognizer/default.yaml \
        --out runs/recognizer-evidential --resume > runs/train-evidential.log 2>&1 &
      OMP_NUM_THREADS=1 $EVAR recognizer train --config configs/recognizer/softmax.yaml \
        --out runs/recognizer-softmax --resume > runs/train-softmax.log 2>&1 &
      wait ;;
    export)
      for name in evidential softmax; do
        $EVAR recognizer export --checkpoint runs/recognizer-$name/last.safetensors \
          --out checkpoints/recognizer-$name.safetensors
        $EVAR recognizer eval --checkpoint checkpoints/recognizer-$name.safetensors \
          --episodes data/episodes/val.json.gz --json docs/results/$name-val.json
      done ;;
    bench)
      $EVAR bench recognizer --profiles default --compile on \
        --json benchmarks/results/recognizer.json ;;
    eval)
      time $EVAR eval --episodes data/episodes/test.json.gz --agents fixation \
        --recognizer evidential,softmax --workers 2 --json docs/results/test-full.json \
        --discard-stale-parts
      time $EVAR eval --episodes data/episodes/test.json.gz \
        --agents single-view,random,fixation --recognizer evidential,softmax \
        --seeds 0,1,2,3,4 --workers 2 --json docs/results/test-full.json ;;
    report)
      $EVAR report docs/results/test-full.json --out docs/results/test-full-report \
        --filmstrips 1 ;;
    *)
      echo "unknown stage $stage (train, export, bench, eval, report)" >&2; exit 2 ;;
  esac
done
