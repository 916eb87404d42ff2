"""``ssvm``: a structured SVM over the trajectory pool, trained with DTW-MT as its loss.

Joint feature map φ(p, l, τ) = x(p, l) ⊗ ψ(τ), the outer product of a query vector
x = [point-cloud descriptor (standardised, /√d), bag of words (unit length), 1] and
a trajectory vector ψ = [the first principal components of the standardised
length-normalised trajectory features, 1];
so w·φ = xᵀ W ψ, which covers every pairwise product of query and trajectory
features, a trajectory prior (x's constant) and a query-only part (ψ's constant, which
cancels in the argmax).

Training: margin-rescaled n-slack SSVM (Tsochantaridis et al.), the ground truth of a
task its crowd consensus τ*, Δ(τ*, τ) the DTW-MT of ``consensus_to_pool`` (divided by
``loss_scale``), minimised in the primal by full-batch subgradient descent
(Pegasos-style steps 1/(λ(t + t₀)), iterate averaging over the second half) with
exact loss-augmented inference over the whole pool. Hand-written: no maintained
library solves a structured SVM with a loss given by a precomputed DTW-MT matrix
(pystruct is unmaintained); the solver is :func:`~.training.pegasos`, shared with
the latent SSVM of ``lssvm-kinematic``. λ is chosen by cross-validation
by object inside the training data (mean DTW-MT of the inner held-out predictions).
Inference: argmax over pool trajectories of w·φ.
"""
