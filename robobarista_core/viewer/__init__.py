"""The researcher's bench: every task, demonstration and transfer in a viser viewer.

``robobarista view DATASET [--model MODEL_DIR] [--results EVAL_DIR]`` serves it;
:mod:`robobarista_core.viewer.scene` holds the pure scene-building functions,
:mod:`robobarista_core.viewer.app` the viser GUI.
"""

from robobarista_core.viewer.app import ViewerApp, serve

__all__ = ["ViewerApp", "serve"]
