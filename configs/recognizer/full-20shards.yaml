# Arm (a) of the full-frame vs context-crop comparison (docs/RESULTS.md): default.yaml on the
# first 20 shards, the same episodes as crop-512x640.yaml's frames.
# evar recognizer train --config configs/recognizer/full-20shards.yaml --out runs/compare-full-20 --time-budget-min 25
data: runs/frames-256x320
max_shards: 20          # the 20 shards whose episodes runs/frames-512x640 holds
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: evidential
input: full
iterations: 3000        # the budget in optimiser steps (about 110 min on one core of an AMX Xeon)
batch_size: 30          # the paper's
lr: 0.005               # the paper's SGD
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000           # StepLR 5000 / 0.9 as the paper
lr_gamma: 0.9
kl_annealing_steps: 20000 # λ_kl <= 0.17 in the budget: from scratch, a larger weight degraded
                          # val top-1 (docs/RESULTS.md); the shipped one trains without it
eval_every: 400
checkpoint_every: 250
channels_last: true
bf16: null              # bf16 autocast where the CPU has native bf16 (AMX, AVX512-BF16), else fp32
seed: 0
