"""The transfer models, one folder per family, each of one shape (as lerobot's policies):

- ``__init__.py``: what the model is, in its docstring (nothing is imported);
- ``configuration.py``: its configuration dataclass, validated in ``__post_init__``;
- ``modeling.py``: the model class(es): fit, scoring, saved state;
- ``training.py``: the learning algorithm, where the family has one of its own;
- and, where a family needs them, ``networks.py`` (torch modules) or modules named
  for what they hold (``lssvm/kinematics.py``, ``lssvm/latent.py``).

``common/`` holds what several families share (point-cloud descriptors, the torch
toolkit, task transfer). The registry (:mod:`robobarista_core.learning.registry`)
names each model's class and imports a family only when it is asked for.
"""
