"""``cdrm-cosim animate`` and ``pose_strip``: for each family a short shipped run is animated;
the GIF has the frames asked for (read back with Pillow), and a frame's cable colour, pose and
reference ghost match the recorded results read independently from results.csv (the frame's
row found by its time stamp, the colour by viridis over the recorded tension range, the pose
through the model's kinematics); the fast (blitted) frames equal full renders; bad input is a
one-line error with exit code 2."""

import matplotlib

matplotlib.use("Agg")

import json  # noqa: E402
import shutil  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402
from PIL import Image  # noqa: E402

from cdrm_cosim import api, cli  # noqa: E402

from cdrm_cosim.reporting import animation
from cdrm_cosim.errors import UsageError  # noqa: E402
from cdrm_cosim.family import load_model  # noqa: E402

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

#: family: (experiment, duration s, the plant animated, its pose port, robot); not always the first loop's plant
CASES = {
    "cdrm": ("cdrm8_adaptive_vs_pid.toml", 0.3, "pid", "q", "cdrm8"),
    "kntu": ("kntu_x_motion.toml", 0.3, "kinematic", "pose", "kntu_true"),
    "lcdr": ("lcdr_circle.toml", 0.2, "smc", "position", "lcdr"),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("animate")
    done = {}
    for family, (experiment, duration, *_rest) in CASES.items():
        # in this process, by the Python tick loop: the animation reads results.csv only, and a
        # cold cache would compile each experiment's tick loop for it (tens of seconds in all)
        run = api.run(EXPERIMENTS / experiment, set={"experiment.duration": duration, "experiment.compiled_loop": False},
                      out=root / family, jobs=1)
        assert run.status == "complete"
        done[family] = run.path
    return done


def columns(table, signal):
    return [c for c in table.columns if c.startswith(signal + "[")]


def nearest(table, t):
    i = int(np.argmin(np.abs(table["time"].to_numpy() - t)))
    assert abs(table["time"].iloc[i] - t) < 5e-4  # the stamp's 3 decimals
    return i


@pytest.mark.parametrize("family", CASES)
def test_animation_frames_colours_poses_and_ghost(runs, family, tmp_path, capsys):
    _experiment, _duration, plant, port, robot = CASES[family]
    run_dir, gif = runs[family], tmp_path / "robot.gif"
    assert cli.main(["animate", str(run_dir), "--plant", plant, "--fps", "10", "--duration", "1.2", "--out", str(gif)]) == 0
    assert str(gif) in capsys.readouterr().out
    with Image.open(gif) as image:
        assert image.n_frames == 12 and image.info["duration"] == 100  # round(1.2 s × 10 fps), 1/10 s each

    table = pd.read_csv(run_dir / "results.csv")
    tension_columns = columns(table, f"{plant}.cable_tension")
    recorded = table[tension_columns].to_numpy()
    low, high = np.nanmin(recorded), np.nanmax(recorded)
    cable = int(np.argmax(np.ptp(recorded, axis=0)))  # the cable whose tension varies most
    model = load_model(robot)

    motion = animation.load_motion(run_dir, plant)
    rows, fps = animation.frame_rows(motion, 10, 1.2)
    sketch = animation.Sketcher(motion, rows_for_limits=rows)
    wanted_times = np.linspace(table["time"].iloc[0], table["time"].iloc[-1], 12)
    for k in (3, 7, 11):
        ax = sketch.frame(int(rows[k]))
        i = nearest(table, float(sketch.stamp.get_text().split()[2]))
        assert i == nearest(table, table["time"].iloc[int(np.argmin(np.abs(table["time"] - wanted_times[k])))])
        # the cable's colour: viridis at the recorded tension within the recorded range
        line = next(line for line in ax.lines if line.get_gid() == f"cable {cable + 1}")
        expected = colormaps["viridis"]((recorded[i, cable] - low) / (high - low))
        np.testing.assert_allclose(to_rgba(line.get_color()), expected, atol=1e-6)
        np.testing.assert_allclose(to_rgba(line.get_color()), sketch.colorbar.mappable.to_rgba(recorded[i, cable]), atol=1e-6)
        # the pose and the reference ghost at that row
        pose = table[columns(table, f"{plant}.{port}")].to_numpy()[i]
        reference = table[columns(table, "reference.q")].to_numpy()[i]
        ghost = next(line for line in ax.lines if line.get_label() == "reference")
        assert ghost.get_alpha() < 1
        if family == "cdrm":
            links = next(line for line in ax.lines if line.get_label() == "links")
            np.testing.assert_allclose(np.array(links.get_data_3d())[:, -1], model.forward_kinematics(pose)[:3, 3], atol=1e-9)
            np.testing.assert_allclose(np.array(ghost.get_data_3d())[:, -1], model.forward_kinematics(reference)[:3, 3],
                                       atol=1e-9)
        elif family == "kntu":
            centre = next(line for line in ax.lines if line.get_label() == "centre")
            np.testing.assert_allclose(np.ravel(centre.get_data()), pose[:2], atol=1e-12)
            outline = np.array(ghost.get_data()).T[:-1]
            np.testing.assert_allclose(np.sort(outline, axis=0), np.sort(model.attachment_points(reference), axis=0),
                                       atol=1e-12)
        else:
            first = next(line for line in ax.lines if line.get_gid() == "cable 1")
            np.testing.assert_allclose(np.array(first.get_data_3d())[:, 1], pose + model.attachments[0], atol=1e-12)
            outline = np.array(ghost.get_data_3d()).T[:-1]
            np.testing.assert_allclose(np.sort(outline, axis=0), np.sort(reference + model.attachments, axis=0), atol=1e-12)
        # what the GIF holds: the fast render equals a full one
        sketch.render()
        fast = np.asarray(sketch.figure.canvas.buffer_rgba()).copy()
        sketch.figure.canvas.draw()
        assert np.array_equal(fast, np.asarray(sketch.figure.canvas.buffer_rgba()))


def test_fewer_rows_than_frames_and_the_default_output(runs, capsys):
    run_dir = runs["cdrm"]  # 0.3 s recorded at 100 Hz: 31 rows
    assert cli.main(["animate", str(run_dir), "--fps", "30", "--duration", "2"]) == 0
    assert "31 frames" in capsys.readouterr().out
    with Image.open(run_dir / "animation.gif") as image:
        assert image.n_frames == 31  # one per row, not 60
        assert abs(image.info["duration"] - 1000 / (31 / 2)) < 10  # the lower rate (GIF delays in 1/100 s)


def test_pose_strip(runs, tmp_path):
    out = animation.pose_strip(runs["kntu"], "pd", None, tmp_path / "strip.png")
    with Image.open(out) as image:
        width, height = image.size
    assert out == tmp_path / "strip.png" and width > 4 * height  # five panels side by side
    with pytest.raises(UsageError, match="outside the recorded span"):
        animation.pose_strip(runs["kntu"], "pd", [0.0, 5.0], tmp_path / "late.png")


def _tight_pair(figure, tmp_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``figure`` saved by savefig(bbox_inches="tight") and by animation.save_tight, read back."""
    figure.savefig(tmp_path / "savefig.png", format="png", dpi=figure.dpi, bbox_inches="tight")
    with open(tmp_path / "single.png", "wb") as file:
        animation.save_tight(figure, file)
    return tuple(np.asarray(Image.open(tmp_path / name).convert("RGBA")).astype(int)
                 for name in ("savefig.png", "single.png"))


def _off(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels more than 32 levels apart, at the best alignment within a pixel."""
    best = 1.0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            x, y = a[max(dy, 0):, max(dx, 0):], b[max(-dy, 0):, max(-dx, 0):]
            h, w = min(x.shape[0], y.shape[0]), min(x.shape[1], y.shape[1])
            best = min(best, float((np.abs(x[:h, :w] - y[:h, :w]).max(axis=-1) > 32).mean()))
    return best


@pytest.mark.parametrize("family", ["cdrm", "kntu"])
def test_the_single_draw_tight_save_is_savefigs_image(runs, tmp_path, family):
    motion = animation.load_motion(runs[family], CASES[family][2])
    rows = [motion.row_at(t) for t in np.linspace(motion.time[0], motion.time[-1], 5)]
    sketch = animation.Sketcher(motion, panels=5, dpi=100, rows_for_limits=rows)
    for panel, row in enumerate(rows):
        sketch.draw(row, panel, title=f"t = {motion.time[row]:.2f} s")
    reference, single = _tight_pair(sketch.figure, tmp_path)
    assert abs(reference.shape[0] - single.shape[0]) <= 1 and abs(reference.shape[1] - single.shape[1]) <= 1
    assert _off(reference, single) < 0.002  # anti-aliasing a fraction of a pixel apart, nothing else


def test_content_beyond_the_edge_is_saved_as_savefig_saves_it(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(3, 2), dpi=50)
    FigureCanvasAgg(figure)
    figure.add_subplot().plot([0, 1], [1, 0])
    figure.text(0.9, 0.5, "reaches beyond the right edge")
    reference, single = _tight_pair(figure, tmp_path)
    assert reference.shape[1] > 150 and np.array_equal(reference, single)


def test_bad_input_is_one_line_exit_2(runs, tmp_path, capsys):
    no_pose = tmp_path / "no_pose"
    shutil.copytree(runs["lcdr"], no_pose)
    table = pd.read_csv(no_pose / "results.csv")
    table = table.drop(columns=[c for c in table.columns if c.startswith("smc.position")])
    table.to_csv(no_pose / "results.csv", index=False)
    metadata = json.loads((no_pose / "run.json").read_text())  # run.json's columns as the file's (else refused)
    metadata["columns"] = list(table.columns)
    (no_pose / "run.json").write_text(json.dumps(metadata))
    (tmp_path / "empty").mkdir()
    run_dir = str(runs["kntu"])
    cases = [
        ([str(tmp_path / "missing")], "not a run directory"),
        ([str(tmp_path / "empty")], "not a run directory"),
        ([run_dir, "--plant", "nosuch"], "not a plant of"),
        ([str(no_pose), "--plant", "smc"], "no pose columns of plant 'smc'"),
        ([run_dir, "--fps", "0"], "--fps"),
        ([run_dir, "--fps", "-3"], "--fps"),
        ([run_dir, "--fps", "abc"], "--fps"),
        ([run_dir, "--fps", "nan"], "--fps"),
        ([run_dir, "--duration", "0"], "--duration"),
        ([run_dir, "--out", str(tmp_path / "robot.png")], ".gif or .mp4"),
    ]
    for argv, message in cases:
        out = [] if "--out" in argv else ["--out", str(tmp_path / "x.gif")]
        assert cli.main(["animate", *argv, *out]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, (argv, err)
    assert not list(tmp_path.glob("*.gif")) and not list(tmp_path.glob("*.mp4"))
    assert cli.main(["animate", run_dir, "--plant", "nosuch"]) == 2
    assert "(its plants: dynamic, kinematic, pd)" in capsys.readouterr().err


def test_an_mp4_decodes_to_the_frames_of_the_gif(runs, tmp_path, capsys):
    """The MP4 (ffmpeg, or the one imageio-ffmpeg ships) read back by ffmpeg's decoder: the
    frames asked for, at the GIF's size, in order: each is nearer to the GIF's frame of the
    same time than to any other (H.264 in yuv420p against a 256-colour palette: ~1.5 levels
    apart on average; consecutive frames of the motion differ by more)."""
    import imageio_ffmpeg

    run_dir = runs["kntu"]
    mp4, gif = tmp_path / "robot.mp4", tmp_path / "robot.gif"
    for out in (mp4, gif):
        assert cli.main(["animate", str(run_dir), "--fps", "10", "--duration", "0.8", "--out", str(out)]) == 0
    capsys.readouterr()
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]
    with Image.open(gif) as image:
        assert len(frames) == image.n_frames == 8 and (width, height) == image.size
        expected = []
        for k in range(image.n_frames):
            image.seek(k)
            expected.append(np.asarray(image.convert("RGB"), dtype=float))
    for k, frame in enumerate(frames):
        distance = [np.abs(frame - e).mean() for e in expected]
        assert int(np.argmin(distance)) == k and distance[k] < 3.0, (k, distance)


def test_without_ffmpeg_an_mp4_is_refused_in_one_line(runs, tmp_path, capsys, monkeypatch):
    import sys

    import matplotlib

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # not installed
    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", str(tmp_path / "no-ffmpeg"))  # none on PATH
    assert cli.main(["animate", str(runs["kntu"]), "--out", str(tmp_path / "robot.mp4")]) == 2
    err = capsys.readouterr().err
    assert "needs ffmpeg" in err and err.count("\n") == 1
    assert not list(tmp_path.glob("*.mp4"))
