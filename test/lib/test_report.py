"""`cdpr-reconfig report`: the review report of a recorded run, from bags written by an
independent rosbag2 writer (rosbags) out of real library runs of experiment 1; the page is
opened in headless Chromium."""

import dataclasses
import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import yaml
from execution_cases import DT, new_cell
from matplotlib.image import imread
from physics_cases import C_FIN, C_INIT
from recorded_bag import BagWriter, record_run, typestore

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.cli.main import main


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    return tmp_path_factory.mktemp("bags")


@pytest.fixture(scope="module")
def recorded(robot, experiment_1, bags):
    return record_run(bags / "run", robot, new_cell(robot), experiment_1)


def report(bag, out, *extra):
    """Run the command; returns (exit code, stdout, stderr)."""
    import contextlib
    import io

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["report", str(bag), "--output", str(out), *extra])
    return code, stdout.getvalue(), stderr.getvalue()


def json_report(bag, out, *extra) -> dict:
    code, stdout, stderr = report(bag, out, "--json", *extra)
    assert code == 0, stderr
    return json.loads(stdout)


class Page(HTMLParser):
    """The parts of index.html the tests look at: the verdict, the step table, the images."""

    def __init__(self, text: str):
        super().__init__()
        self.verdict, self.images, self.rows = "", [], []
        self._in_verdict = self._in_table = self._in_cell = False
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "div" and attrs.get("id") == "verdict":
            self._in_verdict, self.severity = True, attrs["class"].split()[1]
        elif tag == "table" and attrs.get("id") == "steps":
            self._in_table = True
        elif tag == "tr" and self._in_table:
            self.rows.append([])
        elif tag == "td" and self._in_table:
            self._in_cell = True
            self.rows[-1].append("")
        elif tag == "img":
            self.images.append(attrs["src"])

    def handle_endtag(self, tag):
        if tag == "div":
            self._in_verdict = False
        elif tag == "table":
            self._in_table = False
        elif tag == "td":
            self._in_cell = False

    def handle_data(self, data):
        if self._in_verdict:
            self.verdict += data
        elif self._in_cell:
            self.rows[-1][-1] += data


def page_of(out: Path) -> Page:
    page = Page((out / "index.html").read_text())
    page.rows = [r for r in page.rows if r]  # the header row has th cells only
    return page


def distinct_colours(png: Path) -> int:
    rgb = (imread(png)[..., :3].reshape(-1, 3) * 255).round().astype(np.uint32)
    return len(np.unique(rgb[:, 0] << 16 | rgb[:, 1] << 8 | rgb[:, 2]))  # one integer per colour


