#!/usr/bin/env bash
# Regenerate the shipped checkpoints and every number in docs/RESULTS.md and the README's
# benchmark table, in order. Stages (default: all but world, train, compare, colour, shift,
# arms, policy, teachers, group, variants and fused):
#   world     the five splits (data/episodes/*.json.gz, seed 0, 2 workers), their statistics,
#             the shortcut audit (docs/results/world-audit.json), the render benchmark at both
#             resolutions, the camera comparison (benchmarks/results/camera.json) and the
#             preview images (docs/images); run it alone, on a quiet machine       ~40 min
#   train     collect the frames (120 shards, ~18 min); the two shipped recognizers side by
#             side, one core each, to their 2,400 iterations: softmax and the evidential one
#             with the loss the comparison chose (edl-no-kl); resumable; their validation
#             histories are copied to docs/results/history-recognizer-*.json       ~110 min
#   compare   the loss comparison (made on world v2, docs/RESULTS.md): the four EDL losses
#             to 300 iterations each on one core (equal budget, same frames and seed), then
#             the two best by val top-1 continued to 1,200 side by side, beside softmax's
#             val top-1 at 1,200; histories to docs/results/history-compare-*.json  ~80 min
#   colour    the colour-augmentation comparison (configs/recognizer/*-colour.yaml, against the
#             test split's held-out palettes): both heads to the shipped budget side by side,
#             one core each, resumable; val metrics beside the shipped recognizers'. Decided
#             before it ran: the colour pair replaces the shipped one only if neither head
#             loses more than 1.0 point of val top-1 (the gain it is for is on test;
#             benchmarks/colour_decision.py, docs/results/colour-decision.json)
#                                           ~110 min with native bf16, ~6 h on 2 AVX2 cores
#   shift     both pairs of recognizers (shipped and colour) on val-shift, the validation split
#             in a style of its own (data/episodes/val-shift.json.gz), and after the colour
#             decision on test; single-view and fixation on val-shift, and whether an evidence
#             map chosen there holds on test (calibration-transfer-shift.json)     ~15 min
#   export    fp16 checkpoints into checkpoints/, single-view val metrics            ~3 min
#   bench     recognizer throughput, eager and compiled (recognizer.json on a CPU with
#             native bf16, recognizer_avx2.json otherwise)                       ~3 min
#   calibrate ds_discount's w and ds_calibrated's map for each shipped recognizer, on
#             val-shift fixation rollouts (18-25 min each on 2 AVX2 cores beside an eval)
#   arms      the policy comparison (made on world v2 before the policy's frame change, which
#             configs/policy/bc-fit.yaml now has and the other arms' configs do not;
#             docs/RESULTS.md): PPO with the
#             uncertainty reward, five arms at equal PPO budget, two at a time (one core
#             each): from scratch and from behaviour cloning of the fixation heuristic
#             (configs/policy/bc.yaml; the cloning adds ~10 min), then cloning plus DAgger
#             rounds (configs/policy/dagger.yaml) and the closer-fitted cloning plus DAgger
#             (configs/policy/bc-fit.yaml; ~13 min of cloning each), then the latter with
#             PPO tuned for fine-tuning (configs/policy/finetune.yaml), each evaluated on the
#             whole val split beside single-view and fixation                  ~180 min
#   policy    the shipped recipe (configs/policy/default.yaml: the bc-fit arm's cloning with
#             PPO steadied for fine-tuning, 14,400 env-steps, --init bc-fixation) with the
#             uncertainty and the binary reward side by side, one core each, from the same
#             (seeded) clone; each run's best validation (100 val episodes during training)
#             exported fp16 to checkpoints/policy-*.safetensors (checked to act as its run on
#             >= 99 % of 100 val episodes' steps), curves to docs/results/policy-curves.png
#                                                     ~70 min on 2 AVX2 cores (33 of cloning)
#   teachers  the look-ahead teachers (oracle, confident) beside fixation, each driving the
#             first 200 val episodes with the shipped evidential recognizer
#             (docs/results/lookahead-teachers-val200.json; benchmarks/lookahead_teacher.py;
#             45 min on one AVX2 core beside training)                          ~45 min
#   group     group-relative PPO (configs/policy/group*.yaml, docs/POLICY.md) from bc-fit's
#             uncertainty policy (shipped then; out of git at $PREVIOUS_POLICIES), at the
#             paper's lr and at 1e-4, side by side, one core each; each run's best
#             validation's checkpoint and bc-fit's policy on the whole val split
#             (docs/results/policy-group.json, and each best against bc-fit's episode by
#             episode: paired-group*-val.json); nothing is shipped                 ~40 min
#   variants  the steadied PPO recipe (the policy stage's runs, trained here if it has not
#             run) against the one shipped before it (configs/policy/bc-fit.yaml; its
#             checkpoints taken from git at $PREVIOUS_POLICIES, before the swap): the clone
#             (update 0, init.safetensors), the previous policies and each steady run's best
#             validation's checkpoint on the whole val split (docs/results/policy-variants.json,
#             and each steady run against the previous policy of its reward episode by
#             episode: paired-steady-REWARD-val.json). The rule, written before it ran: a
#             steady policy replaces the shipped one only if it is better on val; both were
#             (the policy stage now trains and ships them)   ~45 min of val evaluation on 2
#             AVX2 cores after the policy stage's runs, ~2 h without them (33 min of cloning)
#   fused     after variants: the shipped recipe with the fused reward (the rise of the
#             ds-fused b_y at each step; not in the paper) from the same clone
#             (--init-from runs/policy/steady-uncertainty/init.safetensors, no re-cloning),
#             one core, 14,400 env-steps; its best validation beside the clone and the
#             shipped uncertainty policy on the whole val split
#             (docs/results/policy-fused.json; episode by episode against the shipped
#             uncertainty policy: paired-fused-val.json); nothing is shipped
#                                       ~45 min on 2 AVX2 cores (34 of PPO on one of them)
#   eval      the full test split with both recognizers on the same rollouts: fixation
#             (docs/results/test-full.json), then the policies (ours, ours-binary; greedy,
#             so one rollout stands for the 3 seeds) into docs/results/test-ours*.json and
#             ours' paired difference from fixation and from ours-binary episode by episode,
#             then single-view, the open-set split with single-view, fixation and ours, one
#             seed of random (the paper used 5), and whether a val-fitted calibration of
#             fixation's fused opinion holds on test (each test run timed; parts of other
#             checkpoints are discarded)   ~50 min with native bf16, ~4.5 h on 2 AVX2 cores
#   report    Tables 1-2, figures, and the open-set split's filmstrips of ours       ~1 min
# Usage: benchmarks/shipped_results.sh [STAGE ...]
set -euo pipefail
cd "$(dirname "$0")/.."
EVAR=${EVAR:-.venv/bin/evar}
PYTHON=${PYTHON:-.venv/bin/python}
LOSSES=(default edl-no-kl edl-zero-evidence redl)  # configs/recognizer/*.yaml
config_of_head() { [ "$1" = softmax ] && echo softmax || echo edl-no-kl; }  # shipped recognizers
init_of() { [ "$1" = scratch ] && echo none || echo bc-fixation; }  # a policy arm's --init
config_of() {  # a policy arm's config (scratch and bc-fit: the recipe shipped before steady)
  case $1 in bc) echo configs/policy/bc.yaml ;; bc-dagger) echo configs/policy/dagger.yaml ;;
    bc-finetune) echo configs/policy/finetune.yaml ;; *) echo configs/policy/bc-fit.yaml ;;
  esac; }
