# The CPU default: ResNet-18 from scratch, full frame at 256x320, softmax head (cross-entropy).
# evar recognizer train --config configs/recognizer/default.yaml --out runs/recognizer-softmax
data: runs/frames-256x320
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: softmax
iterations: 12000
time_budget_min: 110
batch_size: 30          # the paper's
lr: 0.005               # the paper's SGD
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000           # StepLR 5000 / 0.9 as the paper
lr_gamma: 0.9
kl_annealing_steps: 2000
eval_every: 1000
checkpoint_every: 250
channels_last: true
bf16: true
seed: 0
