"""``nearest-neighbour``: copy the consensus of the most similar training task.

Similarity of a query (p, l) to a training task t is

    s(q, t) = w_l · cos(bag of words) + w_g · cos(2.5 cm occupancy grid),

the bag of words and the coarse grid of :mod:`robobarista_core.learning.features`
(language first: on real crowd data it carries most of the signal, the point cloud
refines it). The most similar task's crowd consensus is the prediction; the other
candidates follow task by task, each task's demonstrations by DTW-MT to its
consensus. No learning beyond storing the training tasks: the plain baseline every
learned model must beat (about 60 % accurate on real crowd data).
"""
