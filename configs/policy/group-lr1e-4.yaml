# An arm measured on world v3 against world v3's shipped policy (docs/RESULTS.md,
# "Group-relative PPO"): configs/policy/bc-fit.yaml with group-relative advantages
# (docs/POLICY.md): the 4 environments play the same training episodes, each sampling its own
# actions, and a step's advantage is its reward-to-go minus the mean of the other three
# plays' at that step, instead of GAE. In world v3's shipped run the episode's difficulty
# dominated the return and a critic had to guess it (value loss 5.2 over the first 50
# updates, 1.6 over the last 50; PPO moved the clone down: val top-1 on 100 episodes 74 ->
# 71-73); plays of one episode cancel it.
# 4 rounds per update (4 distinct episodes, 16 plays, 144 env-steps), 4 minibatches.
# Started from a shipped policy, not cloned again; benchmarks/shipped_results.sh group now
# starts it from bc-fit's world-v4 policy, taken out of git:
# evar policy train --config configs/policy/group-lr1e-4.yaml --reward uncertainty \
#   --init-from runs/policy/bc-fit-uncertainty-shipped.safetensors --out runs/policy/group-lr1e-4-uncertainty
# Adam at lr 1e-4 (configs/policy/finetune.yaml's), the arm that asks whether the
# cleaner advantages allow the larger step that GAE's did not.
total_env_steps: 20000  # half bc-fit's budget: it starts from a PPO-trained policy, and world
                        # v3's shipped run's best validation came 3,600 env-steps after cloning
num_envs: 4
vector: async
episodes_per_rollout: 4
epochs: 4
minibatches: 4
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
# Not in the paper: the frame change since the last step joins the GRU's input
# (docs/POLICY.md). Without it a clone cannot learn fixation's stuck rule (stop walking once a
# forward move barely changed the view). Cloning 400 episodes for 20 epochs
# (benchmarks/imitation_fit.py --lr 2e-3 --batch 8 [--frame-change],
# docs/results/imitation-fit-v3-*.json), the clone matched fixation on 200 held-out
# episodes' steps 87.0 % of the time with it, 84.7 % without; on the steps where fixation was
# stuck (centred but looking around: 22 % of steps) 79.6 % against 72.7 %.
frame_change: true
group_size: 4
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
