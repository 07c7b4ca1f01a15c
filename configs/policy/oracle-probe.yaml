# A probe, not an arm (docs/RESULTS.md, "Look-ahead teachers"): can a policy learn the oracle
# look-ahead teacher? configs/policy/bc-fit.yaml with a smaller cloning stage (240 fixation
# episodes labelled by the teacher, one DAgger round of 120) and a single PPO update, so that
# it runs in under an hour on one AVX2 core beside training:
#   evar policy train --config configs/policy/oracle-probe.yaml --reward uncertainty \
#     --init bc-oracle --out runs/probe/oracle
#   evar eval --episodes val --agents ours --policy-checkpoint ours=runs/probe/oracle/last.safetensors \
#     --limit 200 --recognizer evidential --fusions ds --json runs/probe/val200-oracle-clone.json
# The recorded probe ran with world v3's evidential recognizer (`git show
# eb3208d:checkpoints/recognizer-evidential.safetensors`); `recognizer:` below is the shipped one.
total_env_steps: 72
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
val_limit: 10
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
bc_episodes: 240
bc_epochs: 10
bc_batch_episodes: 8
bc_lr: 2.0e-3
dagger_rounds: 1
dagger_episodes: 120
dagger_epochs: 3
