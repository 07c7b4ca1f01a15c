# The CPU profile, chosen by measurement (docs/RESULTS.md): ResNet-18 from scratch on the whole
# 256x320 frame (the paper's layout at a CPU resolution), evidential head with the paper's
# loss. The shipped evidential recognizer drops its KL term (edl-no-kl.yaml), which the loss
# comparison chose on val.
# evar recognizer train --config configs/recognizer/default.yaml --out runs/compare-default
data: runs/frames-256x320
val_episodes: data/episodes/val.json.gz
backbone: resnet18
head: evidential
input: full
iterations: 1200        # the loss comparison's budget (world v2: 300 for all, then the best two to 1,200;
                        # ~45 min on one core of an AMX Xeon). The shipped recognizers train 2,400
                        # (edl-no-kl.yaml, softmax.yaml)
batch_size: 30          # the paper's
lr: 0.005               # the paper's SGD
momentum: 0.9
weight_decay: 0.0005
lr_step: 5000           # StepLR 5000 / 0.9 as the paper
lr_gamma: 0.9
kl_annealing_steps: 20000 # λ_kl <= 0.06 in the budget: from scratch, a larger weight degraded
                          # val top-1 on world v1 (docs/RESULTS.md)
eval_every: 300         # the loss comparison reads val top-1 at 300
checkpoint_every: 250
channels_last: true
bf16: null              # bf16 autocast where the CPU has native bf16 (AMX, AVX512-BF16), else fp32
seed: 0
