# An arm measured against the shipped config (docs/RESULTS.md, "The learned policy"): the
# configs/policy/bc-fit.yaml run with PPO tuned for fine-tuning a cloned policy, two changes
# from the paper's settings, each for a measured reason.
# 1. The critic is warmed up before PPO moves the policy. In the default run the value loss
#    averaged 3.6 over its first 93 updates against 1.5 over its last: the cloned policy's
#    first advantages came from a critic that had yet to learn the returns (never trained,
#    it rates early steps, which have more reward ahead, as better). Here the first 25 updates
#    (1,800 env-steps of the budget) train the critic head alone at lr 1e-3; on that run's
#    features with its critic reset, this reached a value loss of 1.1-2.0 within 5 updates.
# 2. Adam's lr is 1e-4, not 2.5e-5: at 2.5e-5 PPO barely moved the cloned policy in 40,000
#    env-steps (mean training return 4.97 over the first 50 updates, 5.02 over the last 50;
#    approx-KL about 0.005 per update).
critic_warmup_updates: 25
critic_warmup_lr: 1.0e-3
# Otherwise the paper's PPO settings (Adam eps 5e-5, gamma 0.99, GAE tau 0.95, loss weights
# 1 / 0.5 / 0.01, clip 0.2). The budget is in env-steps so that another CPU trains the same
# amount: 40,000 env-steps (about 4,400 episodes, 556 updates) take about 35 minutes per run
# when two runs share a 2-core AMX Xeon (about 42 env-steps/s for one run alone), so that
# both initialisations and both rewards train within one working session; --resume with a
# larger --total-env-steps continues a run.
total_env_steps: 40000
num_envs: 4
vector: async
episodes_per_rollout: 2
epochs: 4
minibatches: 2
lr: 1.0e-4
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
