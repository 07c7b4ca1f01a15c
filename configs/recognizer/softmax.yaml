# The CPU default, chosen by measurement (docs/RESULTS.md): ResNet-18 from scratch on the whole
# 256x320 frame (the paper's layout at a CPU resolution), softmax head (cross-entropy): the
# baseline trained exactly like default.yaml.
# evar recognizer train --config configs/recognizer/softmax.yaml --out runs/recognizer-softmax
data: runs/frames-256x320
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: softmax
input: full
iterations: 2400        # the budget in optimiser steps (~90 min on one core of an AMX Xeon, the two
                        # shipped recognizers side by side; world v3: twice world v2's budget on
                        # twice its frames, since v2's val top-1 still rose at 1,200)
batch_size: 30          # the paper's
lr: 0.005               # the paper's SGD
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000           # StepLR 5000 / 0.9 as the paper
lr_gamma: 0.9
kl_annealing_steps: 4000  # unused by the softmax head (cross-entropy)
eval_every: 300         # the loss comparison reads val top-1 at 300
checkpoint_every: 250
channels_last: true
bf16: null              # bf16 autocast where the CPU has native bf16 (AMX, AVX512-BF16), else fp32
seed: 0
