"""``dme``: the deep multimodal embedding of Sung, Lenz and Saxena (2016/17).

The (point cloud, language) pair and the trajectory are embedded in one space,
x ↦ f(p, l) and τ ↦ g(τ), both unit-normalised; similarity is their inner product
(cosine). Training minimises a loss-augmented margin ranking loss whose margin
comes from DTW-MT: for a task i with consensus τ*_i, a positive τ⁺ (a trajectory
below ``positive_below`` DTW-MT to τ*_i) and every pool trajectory τ_j,

    max(0, m·min(Δ(τ*_i, τ_j), cap)/cap + s(x_i, τ_j) − s(x_i, τ⁺)),

averaged over the ``hard_k`` most violating τ_j (loss-augmented inference: the
trajectories that are both far from the consensus and scored high). Trajectories
near the consensus have a near-zero margin, so the noisy crowd is handled by the
margin itself. Each branch's first layer can be pre-trained as a sparse de-noising
auto-encoder (as in ``ours``; off by default: it did not help under inner
cross-validation); epochs are chosen by early stopping on an inner
validation split of the training objects, then the model is refitted on all of them.

Inference: the nearest neighbour (highest similarity) among the pool trajectories,
whose embeddings are computed once; a query is one small matrix-vector product.
"""
