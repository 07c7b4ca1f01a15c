# The context-crop alternative at a higher render resolution (issue 5 (b)): ResNet-18 on a
# 128x128 context crop around the query box cut from 512x640 frames; evidential head.
# evar recognizer collect --out runs/frames-512x640 --shards 20 --height 512 --width 640
# evar recognizer train --config configs/recognizer/crop-512x640.yaml --out runs/compare-crop-512x640
data: runs/frames-512x640
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: evidential
input: crop
crop_size: 128
crop_context: 2.0
crop_min: 96            # 48 px of the 256x320 frame, in 512x640 pixels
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
