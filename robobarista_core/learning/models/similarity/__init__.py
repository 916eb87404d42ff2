"""``similarity-random`` and ``similarity-weights``: copy the most similar training task.

Task similarity combines the point clouds and the instructions:

    s(q, t) = w_lang · cos(bag of words) − d_ICP(q, t) / d₀

with d_ICP the symmetric mean nearest-neighbour distance of the two (downsampled)
part clouds after a point-to-point ICP alignment (open3d ``registration_icp``, from
the identity: both are in their part frames), d₀ the median d_ICP of the training
pairs compared. ICP runs only against a short list per query: the ``shortlist``
nearest tasks by the cheap shape descriptor and the ``shortlist`` nearest by
language (the others rank below, by the cheap score). w_lang is chosen by
leave-object-out cross-validation inside the training data (mean DTW-MT between
each training task's consensus and that of its most similar task of *another*
object).

``similarity-random`` returns a random demonstration of the most similar task
(deterministic per query and seed); ``similarity-weights`` returns that task's
consensus, the demonstration most agreed by its crowd (lowest mean DTW-MT to the
others). Lower-ranked candidates follow task by task.
"""
