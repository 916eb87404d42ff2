"""The seed paper's deep multimodal model (``ours``) and its ablations.

``ours`` is a binary classifier of ((p, l), τ) → good / bad match:

- h1: one layer per modality (point cloud, language, trajectory);
- h2: two layers, one over (point cloud, trajectory), one over (language, trajectory);
- h3: one layer over both h2 layers; logistic output. ReLU everywhere.

Pre-training: stacked sparse de-noising auto-encoders, layer by layer (binomial
corruption of the inputs, L1 on the hidden activations, max-norm on the weights).
Fine-tuning: mini-batch negative log-likelihood with dropout, on balanced batches of
the noise-handled pairs (positives below ``positive_below`` DTW-MT to the task's
consensus, negatives above ``negative_above``): every positive once per epoch, each
with a negative of its task, half of them *hard* — at first the task's negatives
nearest its consensus in DTW-MT, then, after each epoch, those the current model
scores highest (hard-negative mining, which targets the argmax used at inference).
The number of fine-tuning epochs is chosen
by early stopping on an inner validation split of the training *objects* (transfer
DTW-MT of the argmax over the inner-training pool), then the model is refitted on
all training objects for that many epochs.

Options: ``ensemble`` > 1 trains that many nets of the same architecture from different
seeds and averages their logits (variance reduction; with ``refit`` the first member's
early stopping sets every member's epoch count, else each member keeps its own
early-stopped net). ``candidates="trusted"`` applies the training noise model to the
candidate pool too: only trajectories within t_g (``positive_below``) of some training
task's consensus are candidates; ``"all"`` keeps every training trajectory (the
ablation without noise handling always does).

Inference: the argmax of P(good | (p, l), τ) over the candidate trajectories. The
trajectory branch is query independent, so its contribution to h2 is computed once
per pool (at fit and at load); a query costs a few small matrix products.
``score_pool`` returns the logit (monotone in P(good), and free of ties where the
sigmoid saturates).

Ablations (same code, architecture, sampling and budget): ``ours-no-multimodal`` (inputs
concatenated, three hidden layers), ``ours-no-noise`` (no noise handling: no consensus;
every crowd demonstration stands for its task, bad ones too, so a pool trajectory is a
positive of a task within ``positive_below`` of *any* of the task's own demonstrations and
a negative beyond ``negative_above`` of all of them; the labels of ``ours`` otherwise,
hard negatives included) and ``ours-experts`` (trained on expert demonstrations, whose
trajectories are then the pool).

The first version of ``ours-no-noise`` made each demonstration a positive of its own task
only and every other trajectory a negative. That is not what the paper's ablation
removes: it also turns the demonstrations of *other* tasks of the same motion into
negatives, labels that contradict each other (a trajectory is a positive of its task and
a negative of the task next to it), and the net learnt task identity instead of motion.
It lost 26 to 40 points against ``ours`` where the paper's ablation loses about 10.
"""
