"""The researcher's viewer: a viser server over a dataset, a model and an evaluation.

:class:`ViewerApp` builds the sidebar (task filters, demonstrations, playback, the
model's transfers, an evaluation's per-task results, the simulator) and redraws the
3D scene when a task is chosen; :meth:`ViewerApp.tick` advances a playback (the CLI
calls it in a loop). It reads the dataset through the core only: no server, no
database. viser serves its bundled client: nothing is fetched from the internet.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robobarista_core.config import DTWConfig
from robobarista_core.dataset.model import Dataset, Task, TaskKey
from robobarista_core.dtw import dtw_mt
from robobarista_core.learning.evaluation import ground_truth
from robobarista_core.sim.config import SimConfig
from robobarista_core.sim.execution import Schedule, SimResult, Simulators
from robobarista_core.sim.model import SimulationError
from robobarista_core.trajectory import Trajectory
from robobarista_core.viewer import scene

ALL = "all"
#: How many of the model's transfers are shown.
TOP_K = 5
#: How many rows of an evaluation's results are offered as buttons.
RESULT_BUTTONS = 10
SORTS = ("worst DTW-MT first", "best DTW-MT first", "failed simulations first")


@dataclass
class Shown:
    """A trajectory that can be played: its name, trajectory and, once simulated, result."""

    name: str
    trajectory: Trajectory
    result: SimResult | None = None


@dataclass
class _Playback:
    playing: bool = False
    at: float = 0.0
    speed: float = 1.0
    plan: Schedule | None = None
    shown: Shown | None = None
    last: float = field(default_factory=time.monotonic)


class ViewerApp:
    """The viewer's state and GUI on one :class:`viser.ViserServer`."""

    def __init__(
        self,
        server: Any,
        dataset: Dataset,
        *,
        model: Any | None = None,
        results: list[Any] | None = None,
        dtw_config: DTWConfig | None = None,
        sim_config: SimConfig | None = None,
    ) -> None:
        self.server = server
        self.dataset = dataset
        self.model = model
        self.results = results or []
        self.dtw_config = dtw_config or DTWConfig()
        self.sim_config = sim_config or SimConfig()
        self.simulators = Simulators(dataset.objects, self.sim_config)
        self.entries = scene.task_entries(dataset)
        self.tasks = {t.key: t for t in dataset.tasks()}
        self.shown: dict[str, Shown] = {}
        self.task: Task | None = None
        self.playback = _Playback()
        self.demo_handles: list[Any] = []
        self.rows: list[scene.DemoRow] = []
        self._lock = threading.RLock()
        self._build_gui()
        self._draw_gripper()
        if self.entries:
            self.select(self.entries[0].key)

    # -- GUI --------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        folds = [ALL] + [str(f) for f in sorted({e.fold for e in self.entries if e.fold})]
        kinds = [ALL] + sorted({e.kind for e in self.entries})
        labels = [ALL] + sorted({e.label for e in self.entries})
        with gui.add_folder("Task"):
            self.fold_filter = gui.add_dropdown("Fold", folds, initial_value=ALL)
            self.kind_filter = gui.add_dropdown("Kind", kinds, initial_value=ALL)
            self.label_filter = gui.add_dropdown("Part label", labels, initial_value=ALL)
            self.task_select = gui.add_dropdown(
                "Task", [e.title for e in self.entries] or ["(no task)"]
            )
            self.whole_scene = gui.add_checkbox("Whole scene", True)
            self.task_text = gui.add_markdown("")
        with gui.add_folder("Demonstrations"):
            self.show_crowd = gui.add_checkbox("Crowd", True)
            self.colour_bar = gui.add_image(scene.colour_bar_image(), label="DTW-MT colours")
            self.demo_text = gui.add_markdown("")
        with gui.add_folder("Playback"):
            self.play_select = gui.add_dropdown("Trajectory", ["(none)"])
            self.play_button = gui.add_button("Play")
            self.pause_button = gui.add_button("Pause")
            self.scrub = gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0)
            self.speed = gui.add_slider("Speed", 0.25, 4.0, 0.25, 1.0)
        with gui.add_folder("Simulation"):
            self.simulate_button = gui.add_button("Simulate this trajectory")
            self.sim_text = gui.add_markdown("Pick a trajectory and simulate it in MuJoCo.")
        if self.model is not None:
            with gui.add_folder("Model"):
                self.model_text = gui.add_markdown("")
        if self.results:
            models = sorted({r.model for r in self.results})
            with gui.add_folder("Results"):
                self.result_model = gui.add_dropdown("Model", models, initial_value=models[0])
                self.result_sort = gui.add_dropdown("Sort", list(SORTS), initial_value=SORTS[0])
                self.result_buttons = [
                    gui.add_button(f"result {k + 1}", visible=False) for k in range(RESULT_BUTTONS)
                ]
                self.result_text = gui.add_markdown("")
            for k, button in enumerate(self.result_buttons):
                button.on_click(lambda _e, k=k: self._open_result(k))
            self.result_model.on_update(lambda _e: self._list_results())
            self.result_sort.on_update(lambda _e: self._list_results())
            self._list_results()

        for widget in (self.fold_filter, self.kind_filter, self.label_filter):
            widget.on_update(lambda _e: self._refilter())
        self.task_select.on_update(lambda _e: self._on_task_select())
        self.whole_scene.on_update(lambda _e: self._draw_cloud())
        self.show_crowd.on_update(lambda _e: self._draw_demos())
        self.play_select.on_update(lambda _e: self._choose_playback())
        self.play_button.on_click(lambda _e: self._set_playing(True))
        self.pause_button.on_click(lambda _e: self._set_playing(False))
        self.scrub.on_update(lambda _e: self._scrub())
        self.speed.on_update(lambda _e: self._set_speed())
        self.simulate_button.on_click(lambda _e: self.simulate_selected())

    def _entry_by_title(self, title: str) -> scene.TaskEntry | None:
        return next((e for e in self.entries if e.title == title), None)

    def _refilter(self) -> None:
        def value(widget: Any) -> str | None:
            return None if widget.value == ALL else str(widget.value)

        fold = value(self.fold_filter)
        chosen = scene.filter_tasks(
            self.entries,
            fold=None if fold is None else int(fold),
            kind=value(self.kind_filter),
            label=value(self.label_filter),
        )
        titles = [e.title for e in chosen] or ["(no task)"]
        self.task_select.options = titles
        if self.task_select.value not in titles:
            self.task_select.value = titles[0]
        self._on_task_select()

    def _on_task_select(self) -> None:
        entry = self._entry_by_title(str(self.task_select.value))
        if entry is not None and (self.task is None or entry.key != self.task.key):
            self.select(entry.key)

    # -- selecting a task ---------------------------------------------------------------
    def select(self, key: TaskKey, extra: Shown | None = None) -> None:
        """Show task ``key`` (and ``extra``, e.g. an evaluated prediction, to play)."""
        with self._lock:
            self.task = self.tasks[key]
            entry = next(e for e in self.entries if e.key == key)
            if self.task_select.value != entry.title:
                if entry.title not in self.task_select.options:
                    self.task_select.options = [*self.task_select.options, entry.title]
                self.task_select.value = entry.title
            self.task_text.content = (
                f"**{key}** ({entry.kind}, fold {entry.fold}) — part `{entry.part_id}` "
                f"({entry.label})\n\n> {entry.instruction}"
            )
            self.rows = scene.demo_rows(self.task, self.dtw_config)
            self.demo_text.content = scene.demo_table(self.rows)
            self.shown = {}
            for row in self.rows:
                name = f"{row.name} (consensus)" if row.consensus else row.name
                self.shown[name] = Shown(name, row.trajectory)
            if self.model is not None:
                self._transfers()
            if extra is not None:
                self.shown[extra.name] = extra
            self._draw_cloud()
            self._draw_demos()
            names = list(self.shown) or ["(none)"]
            self.play_select.options = names
            first = extra.name if extra is not None else names[0]
            self.play_select.value = first
            self._choose_playback()

    def _transfers(self) -> None:
        assert self.task is not None and self.model is not None
        truth = ground_truth(self.task, self.dtw_config)
        candidates = self.model.rank(self.task.part.points, self.task.instruction, k=TOP_K)
        table = []
        for k, c in enumerate(candidates):
            name = f"transfer {k + 1}"
            self.shown[name] = Shown(name, c.trajectory)
            distance = (
                "–" if truth is None else f"{dtw_mt(c.trajectory, truth[0], self.dtw_config):.1f}"
            )
            table.append((k + 1, f"{c.score:.3g}", c.source, distance))
        head = ("rank", "score", "from demonstration", "DTW-MT to ground truth")
        kind = "no ground truth" if truth is None else f"ground truth: {truth[1]}"
        self.model_text.content = f"{kind}\n\n" + scene.markdown_table(head, table)

    # -- drawing ------------------------------------------------------------------------
    def _draw_cloud(self) -> None:
        if self.task is None:
            return
        obj = self.dataset.objects[self.task.key.object_id]
        layers = scene.cloud_layers(
            obj, self.task.part.id, whole_scene=bool(self.whole_scene.value)
        )
        add = self.server.scene.add_point_cloud
        add("/cloud", layers.static_points, layers.static_colours, point_size=0.0025,
            precision="float32")  # fmt: skip
        self.part_node = self.server.scene.add_frame("/part", show_axes=False)
        add("/part/cloud", layers.part_points, layers.part_colours, point_size=0.0025,
            precision="float32")  # fmt: skip
        self.server.scene.add_frame("/part_frame", axes_length=0.08, axes_radius=0.003)

    def _draw_demos(self) -> None:
        if self.task is None:
            return
        for handle in self.demo_handles:
            handle.remove()
        self.demo_handles = []
        values = [r.dtw_to_consensus or 0.0 for r in self.rows]
        colours = scene.dtw_colours(values)
        for k, row in enumerate(self.rows):
            if row.source == "crowd" and not self.show_crowd.value:
                continue
            segments = scene.polyline(row.trajectory)
            colour = scene.EXPERT_COLOUR if row.source == "expert" else tuple(colours[k])
            thick = 0.006 if row.consensus or row.source == "expert" else 0.0025
            self.demo_handles.append(self.server.scene.add_line_segments(
                f"/demos/{row.name.replace(' ', '_')}", segments, colour, thickness=thick
            ))  # fmt: skip
            points, marker_colours = scene.gripper_markers(row.trajectory)
            self.demo_handles.append(self.server.scene.add_point_cloud(
                f"/demos/{row.name.replace(' ', '_')}_changes", points, marker_colours,
                point_size=0.012, point_shape="circle",
            ))  # fmt: skip
        for name, shown in self.shown.items():
            if name.startswith(("transfer", "prediction")):
                self.demo_handles.append(self.server.scene.add_line_segments(
                    f"/demos/{name.replace(' ', '_')}",
                    scene.polyline(shown.trajectory),
                    (120, 60, 200),
                    thickness=0.004,
                ))  # fmt: skip

    def _draw_gripper(self) -> None:
        meshes = scene.gripper_meshes()
        self.gripper = self.server.scene.add_frame("/gripper", show_axes=False)
        self.server.scene.add_mesh_simple("/gripper/palm", *meshes.palm, color=(70, 76, 92))
        self.fingers = [
            (side, self.server.scene.add_mesh_simple(
                f"/gripper/finger_{'left' if side > 0 else 'right'}", v, f, color=(200, 205, 215)
            ))
            for side, v, f in meshes.fingers
        ]  # fmt: skip

    # -- playback -----------------------------------------------------------------------
    def _choose_playback(self) -> None:
        shown = self.shown.get(str(self.play_select.value))
        with self._lock:
            self.playback.shown = shown
            self.playback.plan = (
                None
                if shown is None
                else scene.trajectory_schedule(shown.trajectory, self.sim_config)
            )
            self.playback.at = 0.0
            self.scrub.max = max(self._duration(), 0.01)
            self.scrub.value = 0.0
            self.sim_text.content = self._sim_words(shown)
            self._show_instant()

    def _duration(self) -> float:
        shown = self.playback.shown
        if shown is not None and shown.result is not None and shown.result.frames:
            return shown.result.frames[-1].time
        return 0.0 if self.playback.plan is None else self.playback.plan.duration

    def _set_playing(self, playing: bool) -> None:
        with self._lock:
            if playing and self.playback.at >= self._duration():
                self.playback.at = 0.0
            self.playback.playing = playing
            self.playback.last = time.monotonic()

    def _scrub(self) -> None:
        with self._lock:
            if abs(float(self.scrub.value) - self.playback.at) > 1e-6:
                self.playback.at = float(self.scrub.value)
                self._show_instant()

    def _set_speed(self) -> None:
        self.playback.speed = float(self.speed.value)

    def tick(self) -> None:
        """Advance a playing trajectory to the present (call it ~30 times a second)."""
        with self._lock:
            now = time.monotonic()
            elapsed, self.playback.last = now - self.playback.last, now
            if not self.playback.playing:
                return
            self.playback.at = min(
                self.playback.at + elapsed * self.playback.speed, self._duration()
            )
            if self.playback.at >= self._duration():
                self.playback.playing = False
            self.scrub.value = round(self.playback.at, 2)
            self._show_instant()

    def _show_instant(self) -> None:
        """Put the gripper (and, in a simulated replay, the part) at the playback's time."""
        shown, plan, t = self.playback.shown, self.playback.plan, self.playback.at
        if shown is None or plan is None or self.task is None:
            return
        obj = self.dataset.objects[self.task.key.object_id]
        frame = scene.part_frame_of(obj, self.task.part.id)
        if shown.result is not None and shown.result.frames and frame is not None:
            sim_frame = scene.frame_at(shown.result.frames, t)
            pose = scene.frame_pose(sim_frame, frame)
            joint = self.simulators.simulator(obj.id).appliance.joints[self.task.part.id]
            wxyz, position = scene.joint_motion(joint, sim_frame.joints[self.task.part.id])
        else:
            pose = scene.pose_at(plan, t)
            wxyz, position = np.array([1.0, 0, 0, 0]), np.zeros(3)
        self.part_node.wxyz = wxyz
        self.part_node.position = position
        self.gripper.position = pose.position
        self.gripper.wxyz = pose.wxyz
        for side, handle in self.fingers:
            handle.position = (side * pose.gap / 2, 0.0, 0.0)

    # -- simulation and results ------------------------------------------------------------
    def simulate_selected(self) -> SimResult | None:
        """Execute the trajectory being played in MuJoCo; its replay then moves the part."""
        with self._lock:
            shown = self.playback.shown
            if shown is None or self.task is None:
                return None
            try:
                shown.result = self.simulators.execute(self.task.key, shown.trajectory, record=True)
            except SimulationError as error:
                self.sim_text.content = f"Cannot simulate: {error}"
                return None
            self.playback.at = 0.0
            self.scrub.max = max(self._duration(), 0.01)
            self.sim_text.content = self._sim_words(shown)
            self.playback.playing = True
            self.playback.last = time.monotonic()
            return shown.result

    @staticmethod
    def _sim_words(shown: Shown | None) -> str:
        if shown is None or shown.result is None:
            return "Not simulated yet: press *Simulate this trajectory*."
        r = shown.result
        verdict = "**success**" if r.success else f"**failed: {r.reason}**"
        return (
            f"{shown.name}: {verdict} — the joint went {100 * r.fraction:.0f} % of the way "
            f"(displacement {r.displacement:.3g}); gripper blocked by {1000 * r.blocked_m:.0f} mm."
        )

    def sorted_results(self) -> list[Any]:
        """The chosen model's per-task results, in the chosen order."""
        mine = [r for r in self.results if r.model == self.result_model.value]
        if self.result_sort.value == SORTS[1]:
            return sorted(mine, key=lambda r: r.dtw)
        if self.result_sort.value == SORTS[2]:

            def failed_first(r: Any) -> tuple[int, float]:
                sim = r.simulation
                return (0 if sim is not None and not sim["success"] else 1, -r.dtw)

            return sorted(mine, key=failed_first)
        return sorted(mine, key=lambda r: -r.dtw)

    def _list_results(self) -> None:
        rows = self.sorted_results()
        table = []
        for k, button in enumerate(self.result_buttons):
            if k < len(rows):
                r = rows[k]
                sim = r.simulation
                outcome = "–" if sim is None else ("✓" if sim["success"] else f"✗ {sim['reason']}")
                button.label = f"{r.task}  DTW-MT {r.dtw:.1f}  {outcome}"
                button.visible = True
            else:
                button.visible = False
        for r in rows:
            sim = r.simulation
            outcome = "–" if sim is None else ("✓" if sim["success"] else f"✗ {sim['reason']}")
            table.append((r.task, r.fold, f"{r.dtw:.1f}", outcome))
        self.result_text.content = scene.markdown_table(
            ("task", "fold", "DTW-MT", "simulated"), table
        )

    def _open_result(self, k: int) -> None:
        rows = self.sorted_results()
        if k >= len(rows) or rows[k].trajectory is None:
            return
        r = rows[k]
        from robobarista_core.sim.evaluation import parse_task_key

        self.select(parse_task_key(r.task), Shown(f"prediction ({r.model})", r.trajectory))


def serve(
    dataset_dir: str | Path,
    *,
    model_dir: str | Path | None = None,
    results_dir: str | Path | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
) -> tuple[Any, ViewerApp]:
    """Start a viser server on ``host:port`` over a dataset (and a model, an evaluation)."""
    import viser

    from robobarista_core.dataset import read_dataset

    dataset = read_dataset(dataset_dir)
    model = None
    if model_dir is not None:
        from robobarista_core.learning import load

        model = load(model_dir)
    results = None
    if results_dir is not None:
        from robobarista_core.learning.task_results import read_task_results

        results = read_task_results(results_dir)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.scene.set_up_direction("+z")
    # From the sensor's side of the part (the part frame's x points at the sensor).
    server.initial_camera.position = (0.6, 0.3, 0.35)
    server.initial_camera.look_at = (0.0, 0.0, 0.0)
    return server, ViewerApp(server, dataset, model=model, results=results)
