# An arm measured against the shipped config (docs/RESULTS.md, "The learned policy"): the
# configs/policy/bc-fit.yaml run with behaviour cloning at its first settings (Adam 3e-4 on
# minibatches of 16 episodes, no DAgger). It was the shipped config until the closer fit won on val.
# The paper's PPO settings (Adam lr 2.5e-5, eps 5e-5, gamma 0.99, GAE tau 0.95, loss weights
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
# the first 100 val episodes (greedy) where fixation scores 67 %; hence more of both.
bc_episodes: 1000
bc_epochs: 10
bc_batch_episodes: 16
bc_lr: 3.0e-4
