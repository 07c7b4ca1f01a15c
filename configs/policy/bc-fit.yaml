# The arm bc-fit (and, with --init none, the arm scratch): the shipped recipe until the
# steadied PPO of configs/policy/default.yaml replaced it on world v4's val (docs/RESULTS.md,
# "PPO steadied for fine-tuning the clone"):
#   evar policy train --config configs/policy/bc-fit.yaml --reward uncertainty \
#     --init bc-fixation --out runs/policy/bc-fit-uncertainty      (and --reward binary)
# Chosen on world v2's val among five arms (docs/RESULTS.md, "The learned policy"; the others:
# configs/policy/bc.yaml, configs/policy/dagger.yaml, configs/policy/finetune.yaml, and
# --init none).
# The paper's PPO settings (Adam lr 2.5e-5, eps 5e-5, gamma 0.99, GAE tau 0.95, loss weights
# 1 / 0.5 / 0.01, clip 0.2). The budget is in env-steps so that another CPU trains the same
# amount: 40,000 env-steps (about 4,400 episodes, 556 updates) take about 35 minutes per run
# when two runs share a 2-core AMX Xeon (about 42 env-steps/s for one run alone; world v3),
# and 1.5-2 h per run on a 2-core AVX2 machine without native bf16 (6-9 env-steps/s each,
# fp32; world v4); --resume with a larger --total-env-steps continues a run.
total_env_steps: 40000
num_envs: 4
vector: async
episodes_per_rollout: 2
epochs: 4
minibatches: 2
lr: 2.5e-5
adam_eps: 5.0e-5
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
policy_coef: 1.0
value_coef: 0.5
entropy_coef: 0.01
height: 256
width: 320
policy_height: 64
policy_width: 80
# Not in the paper: the frame change since the last step joins the GRU's input
# (docs/POLICY.md). Without it a clone cannot learn fixation's stuck rule (stop walking once a
# forward move barely changed the view). Cloning 400 episodes for 20 epochs
# (benchmarks/imitation_fit.py --lr 2e-3 --batch 8 [--frame-change],
# docs/results/imitation-fit-v3-*.json), the clone matched fixation on 200 held-out
# episodes' steps 87.0 % of the time with it, 84.7 % without; on the steps where fixation was
# stuck (centred but looking around: 22 % of steps) 79.6 % against 72.7 %.
frame_change: true
recognizer: checkpoints/recognizer-evidential.safetensors
reward: uncertainty
val_episodes: val
val_limit: 100
eval_every: 50
checkpoint_every: 5
seed: 0
# --init bc-fixation only: behaviour cloning of the fixation heuristic before PPO, on
# bc_episodes training-pool episodes (whole apartments), bc_epochs epochs of minibatches of
# bc_batch_episodes episodes, Adam at bc_lr (PPO then starts a fresh Adam at lr). Measured:
# 300 episodes x 5 epochs agree with the heuristic on 81 % of its actions and score 59 % on
# the first 100 val episodes (greedy) where fixation scores 67 %; hence more of both. The
# optimiser: at 3e-4 on minibatches of 16 episodes a clone of 400 episodes matched fixation on
# 81 % of 200 held-out episodes' steps after 20 epochs (69 % where the box was off-centre, a
# rule of the box alone); at 2e-3 on 8 on 89 % (86 %) (benchmarks/imitation_fit.py,
# docs/results/imitation-fit-*.json). Then
# dagger_rounds DAgger rounds: the clone drives dagger_episodes fresh episodes, fixation labels
# the states it reached, dagger_epochs epochs on all episodes so far (cloning alone left the
# clone recentring less precisely than fixation: target visible in 90 % of its later val views
# against fixation's 99 %).
bc_episodes: 1000
bc_epochs: 10
bc_batch_episodes: 8
bc_lr: 2.0e-3
dagger_rounds: 2
dagger_episodes: 500
dagger_epochs: 3
