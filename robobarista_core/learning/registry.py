"""Every transfer model by name, found without importing the others; reading saved models.

The table lists each model's module and class, in the order of the paper's results
table (newer models after). :func:`model_class` imports only the module of the model
asked for, so looking up ``chance`` imports neither torch nor open3d.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from robobarista_core.errors import RobobaristaError
from robobarista_core.learning.base import (
    FORMAT_VERSION,
    ModelConfig,
    ModelFileError,
    TransferModel,
)

_MODELS = "robobarista_core.learning.models"

#: Registry name → "module:class" of the model, in table order.
MODELS: dict[str, str] = {
    "chance": f"{_MODELS}.chance.modeling:ChanceModel",
    "part-classifier": f"{_MODELS}.part_classifier.modeling:PartClassifierModel",
    "ssvm": f"{_MODELS}.ssvm.modeling:SSVMModel",
    "lssvm-kinematic": f"{_MODELS}.lssvm.modeling:LSSVMKinematicModel",
    "similarity-random": f"{_MODELS}.similarity.modeling:SimilarityRandomModel",
    "similarity-weights": f"{_MODELS}.similarity.modeling:SimilarityWeightsModel",
    "ours-no-multimodal": f"{_MODELS}.deep.modeling:OursNoMultimodal",
    "ours-no-noise": f"{_MODELS}.deep.modeling:OursNoNoise",
    "ours-experts": f"{_MODELS}.deep.modeling:OursExperts",
    "ours": f"{_MODELS}.deep.modeling:Ours",
    "dme": f"{_MODELS}.dme.modeling:DMEModel",
    "nearest-neighbour": f"{_MODELS}.nearest_neighbour.modeling:NearestNeighbourModel",
    "neighbour-vote": f"{_MODELS}.neighbour_vote.modeling:NeighbourVoteModel",
    "ensemble": f"{_MODELS}.ensemble.modeling:EnsembleModel",
}


#: The model the platform trains and serves unless told otherwise (``RETRAIN_MODEL``):
#: the most accurate on real crowd data, in nested cross-validation
#: (docs/evaluation-real/). It also trains in seconds, so the learning loop closes fast.
RECOMMENDED_MODEL = "neighbour-vote"


def model_names() -> list[str]:
    """Registered model names, in the order of the paper's table."""
    return list(MODELS)


def model_class(name: str) -> type[TransferModel]:
    """The class of model ``name`` (importing its module, and only it)."""
    try:
        target = MODELS[name]
    except (KeyError, TypeError):
        raise RobobaristaError(
            f"unknown model {name!r}; known models: {', '.join(MODELS)}"
        ) from None
    module, attribute = target.split(":")
    cls = getattr(importlib.import_module(module), attribute)
    if not (isinstance(cls, type) and issubclass(cls, TransferModel) and cls.name == name):
        raise RobobaristaError(f"the registry entry of {name!r} ({target}) is not that model")
    return cls


def create(name: str, config: ModelConfig | None = None) -> TransferModel:
    """A new, unfitted model ``name`` with ``config`` (else its default configuration)."""
    return model_class(name)(config)


def load(directory: str | Path) -> TransferModel:
    """Read a model folder written by :meth:`TransferModel.save`."""
    directory = Path(directory)
    meta_path = directory / "model.json"
    if not meta_path.is_file():
        raise ModelFileError(f"{directory} is not a saved model (no model.json)")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ModelFileError(f"{meta_path}: invalid JSON: {error.msg}") from None
    if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
        version = meta.get("format_version") if isinstance(meta, dict) else None
        raise ModelFileError(
            f"{meta_path}: format version {version!r}, this library reads "
            f"{FORMAT_VERSION}; retrain the model"
        )
    return model_class(str(meta.get("model"))).restore(directory, meta)
