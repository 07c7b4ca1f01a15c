# configs/recognizer/softmax.yaml with colour augmentation against the test split's held-out
# palettes (docs/WORLD.md, "Style shift"): each training image's hue rotated by up to 0.08 of
# the colour circle (29 deg) and its saturation scaled by 1 +- 0.3. The same for both heads,
# so they compare at equal training.
# evar recognizer train --config configs/recognizer/softmax-colour.yaml --out runs/recognizer-softmax-colour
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
hue_jitter: 0.08          # colour augmentation (TrainConfig)
saturation_jitter: 0.3
