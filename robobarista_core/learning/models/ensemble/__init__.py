"""``ensemble``: models of different families vote, and the trajectory they agree on wins.

Each member (by default ``ours``, ``dme`` and ``ssvm``: a pair classifier, an embedding
and a structured SVM, whose errors differ) is trained on the same data with its own
configuration; for a query, each proposes its ``top_k`` best trajectories, and the
candidate of least mean DTW-MT to the other proposals (the medoid) is the prediction:
with three members and ``top_k`` 1, the pick two of them agree on, else the most
central one. The rest of the pool follows in the first member's order.
"""
