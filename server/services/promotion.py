"""The promotion guard: a candidate serves only if it is at least as good as the serving
model, measured the paper's way on today's data.

Both models are cross-validated by object on the same folds with the same test tasks
and the same ground truth (the expert demonstration where one exists, else the crowd
consensus of today's accepted demonstrations): on each fold, each model's recipe
(registry name and configuration) is trained on *its own* recorded training set
without the fold's objects, and tested on the fold (``robobarista_core`` 's
``compare``). So a candidate that learnt from worse data, or with a worse recipe,
scores worse than the serving model on the same test.

The candidate is promoted unless its accuracy is lower than the serving model's by
more than ``promotion_tolerance`` points, or its per-instruction DTW-MT higher by
more than ``promotion_dtw_tolerance``. The decision, its reason and both models'
figures are stored with the candidate, with the evaluation's table and plots.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from sqlalchemy.orm import Session

from robobarista_core.learning import model_class
from robobarista_core.learning.evaluation import Contender, EvaluationResult, compare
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


def judge(evaluation: Evaluation, settings: Settings) -> Verdict:
    """Promote, or not and why (the tolerances of the settings)."""
    candidate, serving = evaluation.figures("candidate"), evaluation.figures("serving")
    if candidate is None:
        return Verdict(
            False, f"the candidate could not be evaluated: {evaluation.skipped('candidate')}"
        )
    if serving is None:
        why = evaluation.skipped("serving") or "no model was serving"
        return Verdict(True, f"nothing to compare with ({why})")
    tolerance, dtw_tolerance = settings.promotion_tolerance, settings.promotion_dtw_tolerance
    acc, served_acc = candidate["accuracy"]["mean"], serving["accuracy"]["mean"]
    dtw, served_dtw = (
        candidate["per_instruction_dtw"]["mean"],
        serving["per_instruction_dtw"]["mean"],
    )
    problems = []
    if acc < served_acc - tolerance:
        problems.append(
            f"accuracy {acc:.1f} % is {served_acc - acc:.1f} points below the serving "
            f"model's {served_acc:.1f} % (tolerance {tolerance:g})"
        )
    if dtw > served_dtw + dtw_tolerance:
        problems.append(
            f"per-instruction DTW-MT {dtw:.2f} is {dtw - served_dtw:.2f} above the serving "
            f"model's {served_dtw:.2f} (tolerance {dtw_tolerance:g})"
        )
    if problems:
        return Verdict(False, "not promoted: " + "; ".join(problems))
    return Verdict(
        True,
        f"accuracy {acc:.1f} % against the serving model's {served_acc:.1f} % and "
        f"per-instruction DTW-MT {dtw:.2f} against {served_dtw:.2f}, within the tolerances "
        f"({tolerance:g} points, {dtw_tolerance:g})",
    )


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
        else {"promote": verdict.promote, "reason": verdict.reason},
    }
    own = evaluation.figures("candidate")
    version.metrics = {} if own is None else {k: v for k, v in own.items() if k != "version"}
    if decide and verdict is not None:
        version.decision = "promoted" if verdict.promote else "refused"
        version.decision_reason = verdict.reason
    db.commit()
    return version