ARMS=(scratch bc bc-dagger bc-fit bc-finetune)
PREVIOUS_POLICIES=b65a89d  # the last commit that shipped bc-fit's policies (variants stage)
VAL_HEURISTICS=runs/policy/val-heuristics.json
val_heuristics() {  # single-view and fixation on val: the policies' bar, calibration_transfer's val
  mkdir -p runs/policy  # resumes its chunks when an earlier stage made them
  $EVAR eval --episodes val --agents single-view,fixation --workers 2 --json $VAL_HEURISTICS; }
train_arm() {  # ARM REWARD: one policy run, resumable, one core
  OMP_NUM_THREADS=1 $EVAR policy train --config "$(config_of "$1")" --reward "$2" \
    --init "$(init_of "$1")" --out "runs/policy/$1-$2" --resume > "runs/policy/$1-$2.log" 2>&1; }
previous_policy() {  # REWARD: bc-fit's policy as shipped at $PREVIOUS_POLICIES, out of git
  local file=checkpoints/policy-$1.safetensors
  if ! git cat-file -e "$PREVIOUS_POLICIES:$file" 2>/dev/null; then
    echo "error: $file at $PREVIOUS_POLICIES is not in this clone's history (a shallow" \
      "clone? git fetch --unshallow)" >&2
    exit 1
  fi
  git show "$PREVIOUS_POLICIES:$file" > runs/policy/bc-fit-$1-shipped.safetensors; }
