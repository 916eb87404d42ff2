"""The promotion guard: a candidate serves only if it is at least as good as the serving
model, measured the paper's way on today's data.

Both models are cross-validated by object on the same folds with the same test tasks
and the same ground truth (the expert demonstration where one exists, else the crowd
consensus of today's accepted demonstrations): on each fold, each model's recipe
(registry name and configuration) is trained on *its own* recorded training set
without the fold's objects, and tested on the fold (``robobarista_core`` 's
``compare``). So a candidate that learnt from worse data, or with a worse recipe,
scores worse than the serving model on the same test.

The candidate is promoted unless it is worse than the serving model *beyond noise*:
each test task's DTW-MT of the one is paired with the other's, and a paired bootstrap
over those tasks (``robobarista_core.learning.paired``) bounds the difference of
accuracy and of per-instruction DTW-MT; only a bound past its margin
(``promotion_tolerance`` points, ``promotion_dtw_tolerance``) refuses. The decision,
its reason in words and numbers, the paired figures and both models' figures are
stored with the candidate, with the evaluation's table and plots.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from sqlalchemy.orm import Session

from robobarista_core.learning import model_class
from robobarista_core.learning.evaluation import Contender, EvaluationResult, compare
from robobarista_core.learning.paired import paired_comparison
from robobarista_core.learning.report import markdown_table, write_report
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.services.training_data import evaluation_dataset, recorded_training_set

#: The plots of an evaluation report, as ``robobarista evaluate`` draws them.
PlotName = Literal["accuracy_curves.png", "fold_accuracy.png"]
PLOTS: tuple[str, ...] = get_args(PlotName)


@dataclass(frozen=True)
class Verdict:
    promote: bool
    reason: str
    #: The paired comparison behind it (``PairedComparison.to_json``), where one was made.
    paired: dict[str, Any] | None = None


@dataclass(frozen=True)
class Evaluation:
    """An evaluation's result; ``labels`` maps "candidate" / "serving" to its labels."""

    result: EvaluationResult
    labels: dict[str, str]
    versions: dict[str, int]

    def figures(self, role: str) -> dict[str, Any] | None:
        """A model's figures (means and standard deviations over folds), or None when it
        could not be evaluated (see ``skipped``)."""
        summary = self.result.models.get(self.labels.get(role, ""))
        if summary is None:
            return None
        return {
            "version": self.versions[role],
            "accuracy": summary.accuracy,
            "per_instruction_dtw": summary.per_instruction_dtw,
            "per_manual_dtw": summary.per_manual_dtw,
            "folds": summary.folds,
        }

    def skipped(self, role: str) -> str | None:
        return self.result.skipped.get(self.labels.get(role, ""))


def label(role: str, version: models.ModelVersion) -> str:
    return f"{role} v{version.id} ({version.model_name})"


def _contender(
    db: Session, blobs: BlobStore, role: str, version: models.ModelVersion
) -> tuple[Contender, dict[str, Any]]:
    training = recorded_training_set(db=db, blobs=blobs, record=version.training)
    config = model_class(version.model_name).config_class.from_json(version.config)
    contender = Contender(label(role, version), version.model_name, config, training.dataset)
    return contender, training.record


def evaluate(
    *,
    sessions: Any,
    blobs: BlobStore,
    candidate: models.ModelVersion,
    serving: models.ModelVersion | None,
) -> Evaluation:
    """Cross-validate ``candidate`` (and ``serving``) on today's data (see the module).

    The data are read in a short session (``sessions()``); the training runs outside
    any transaction. Progress goes to the caller's listener (``"fit"`` events).
    """
    roles = {"candidate": candidate} | ({"serving": serving} if serving is not None else {})
    with sessions() as db:
        truth = evaluation_dataset(db=db, blobs=blobs)
        contenders = []
        records = {}
        for role, version in roles.items():
            contender, records[role] = _contender(db, blobs, role, version)
            contenders.append(contender)
    params = {
        "training_sets": {
            role: {k: v for k, v in record.items() if not k.endswith("_ids")}
            for role, record in records.items()
        }
    }
    result = compare(truth, contenders, params=params)
    return Evaluation(
        result,
        {role: c.label for role, c in zip(roles, contenders, strict=True)},
        {role: version.id for role, version in roles.items()},
    )


def paired_tasks(evaluation: Evaluation) -> tuple[list[float], list[float]]:
    """Both models' DTW-MT on the test tasks they share, in one order."""
    labels = evaluation.labels
    results = [
        {(t.fold, t.manual, t.task): t.dtw for t in evaluation.result.tasks[labels[role]]}
        for role in ("candidate", "serving")
    ]
    shared = sorted(results[0].keys() & results[1].keys())
    return [results[0][k] for k in shared], [results[1][k] for k in shared]


def judge(evaluation: Evaluation, settings: Settings) -> Verdict:
    """Promote, or not and why (see the module)."""
    candidate, serving = evaluation.figures("candidate"), evaluation.figures("serving")
    if candidate is None:
        return Verdict(
            False, f"the candidate could not be evaluated: {evaluation.skipped('candidate')}"
        )
    if serving is None:
        why = evaluation.skipped("serving") or "no model was serving"
        return Verdict(True, f"nothing to compare with ({why})")
    ours, theirs = paired_tasks(evaluation)
    if not ours:
        return Verdict(False, "not promoted: the two models share no test task")
    comparison = paired_comparison(
        ours,
        theirs,
        threshold=float(evaluation.result.params["accuracy_threshold"]),
        accuracy_margin=settings.promotion_tolerance,
        dtw_margin=settings.promotion_dtw_tolerance,
        level=settings.promotion_level,
        resamples=settings.promotion_resamples,
    )
    return Verdict(not comparison.worse, comparison.explain(), comparison.to_json())


def store(
    *,
    db: Session,
    blobs: BlobStore,
    version_id: int,
    evaluation: Evaluation,
    verdict: Verdict | None,
    decide: bool,
) -> models.ModelVersion:
    """Write the evaluation, the candidate's metrics, the report (table and plots) and,
    with ``decide``, the decision onto the candidate's version (commits)."""
    version = db.get(models.ModelVersion, version_id)
    assert version is not None
    with tempfile.TemporaryDirectory(prefix="robobarista-report-") as tmp:
        write_report(evaluation.result, tmp)
        plots = {
            name: blobs.put((Path(tmp) / name).read_bytes())
            for name in PLOTS
            if (Path(tmp) / name).is_file()
        }
    version.report = {"markdown": markdown_table(evaluation.result), "plots": plots}
    version.evaluation = {
        **evaluation.result.to_json(),
        "labels": evaluation.labels,
        "candidate": evaluation.figures("candidate"),
        "serving": evaluation.figures("serving"),
        "verdict": None
        if verdict is None
        else {"promote": verdict.promote, "reason": verdict.reason, "paired": verdict.paired},
    }
    own = evaluation.figures("candidate")
    version.metrics = {} if own is None else {k: v for k, v in own.items() if k != "version"}
    if decide and verdict is not None:
        version.decision = "promoted" if verdict.promote else "refused"
        version.decision_reason = verdict.reason
    db.commit()
    return version
