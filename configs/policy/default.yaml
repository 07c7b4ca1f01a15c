# The shipped policies (checkpoints/policy-{uncertainty,binary}.safetensors, each its run's
# best validation):
#   evar policy train --config configs/policy/default.yaml --reward uncertainty \
#     --init bc-fixation --out runs/policy/steady-uncertainty      (and --reward binary)
# configs/policy/bc-fit.yaml (the recipe shipped before, chosen on world v2 among five arms)
# with PPO steadied for fine-tuning a cloned policy (docs/POLICY.md), three changes, each for
# a measured reason. On world v4 bc-fit's runs scored on the first 100 val episodes 78 % (the
# clone, update 0), 76-77 after 50 updates and 75 after 556, and on the whole val split the
# uncertainty run's best (update 200) 76.4 % and its last 76.0 against the binary run's update
# 50 at 78.6 (fixation: 79.9); over the same runs the policy's entropy rose from 0.24 to
# 0.37-0.40 nats per step (means of the first and last 25 updates of TensorBoard's
# losses/entropy) and the value loss fell from 5.5-6.8 to 1.4-1.9.
# 1. BatchNorm's statistics stay as the clone left them (refresh_batchnorm: false): each
#    per-update refresh from one rollout (8 episodes of a few apartments) changes the policy
#    by an amount no clip bounds.
# 2. No entropy bonus (entropy_coef: 0; the paper's 0.01): on a near-deterministic clone the
#    advantages are mostly noise, and the bonus pushes every step towards more random actions.
# 3. The critic is warmed up first (critic_warmup_updates: 25 at lr 1e-3, the critic head
#    alone): cloning never trains it, and its early errors, through the shared encoder and
#    GRU, moved the actor's features.
# Measured on the whole val split (docs/results/policy-variants.json): uncertainty 79.0 %
# (+2.6 +- 0.7 on bc-fit's), binary 79.1 (+0.5 +- 0.3). The budget is in env-steps so that
# another CPU trains the same amount: 14,400 env-steps (200 updates of 72; bc-fit's best
# validations came at updates 200 and 50) after ~33 min of cloning take ~36 min of PPO per run
# when two runs share 2 AVX2 cores (7-9 env-steps/s each, fp32; world v4); --resume with a
# larger --total-env-steps continues a run. The clone is seeded: both rewards start from the
# same one. Everything below the next lines is bc-fit.yaml's except entropy_coef and
# total_env_steps.
refresh_batchnorm: false
critic_warmup_updates: 25
critic_warmup_lr: 1.0e-3
total_env_steps: 14400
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
entropy_coef: 0.0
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
