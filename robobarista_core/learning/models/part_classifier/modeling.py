"""``part-classifier``: the model (see the package docstring)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, ModelFileError, PoolModel
from robobarista_core.learning.models.common.shape_features import (
    DESCRIPTOR_DIM,
    descriptor_matrix,
    shape_descriptor,
)
from robobarista_core.learning.models.common.task_transfer import (
    members_best_first,
    task_rank_scores,
)
from robobarista_core.learning.models.part_classifier.configuration import PartClassifierConfig
from robobarista_core.learning.training_data import InsufficientDataError
from robobarista_core.learning.validation import group_folds

FloatArray = NDArray[np.float64]


def make_classifier(C: float, gamma: float) -> Pipeline:
    """Standardised descriptors → RBF SVM (libsvm is deterministic: no random state)."""
    return make_pipeline(StandardScaler(), SVC(C=C, gamma=gamma, kernel="rbf"))


def select_parameters(
    X: FloatArray, labels: list[str], objects: list[str], config: PartClassifierConfig
) -> tuple[float, float]:
    """(C, γ) of best inner cross-validated class accuracy, folds by object (first best
    on ties); the first grid point where a search is impossible (one class, too few
    objects, or a training fold of one class)."""
    gammas = [s / X.shape[1] for s in config.gamma_scales]
    first = (config.c_grid[0], gammas[0])
    searched = len(config.c_grid) * len(gammas) > 1
    if not searched or len(set(objects)) < config.inner_folds or len(set(labels)) < 2:
        return first
    y = np.array(labels)
    splits = group_folds(objects, config.inner_folds)
    if any(len(set(y[train])) < 2 for train, _ in splits):
        return first
    search = GridSearchCV(
        make_classifier(*first),
        {"svc__C": list(config.c_grid), "svc__gamma": gammas},
        cv=splits,
        scoring="accuracy",
        error_score="raise",
    )
    search.fit(X, y)
    best = search.best_params_
    return float(best["svc__C"]), float(best["svc__gamma"])


class PartClassifierModel(PoolModel):
    name = "part-classifier"
    title = "Object part classifier"
    config_class = PartClassifierConfig
    needs_part_labels = True

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.descriptors_ = np.zeros((0, DESCRIPTOR_DIM))
        self.task_labels_: list[str] = []
        self.task_members_: list[list[int]] = []
        self.chosen_: dict[str, float] = {}
        self.classifier_: Pipeline | None = None
        self.task_features_ = np.zeros((0, DESCRIPTOR_DIM))

    def _fit(self, train: Dataset) -> None:
        config = self.config
        assert isinstance(config, PartClassifierConfig)
        data = self.training_data(train)
        labelled = [k for k, t in enumerate(data.tasks) if t.part.label]
        if not labelled:
            raise InsufficientDataError(
                "part-classifier needs part labels (Part.label); the training data has none"
            )
        raw = descriptor_matrix([data.tasks[k].part.points for k in labelled])
        labels = [str(data.tasks[k].part.label) for k in labelled]
        objects = [data.tasks[k].key.object_id for k in labelled]
        C, gamma = select_parameters(raw, labels, objects, config)
        members = members_best_first(data)
        self._learn(raw, labels, {"C": C, "gamma": gamma})
        self.task_members_ = [members[k] for k in labelled]
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

    def _learn(self, raw: FloatArray, labels: list[str], chosen: dict[str, float]) -> None:
        """Fit the classifier on the labelled training descriptors (also on load: libsvm
        is deterministic, so the saved state is the data and the chosen parameters)."""
        self.descriptors_, self.task_labels_, self.chosen_ = raw, labels, chosen
        self.classifier_ = None
        if len(set(labels)) > 1:
            self.classifier_ = make_classifier(chosen["C"], chosen["gamma"]).fit(
                raw, np.array(labels)
            )
            self.task_features_ = self.classifier_[0].transform(raw)
        else:
            self.task_features_ = StandardScaler().fit_transform(raw)

    # -- inference ----------------------------------------------------------------------
    def predict_label(self, points: PointCloud) -> str:
        """The predicted part class of a part-frame point cloud."""
        self.check_fitted()
        return self._label(shape_descriptor(points)[None, :])

    def _label(self, raw: FloatArray) -> str:
        if self.classifier_ is None:
            return self.task_labels_[0]
        return str(self.classifier_.predict(raw)[0])

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        raw = shape_descriptor(points)[None, :]
        label = self._label(raw)
        scaler = self.classifier_[0] if self.classifier_ is not None else None
        x = scaler.transform(raw)[0] if scaler is not None else raw[0]
        distance = np.linalg.norm(self.task_features_ - x, axis=1)
        other_class = np.array([lab != label for lab in self.task_labels_])
        # Tasks of the predicted class first, each group nearest first.
        order = np.lexsort((distance, other_class)).astype(np.int64)
        return task_rank_scores(order, self.task_members_, len(self.pool_))

    # -- persistence ----------------------------------------------------------------------
    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        state.update(
            task_labels=self.task_labels_, task_members=self.task_members_, chosen=self.chosen_
        )
        arrays.update(descriptors=self.descriptors_)
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        try:
            self.task_members_ = [list(m) for m in state["task_members"]]
            self._learn(arrays["descriptors"], list(state["task_labels"]), dict(state["chosen"]))
        except (KeyError, TypeError, ValueError) as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None
