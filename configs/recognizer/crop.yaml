# The context-crop alternative (docs/RESULTS.md compares it with default.yaml): ResNet-18 on a 128x128
# context crop around the query box, cut from the 256x320 frame; evidential head.
# evar recognizer train --config configs/recognizer/crop.yaml --out runs/compare-crop
data: runs/frames-256x320
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: evidential
input: crop
crop_size: 128
crop_context: 2.0
iterations: 3000        # the budget in optimiser steps (about 110 min on one core of an AMX Xeon)
batch_size: 30          # the paper's
lr: 0.005               # the paper's SGD
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000           # StepLR 5000 / 0.9 as the paper
lr_gamma: 0.9
kl_annealing_steps: 20000 # as default.yaml
eval_every: 400
checkpoint_every: 250
channels_last: true
bf16: null              # bf16 autocast where the CPU has native bf16 (AMX, AVX512-BF16), else fp32
seed: 0