def test_the_independent_writers_bag_is_a_ros2_mcap_bag_that_mcap_ros2_decodes(recorded, experiment_1):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    info = yaml.safe_load((recorded / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["version"] == 9
    [name] = info["relative_file_paths"]
    with (recorded / name).open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        plan_schema = next(s for s in summary.schemas.values() if s.name.endswith("ReconfigurationPlan"))
        assert b"MSG: cdpr_reconfig_interfaces/ReconfigurationStep" in plan_schema.data  # dependencies embedded
        decoded = list(reader.iter_decoded_messages())
    assert len(decoded) == sum(t["message_count"] for t in info["topics_with_message_count"])
    [plan_msg] = [d.decoded_message for d in decoded if d.channel.topic == names.absolute(names.RECONFIGURATION_PLAN)]
    assert len(plan_msg.steps) == len(experiment_1.steps)
    assert [tuple(c.frame_anchor for c in s.configuration) for s in plan_msg.steps] == [
        tuple(c[0] for c in s.configuration) for s in experiment_1.steps
    ]


@pytest.fixture(scope="module")
def recorded_report(recorded, bags):
    out = bags / "report"
    return json_report(recorded, out), out


def test_report_of_a_recorded_run_has_a_view_per_step_and_the_step_table(recorded_report, experiment_1):
    payload, out = recorded_report
    steps = experiment_1.steps
    assert len(payload["step_images"]) == len(steps)
    assert (
        payload["verdict"]["severity"] == "ok"
        and f"{len(steps) - 1} of {len(steps) - 1} steps" in payload["verdict"]["text"]
    )
    page = page_of(out)
    assert page.images == payload["images"] and set(payload["step_images"]) < set(page.images)
    assert {"tensions.png", "pose_error.png"} < set(page.images)
    for name in page.images:
        assert imread(out / name).shape[0] > 300 and distinct_colours(out / name) > 50, name
    assert len(page.rows) == len(steps)
    for row, step in zip(page.rows, steps, strict=False):
        assert row[1] == step.action
        assert row[2] == ("-" if step.cable is None else f"{step.cable[0]}:{step.cable[1]}")
        assert int(row[3]) == len(step.configuration)
        assert float(row[4]) == pytest.approx(min(step.tensions), rel=1e-5)
        assert float(row[5]) == pytest.approx(step.tension_margin, rel=1e-5)
        assert row[7] == step.classification
    for entry in payload["steps"]:  # executed as planned: measured = planned at every step end
        assert entry["configuration_matches"] and entry["tension_difference"] < 1e-6


def test_step_ends_are_where_the_steps_finished_in_time(recorded_report, experiment_1):
    payload, _ = recorded_report
    ends = [s["end_time"] for s in payload["steps"]]
    assert ends == sorted(ends) and ends[0] == pytest.approx(DT)
    move = next(i for i, s in enumerate(experiment_1.steps) if s.action == "move")
    # ramps take 5 ticks; the 2.7 m move at 2 m/s takes 68 ticks
    assert ends[1] - ends[0] == pytest.approx(5 * DT)
    assert ends[move] - ends[move - 1] == pytest.approx(68 * DT)


def test_a_step_view_is_its_step_alone_and_agrees_with_a_full_drawing(recorded, tmp_path):
    """The blitted views: a view drawn after others has nothing of theirs (the background is
    restored), and it matches a full drawing of the same figure with the step's artists added."""
    from cdpr_reconfig_ros.report import figures
    from cdpr_reconfig_ros.report.run import read_run

    run = read_run(recorded)
    move = next(i for i, s in enumerate(run.plan.steps) if s.action == "move")
    fresh = figures.StepViews(run.robot, run.plan, figures.tension_norm(run.plan))
    fresh.save(move, tmp_path / "fresh.png")
    after = figures.StepViews(run.robot, run.plan, figures.tension_norm(run.plan))
    for i in (1, len(run.plan.steps) - 1, move):  # 9 cables, then 8, then the 12 of the move
        after.save(i, tmp_path / f"after_{i}.png")
    assert np.array_equal(imread(tmp_path / "fresh.png"), imread(tmp_path / f"after_{move}.png"))
    assert not np.array_equal(imread(tmp_path / "after_1.png"), imread(tmp_path / f"after_{move}.png"))
    for artist in fresh._lines(move):  # the same artists drawn the ordinary way (depth-sorted)
        fresh.ax.add_line(artist)
    fresh.fig.savefig(tmp_path / "full.png", dpi=figures.DPI)
    blit, full = imread(tmp_path / "fresh.png")[..., :3], imread(tmp_path / "full.png")[..., :3]
    assert blit.shape == full.shape
    differs = np.abs(blit - full).max(axis=2) > 0.1
    assert differs.mean() < 0.005  # where lines cross in another depth order


def test_measured_vs_planned_shows_a_tension_the_cell_did_not_reach(robot, experiment_1, bags):
    steps = list(experiment_1.steps)
    k = 3
    steps[k] = dataclasses.replace(
        steps[k], tensions=tuple(f + (25.0 if j == 0 else 0.0) for j, f in enumerate(steps[k].tensions))
    )
    bag = record_run(bags / "off", robot, new_cell(robot), experiment_1, published=steps)
    payload = json_report(bag, bags / "off_report")
    diffs = [s["tension_difference"] for s in payload["steps"]]
    assert diffs[k] == pytest.approx(25.0, rel=1e-6)
    assert max(d for i, d in enumerate(diffs) if i != k) < 1e-6


def test_report_without_a_plan_says_so_and_shows_the_winch_tensions(robot, experiment_1, bags):
    bag = record_run(bags / "idle", robot, new_cell(robot), experiment_1, with_plan=False)
    out = bags / "idle_report"
    payload = json_report(bag, out)
    page = page_of(out)
    assert page.severity == "problem" and "No reconfiguration plan" in page.verdict
    assert payload["step_images"] == [] and page.rows == []
    assert "tensions.png" in page.images and distinct_colours(out / "tensions.png") > 50


def test_report_of_a_refused_execution_says_so(robot, experiment_1, bags):
    wrong = [dataclasses.replace(experiment_1.steps[0], configuration=cfg.canonical(C_FIN))]
    bag = record_run(bags / "refused", robot, new_cell(robot), experiment_1, steps=wrong + list(experiment_1.steps[1:]))
    out = bags / "refused_report"
    payload = json_report(bag, out)
    page = page_of(out)
    assert page.severity == "problem" and "REFUSED" in page.verdict
    assert cfg.format_cables(cfg.canonical(C_INIT)) in page.verdict  # the cell's reason
    assert len(page.rows) == len(experiment_1.steps) and all(r[-1] == "not executed" for r in page.rows)
    assert len(payload["step_images"]) == len(experiment_1.steps)


def test_report_of_a_cable_break_says_the_execution_stopped(robot, experiment_1, bags):
    bag = record_run(bags / "break", robot, new_cell(robot), experiment_1, cable_break=(40, 1))  # in the move
    out = bags / "break_report"
    payload = json_report(bag, out)
    page = page_of(out)
    move = next(i for i, s in enumerate(experiment_1.steps) if s.action == "move")
    assert page.severity == "problem" and "stopped (fault)" in page.verdict and "cable-break on winch 1" in page.verdict
    assert f"after {move - 1} of" in page.verdict
    assert [r[-1] == "not executed" for r in page.rows] == [i >= move for i in range(len(experiment_1.steps))]
    assert "pose_error.png" in payload["images"] and "tensions.png" in payload["images"]


def test_bad_arguments_name_the_argument_without_a_traceback(recorded, bags, tmp_path):
    def error(bag, out, *extra):
        code, stdout, stderr = report(bag, out, *extra)
        assert code == 2 and "Traceback" not in stderr and stdout == "", stderr
        return stderr

    missing = tmp_path / "nope"
    assert "DIR" in error(missing, tmp_path / "o1") and str(missing) in error(missing, tmp_path / "o1")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert "DIR: " in error(a_file, tmp_path / "o2") and "not a directory" in error(a_file, tmp_path / "o2")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no metadata.yaml" in error(empty, tmp_path / "o3")
    (empty / "metadata.yaml").write_text("hello: 1\n")
    assert "not a rosbag2 bag" in error(empty, tmp_path / "o4")
    broken = tmp_path / "broken"
    shutil.copytree(recorded, broken)
    [name] = yaml.safe_load((broken / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
        "relative_file_paths"
    ]
    (broken / name).write_bytes(b"not an mcap file at all")
    assert "cannot be read as a ROS 2 MCAP file" in error(broken, tmp_path / "o5")
    bad_robot = BagWriter(typestore(), DT)
    bad_robot.robot_description(0, "name: r\ncables: {force_min: 5}\n")
    assert names.absolute(names.ROBOT_DESCRIPTION) in error(bad_robot.write(tmp_path / "bad_robot"), tmp_path / "o6")
    assert "--output: " in error(recorded, a_file) and "not a directory" in error(recorded, a_file)
    assert "--output: " in error(recorded, a_file / "sub") and "cannot write" in error(recorded, a_file / "sub")
    assert not (tmp_path / "o1").exists()  # nothing written for a bad bag


def test_an_existing_report_is_replaced_only_with_force(recorded, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "step_99.png").write_bytes(b"stale")
    code, _, stderr = report(recorded, out)
    assert code == 2 and "--output: " in stderr and "--force" in stderr
    payload = json_report(recorded, out, "--force")
    assert (out / "notes.txt").read_text() == "mine" and not (out / "step_99.png").exists()
    assert sorted(p.name for p in out.glob("*.png")) == sorted(payload["images"])


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("chromium not installed (apt-get install chromium); .ci/run installs it")
    return path


def headless(browser: str, profile: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            browser,
            "--headless",
            "--disable-gpu",
            "--no-sandbox",
            f"--user-data-dir={profile}",
            "--virtual-time-budget=10000",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


LOAD_CHECK = """<script>window.addEventListener("load", () => {
  for (const img of document.images)
    img.setAttribute("data-loaded", img.complete && img.naturalWidth > 0 ? "yes" : "no");
  document.body.setAttribute("data-images", document.images.length);
});</script></body>"""


def test_the_page_opens_in_chromium_with_every_image_loaded(recorded_report, tmp_path):
    browser = chromium()
    payload, out = recorded_report
    probe = out / "probe.html"  # the page itself plus a script marking each image, next to the PNGs
    probe.write_text((out / "index.html").read_text().replace("</body>", LOAD_CHECK))
    try:
        dom = headless(browser, tmp_path / "profile", "--dump-dom", probe.as_uri())
    finally:
        probe.unlink()
    assert dom.returncode == 0, dom.stderr
    assert f'data-images="{len(payload["images"])}"' in dom.stdout, dom.stdout[-2000:]
    assert dom.stdout.count('data-loaded="yes"') == len(payload["images"]) and 'data-loaded="no"' not in dom.stdout
    shot = tmp_path / "shot.png"
    run = headless(
        browser,
        tmp_path / "profile",
        "--hide-scrollbars",
        "--window-size=1280,1600",
        f"--screenshot={shot}",
        (out / "index.html").as_uri(),
    )
    assert run.returncode == 0 and shot.exists(), run.stderr
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (1600, 1280)
    assert distinct_colours(shot) > 200  # text, the table, the tension plot: not a blank page
    assert (pixels.min(axis=2) < 0.5).mean() > 0.01  # dark pixels (text, lines) cover some of it


def test_estimate_errors_pair_poses_by_stamp_not_by_receive_time():
    """A platform moving at 0.5 m/s, its estimate received 20 ms late: paired by header stamp the
    error is the estimate's own (here 0), paired by receive time it would be 10 mm."""
    from cdpr_reconfig_ros.report.figures import _estimate_errors
    from cdpr_reconfig_ros.report.run import PoseSeries

    stamps = np.arange(50) * 0.02
    positions = np.column_stack([0.5 * stamps, np.full(50, 2.0), np.full(50, 1.83)])
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (50, 1))
    truth = PoseSeries(stamps + 0.001, stamps, positions, quats)
    late = PoseSeries(stamps + 0.021, stamps, positions, quats)
    dp, dq = _estimate_errors(late, truth)
    assert np.max(dp) < 1e-12 and np.max(dq) < 1e-9
    shifted = PoseSeries(stamps + 0.021, stamps + 0.02, positions, quats)  # a stamp one tick off
    assert np.max(_estimate_errors(shifted, truth)[0][1:-1]) == pytest.approx(0.01, rel=1e-6)