wait_all() {  # wait for this script's background runs; one that failed stops the stage
  local pid
  for pid in $(jobs -p); do
    wait "$pid" || { echo "error: a background run failed (its log is under runs/)" >&2; exit 1; }
  done; }
train_shipped() {  # one run of the shipped recipe per reward, one core each, side by side
  local reward
  for reward in uncertainty binary; do
    OMP_NUM_THREADS=1 $EVAR policy train --config configs/policy/default.yaml \
      --reward $reward --init bc-fixation --out runs/policy/steady-$reward --resume \
      > runs/policy/steady-$reward.log 2>&1 &
  done
  wait_all; }
stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(export bench calibrate eval report)

for stage in "${stages[@]}"; do
  echo "== $stage =="
  case $stage in
    world)
      for split in train test val val-shift test-open; do
        $EVAR episodes make --split $split --seed 0 --workers 2 --out data/episodes/$split.json.gz
      done
      $EVAR episodes stats data/episodes/test.json.gz --json docs/results/test-split-stats.json
      $EVAR world audit --json docs/results/world-audit.json
      $EVAR bench world --json benchmarks/results/world_256x320.json
      $EVAR bench world --height 128 --width 160 --json benchmarks/results/world_128x160.json
      $PYTHON benchmarks/compare_camera.py --fov 36 41.8 --start-tilts=0 --start-tilts=-10,0 \
        --start-tilts=-10,0,10 --json benchmarks/results/camera.json
      $EVAR world preview --out docs/images ;;
    train)
      $EVAR recognizer collect --out runs/frames-256x320
      for name in softmax evidential; do  # one core each, side by side
        OMP_NUM_THREADS=1 $EVAR recognizer train --config "configs/recognizer/$(config_of_head $name).yaml" \
          --out runs/recognizer-$name --resume > runs/train-$name.log 2>&1 &
      done
      wait_all
      for name in softmax evidential; do  # the curves RESULTS.md quotes
        cp runs/recognizer-$name/history.json docs/results/history-recognizer-$name.json
      done ;;
    compare)
      (for loss in "${LOSSES[@]}"; do
         OMP_NUM_THREADS=1 $EVAR recognizer train --config configs/recognizer/$loss.yaml \
           --out runs/compare-$loss --iterations 300 --resume
       done) > runs/compare-losses.log 2>&1
      $PYTHON benchmarks/loss_comparison.py --at 300 --json docs/results/loss-comparison.json \
        "${LOSSES[@]/#/runs/compare-}"
      best=$($PYTHON -c "import json; print(' '.join(json.load(open(
        'docs/results/loss-comparison.json'))['best_two']))")
      for run in $best; do
        OMP_NUM_THREADS=1 $EVAR recognizer train --config configs/recognizer/${run#compare-}.yaml \
          --out runs/$run --iterations 1200 --resume > runs/continue-$run.log 2>&1 &
      done
      wait_all
      finals=(runs/recognizer-softmax)  # its history holds val top-1 at 1,200 too
      for run in $best; do finals+=("runs/$run"); done
      $PYTHON benchmarks/loss_comparison.py --at 1200 --json docs/results/loss-comparison-1200.json \
        "${finals[@]}"
      for run in "${LOSSES[@]/#/compare-}"; do
        cp runs/$run/history.json docs/results/history-$run.json
      done ;;
    colour)
      for name in softmax evidential; do  # one core each, side by side
        OMP_NUM_THREADS=1 $EVAR recognizer train --config "configs/recognizer/$(config_of_head $name)-colour.yaml" \
          --out runs/recognizer-$name-colour --resume > runs/train-$name-colour.log 2>&1 &
      done
      wait_all
      for name in softmax evidential; do
        $EVAR recognizer eval --checkpoint runs/recognizer-$name-colour/last.safetensors \
          --episodes data/episodes/val.json.gz --json docs/results/$name-colour-val.json
        cp runs/recognizer-$name-colour/history.json \
          docs/results/history-recognizer-$name-colour.json
      done
      $PYTHON benchmarks/colour_decision.py \
        --shipped docs/results/evidential-val.json docs/results/softmax-val.json \
        --colour docs/results/evidential-colour-val.json docs/results/softmax-colour-val.json \
        --json docs/results/colour-decision.json ;;
    shift)
      for name in softmax evidential; do
        for kind in shipped colour; do
          checkpoint=checkpoints/recognizer-$name.safetensors suffix=""
          [ $kind = colour ] && checkpoint=runs/recognizer-$name-colour/last.safetensors \
            suffix=-colour
          if [ ! -f $checkpoint ]; then  # the colour pair is trained by the colour stage
            echo "no $checkpoint: its val-shift and test rows are not rewritten" >&2
            continue
          fi
          for split in val-shift test; do
            $EVAR recognizer eval --checkpoint $checkpoint --episodes $split \
              --json docs/results/$name$suffix-$split.json
          done
        done
      done
      $EVAR eval --episodes val-shift --agents single-view,fixation \
        --recognizer evidential,softmax --workers 2 --json docs/results/val-shift-heuristics.json
      $PYTHON benchmarks/calibration_transfer.py docs/results/val-shift-heuristics.json \
        docs/results/test-full.json --agent fixation \
        --json docs/results/calibration-transfer-shift.json ;;
    export)
      for name in evidential softmax; do
        $EVAR recognizer export --checkpoint runs/recognizer-$name/last.safetensors \
          --out checkpoints/recognizer-$name.safetensors
        $EVAR recognizer eval --checkpoint checkpoints/recognizer-$name.safetensors \
          --episodes data/episodes/val.json.gz --json docs/results/$name-val.json
      done ;;
    bench)  # the figures of a CPU with native bf16 (RESULTS quotes both) or of a plain AVX2 one
      native=$($PYTHON -c "from evar.recognition.precision import native_bf16; print(native_bf16())")
      out=benchmarks/results/recognizer.json
      [ "$native" = True ] || out=benchmarks/results/recognizer_avx2.json
      $EVAR bench recognizer --profiles default --compile on --json $out ;;
    calibrate)
      for name in evidential softmax; do
        $EVAR fusion calibrate --episodes val-shift --agent fixation --recognizer $name
      done ;;
    arms)
      mkdir -p runs/policy
      train_arm scratch uncertainty & train_arm bc uncertainty &
      wait_all
      train_arm bc-dagger uncertainty & train_arm bc-fit uncertainty &
      wait_all
      train_arm bc-finetune uncertainty
      for arm in "${ARMS[@]}"; do
        $EVAR eval --episodes val --agents ours --workers 2 \
          --policy-checkpoint ours=runs/policy/$arm-uncertainty/last.safetensors \
          --json runs/policy/val-$arm-uncertainty.json
      done
      val_heuristics
      $PYTHON benchmarks/policy_arms.py --json docs/results/policy-arms.json \
        $(for arm in "${ARMS[@]}"; do echo "$arm=runs/policy/val-$arm-uncertainty.json"; done) ;;
    policy)
      mkdir -p runs/policy
      train_shipped
      for reward in uncertainty binary; do  # each run's best validation
        $EVAR policy export --checkpoint runs/policy/steady-$reward/best.safetensors \
          --out checkpoints/policy-$reward.safetensors
        $PYTHON benchmarks/policy_acting.py --episodes 100 --min-agreement 99 --same-actions \
          runs/policy/steady-$reward/best.safetensors checkpoints/policy-$reward.safetensors
      done
      $EVAR policy curves runs/policy/steady-uncertainty runs/policy/steady-binary \
        --out docs/results/policy-curves.png ;;
    teachers)
      $PYTHON benchmarks/lookahead_teacher.py --episodes val --limit 200 \
        --json docs/results/lookahead-teachers-val200.json ;;
    group)
      mkdir -p runs/policy
      previous_policy uncertainty
      for arm in group group-lr1e-4; do  # one core each, side by side
        OMP_NUM_THREADS=1 $EVAR policy train --config configs/policy/$arm.yaml \
          --reward uncertainty --init-from runs/policy/bc-fit-uncertainty-shipped.safetensors \
          --out runs/policy/$arm-uncertainty --resume > runs/policy/$arm-uncertainty.log 2>&1 &
      done
      wait_all
      $EVAR eval --episodes val --agents ours --workers 2 \
        --policy-checkpoint ours=runs/policy/bc-fit-uncertainty-shipped.safetensors \
        --json runs/policy/bc-fit-uncertainty-val-shipped.json
      compared=(shipped=runs/policy/bc-fit-uncertainty-val-shipped.json)
      for arm in group group-lr1e-4; do  # each run's best validation (100 val episodes)
        $EVAR eval --episodes val --agents ours --workers 2 \
          --policy-checkpoint ours=runs/policy/$arm-uncertainty/best.safetensors \
          --json runs/policy/$arm-uncertainty-val-best.json
        compared+=("$arm=runs/policy/$arm-uncertainty-val-best.json")
      done
      $PYTHON benchmarks/policy_arms.py --json docs/results/policy-group.json "${compared[@]}"
      for arm in group group-lr1e-4; do  # episode by episode against the shipped policy
        $PYTHON benchmarks/paired_difference.py runs/policy/bc-fit-uncertainty-val-shipped.json \
          runs/policy/$arm-uncertainty-val-best.json --json docs/results/paired-$arm-val.json
      done
      $EVAR policy curves runs/policy/group-uncertainty runs/policy/group-lr1e-4-uncertainty \
        --out docs/results/policy-group-curves.png ;;
    variants)
      mkdir -p runs/policy
      train_shipped
      $EVAR eval --episodes val --agents ours --workers 2 \
        --policy-checkpoint ours=runs/policy/steady-uncertainty/init.safetensors \
        --json runs/policy/clone-val.json
      compared=(clone=runs/policy/clone-val.json)
      for reward in uncertainty binary; do  # the previous policy and the steady run's best
        previous_policy $reward
        $EVAR eval --episodes val --agents ours --workers 2 \
          --policy-checkpoint ours=runs/policy/bc-fit-$reward-shipped.safetensors \
          --json runs/policy/bc-fit-$reward-val-shipped.json
        $EVAR eval --episodes val --agents ours --workers 2 \
          --policy-checkpoint ours=runs/policy/steady-$reward/best.safetensors \
          --json runs/policy/steady-$reward-val-best.json
        compared+=("bc-fit-$reward=runs/policy/bc-fit-$reward-val-shipped.json"
          "steady-$reward=runs/policy/steady-$reward-val-best.json")
      done
      $PYTHON benchmarks/policy_arms.py --json docs/results/policy-variants.json "${compared[@]}"
      for reward in uncertainty binary; do  # episode by episode against the previous policy
        $PYTHON benchmarks/paired_difference.py runs/policy/bc-fit-$reward-val-shipped.json \
          runs/policy/steady-$reward-val-best.json \
          --json docs/results/paired-steady-$reward-val.json
      done ;;
    fused)
      mkdir -p runs/policy
      OMP_NUM_THREADS=1 $EVAR policy train --config configs/policy/default.yaml \
        --reward fused --init-from runs/policy/steady-uncertainty/init.safetensors \
        --out runs/policy/steady-fused --resume > runs/policy/steady-fused.log 2>&1
      $EVAR eval --episodes val --agents ours --workers 2 \
        --policy-checkpoint ours=runs/policy/steady-fused/best.safetensors \
        --json runs/policy/steady-fused-val-best.json
      $PYTHON benchmarks/policy_arms.py --json docs/results/policy-fused.json \
        clone=runs/policy/clone-val.json \
        steady-uncertainty=runs/policy/steady-uncertainty-val-best.json \
        steady-fused=runs/policy/steady-fused-val-best.json
      $PYTHON benchmarks/paired_difference.py runs/policy/steady-uncertainty-val-best.json \
        runs/policy/steady-fused-val-best.json --json docs/results/paired-fused-val.json ;;
    eval)
      time $EVAR eval --episodes data/episodes/test.json.gz --agents fixation \
        --recognizer evidential,softmax --workers 2 --json docs/results/test-full.json \
        --discard-stale-parts
      for agent in ours ours-binary; do  # greedy policies: one rollout for the 3 seeds
        time $EVAR eval --episodes data/episodes/test.json.gz --agents $agent \
          --recognizer evidential,softmax --seeds 0,1,2 --workers 2 \
          --json docs/results/test-$agent.json --discard-stale-parts
      done
      $PYTHON benchmarks/paired_difference.py docs/results/test-full.json \
        docs/results/test-ours.json --agent-a fixation \
        --json docs/results/paired-ours-fixation.json
      $PYTHON benchmarks/paired_difference.py docs/results/test-ours-binary.json \
        docs/results/test-ours.json --agent-a ours-binary \
        --json docs/results/paired-ours-binary.json
      time $EVAR eval --episodes data/episodes/test.json.gz --agents single-view \
        --recognizer evidential,softmax --workers 2 --json docs/results/test-single-view.json \
        --discard-stale-parts
      $EVAR eval --episodes test-open --agents single-view,fixation \
        --recognizer evidential,softmax --workers 2 --json docs/results/test-open.json \
        --discard-stale-parts
      $EVAR eval --episodes test-open --agents ours --recognizer evidential,softmax \
        --workers 2 --json docs/results/test-open-ours.json --discard-stale-parts
      # one random seed: ~50 min per seed on 2 AVX2 cores; world v3's three seeds differed
      # by at most 0.4 points (standard error 0.0 and 0.2)
      time $EVAR eval --episodes data/episodes/test.json.gz --agents random \
        --recognizer evidential,softmax --seeds 0 --workers 2 \
        --json docs/results/test-random.json --discard-stale-parts
      val_heuristics
      $PYTHON benchmarks/calibration_transfer.py $VAL_HEURISTICS \
        docs/results/test-full.json --agent fixation \
        --json docs/results/calibration-transfer.json ;;
    report)
      # the per-agent figures show ours (evar report picks it in any order); the filmstrips
      # of ours' rollouts are the open-set report's (known and unknown targets), so that the
      # test tables need only the rows, not the test evaluations' records
      rm -rf docs/results/test-full-report docs/results/test-open-report
      $EVAR report docs/results/test-single-view.json docs/results/test-random.json \
        docs/results/test-full.json docs/results/test-ours-binary.json \
        docs/results/test-ours.json --out docs/results/test-full-report --filmstrips 0
      $EVAR report docs/results/test-open.json docs/results/test-open-ours.json \
        --out docs/results/test-open-report --filmstrips 1 ;;
    *)
      echo "unknown stage $stage (world, train, compare, colour, shift, export, bench, calibrate, arms, policy, teachers, group, variants, fused, eval, report)" >&2
      exit 2 ;;
  esac
done
