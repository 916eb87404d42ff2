"""Progress events: nothing without a listener; epochs of a training; a listener that
raises stops the work."""

from __future__ import annotations

import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.learning import model_class
from robobarista_core.learning.models.common.configuration import AutoencoderConfig
from robobarista_core.learning.models.deep.configuration import DeepConfig
from robobarista_core.learning.models.dme.configuration import DMEConfig
from robobarista_core.learning.progress import ProgressEvent, listening, report


def test_report_without_listener_does_nothing() -> None:
    report("epoch", 1, 3, model="x")  # no error, no effect


def test_listening_is_scoped_and_nests() -> None:
    outer: list[ProgressEvent] = []
    inner: list[ProgressEvent] = []
    with listening(outer.append):
        report("a", 1, 2)
        with listening(inner.append):
            report("b", 2, 2, fold=3)
        report("c", 0, 0)
    report("d", 1, 1)
    assert [e.phase for e in outer] == ["a", "c"]
    assert inner == [ProgressEvent("b", 2, 2, {"fold": 3})]
    assert outer[0].fraction == 0.5 and outer[1].fraction == 1.0


@pytest.mark.parametrize("name", ["ours", "dme"])
def test_training_reports_each_epoch(name: str, small_split: tuple[Dataset, Dataset]) -> None:
    train, _ = small_split
    config = (
        DMEConfig(epochs=3, patience=3)
        if name == "dme"
        else DeepConfig(
            epochs=3,
            patience=3,
            ensemble=1,
            min_positives_per_epoch=0,
            pretrain=AutoencoderConfig(epochs=1),
        )
    )
    events: list[ProgressEvent] = []
    with listening(events.append):
        model_class(name)(config).fit(train)
    epochs = [e for e in events if e.phase == "epoch"]
    assert epochs and all(e.fields["model"] == name for e in epochs)
    # The early-stopped run on the inner split, then the refit for the best epoch count.
    assert [(e.done, e.total) for e in epochs[:3]] == [(1, 3), (2, 3), (3, 3)]
    assert all(e.total <= 3 and 1 <= e.done <= e.total for e in epochs)


def test_a_listener_that_raises_stops_training(small_split: tuple[Dataset, Dataset]) -> None:
    class StopError(Exception):
        pass

    def stop(event: ProgressEvent) -> None:
        if event.phase == "epoch" and event.done == 2:
            raise StopError

    model = model_class("ours")(
        DeepConfig(
            epochs=5, ensemble=1, min_positives_per_epoch=0, pretrain=AutoencoderConfig(epochs=1)
        )
    )
    with listening(stop), pytest.raises(StopError):
        model.fit(small_split[0])
    assert not model.fitted_
