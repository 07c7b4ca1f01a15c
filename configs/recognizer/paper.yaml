# The paper's profile: ResNet-50, 640x800 full frame. Pass --backbone-weights FILE with a local
# ImageNet state dict to freeze stages 1-3 as the paper does. Needs frames collected at 640x800:
# evar recognizer collect --out runs/frames-640x800 --height 640 --width 800
data: runs/frames-640x800
val_episodes: data/episodes/val.json.gz
backbone: resnet50
head: evidential
iterations: 60000
batch_size: 30
lr: 0.005
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000
lr_gamma: 0.9
kl_annealing_steps: 5000
eval_every: 2000
checkpoint_every: 500
channels_last: true
bf16: null              # bf16 autocast where the CPU has native bf16 (AMX, AVX512-BF16), else fp32
seed: 0
