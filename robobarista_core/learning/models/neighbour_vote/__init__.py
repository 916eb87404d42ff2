"""``neighbour-vote``: the training demonstration that the most similar tasks agree with.

The nearest neighbour copies the consensus of the one most similar training task. On
real crowd data that task is often right in kind (the same operation) but off in its
detail, and a near-duplicate instruction of another part is as often wrong as right.
This model lets every training task vote, weighted by its similarity to the query:

    s(q, t) = w_l · cos(bag of words) + w_g · cos(2.5 cm occupancy grid)
    v(t)    = exp((s(q, t) − max_t' s(q, t')) / temperature)
    a(d)     = σ((θ − d) / softness),   θ the accuracy threshold (10)
    score(τ) = Σ_t v(t) · a(DTW-MT(τ, consensus of t)) / Σ_t v(t)

over every crowd demonstration τ of the training tasks (the pool), whose agreements
with the consensuses are computed once at fit. The prediction is the demonstration
within the accuracy threshold of the largest similarity-weighted share of the
training tasks near the query: a transfer that is right for the query's neighbourhood
of tasks, not for one of them. A low temperature is the nearest neighbour's consensus
(one task votes); a high one the demonstration that agrees with the most tasks of all.
The soft step (``softness`` DTW-MT wide; 0 is the hard step [d < θ])
prefers, among demonstrations that agree with the same tasks, the one that agrees by
the wider margin: on real crowd data about two points of accuracy.
Its options (temperature, grid weight, softness) are chosen by nested cross-validation
on the training objects (``robobarista evaluate --grid``; docs/evaluation-real/).
"""
