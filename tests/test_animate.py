"""flexbeam animate: the drawn beam follows the modal coordinates; GIF frame count; overlays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexbeam
from flexbeam.reports.animate import animate_runs, build_animation
from flexbeam.cli import main
from flexbeam.errors import OptionError
from flexbeam.io import read_csv

PIL = pytest.importorskip("PIL.Image")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    a, b = d / "F.csv", d / "Sz.csv"
    for model, out in (("F", a), ("Sz", b)):
        args = ["simulate", "spinup", "--model", model, "--n-bending", "3", "--set", "fac=1.2",
                "--set", "t_end=24", "--set", "dt_out=0.5", "--method", "DOP853",
                "--backend", "numpy", "--out", str(out), "-q", "--no-progress"]
        if model == "F":
            args += ["--n-axial", "1"]
        assert main(args) == 0
    return a, b


def test_drawn_shape_is_the_models_from_the_csv(runs):
    a, b = runs
    fig, info = build_animation([a, b], speed=2.0, fps=1.0, n_points=21)
    times = info["times"]
    np.testing.assert_allclose(times, np.arange(0.0, 24.0 + 1e-9, 2.0))
    for path, run, line in zip(runs, info["runs"], info["lines"]):
        data = read_csv(path)
        model = flexbeam.load_model(effects=data.meta["effects"], n_axial=data.meta["n_axial"] or None,
                                    n_bending=data.meta["n_bending"])
        P = model.points(np.linspace(-100.0, 100.0, 21))
        coords = ["xc", "yc", "theta"] + model.coordinate_names()[3:]
        for k in (0, 7, 12):  # frame times are sample times (every 4th row)
            info["update"](k)
            i = int(np.flatnonzero(np.isclose(data["t"], times[k]))[0])
            nu = np.array([data[c][i] for c in coords])
            x, y = line.get_data()
            np.testing.assert_allclose(np.column_stack([x, y]), model.point_positions(nu, P),
                                       rtol=0, atol=1e-9)
            # independently: the ends and the midpoint are the CSV's xl..yr columns
            for j, nm in ((0, "l"), (10, "m"), (20, "r")):
                np.testing.assert_allclose([x[j], y[j]], [data["x" + nm][i], data["y" + nm][i]],
                                           atol=1e-6)
    # Sz above the critical rate bends a lot by t = 24 s, F stays nearly straight
    info["update"](12)
    def bow(line):
        x, y = line.get_data()
        xy = np.column_stack([x, y])
        chord = xy[-1] - xy[0]
        nrm = np.array([-chord[1], chord[0]]) / np.hypot(*chord)
        return float(np.abs((xy - xy[0]) @ nrm).max())
    bF, bSz = bow(info["lines"][0]), bow(info["lines"][1])
    assert bSz > 1.0 and bF < 0.1 * bSz, (bF, bSz)
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_exaggeration_scales_the_deflection_only(runs):
    a, _ = runs
    fig1, i1 = build_animation([a], speed=4.0, fps=1.0, n_points=21)
    fig10, i10 = build_animation([a], speed=4.0, fps=1.0, n_points=21, exaggerate=10.0)
    for info in (i1, i10):
        info["update"](6)
    run = i1["runs"][0]
    nu = run.coordinates(i1["times"][6])
    nu10 = nu.copy()
    nu10[3:] *= 10.0
    x, y = i10["lines"][0].get_data()
    np.testing.assert_allclose(np.column_stack([x, y]), run.model.point_positions(nu10, run.points),
                               atol=1e-9)
    x1, y1 = i1["lines"][0].get_data()
    assert not np.allclose(np.column_stack([x, y]), np.column_stack([x1, y1]), atol=1e-3)
    assert "×10" in fig10.axes[0].get_title()
    import matplotlib.pyplot as plt
    plt.close(fig1)
    plt.close(fig10)


def test_gif_has_the_expected_frames(runs, tmp_path, capsys):
    a, b = runs
    out = tmp_path / "sub" / "spin.gif"
    rc = main(["animate", str(a), str(b), "--out", str(out), "--speed", "4", "--fps", "2",
               "--follow", "centroid", "--exaggerate", "5"])
    assert rc == 0, capsys.readouterr().err
    with PIL.open(out) as im:
        assert im.n_frames == 13  # t = 0, 2, ..., 24 s
    assert "13 frames" in capsys.readouterr().err
    assert not list(out.parent.glob(".*"))  # written atomically, no temporary left


def test_bad_animation_requests(runs, tmp_path, capsys):
    a, _ = runs
    assert main(["animate", str(a), "--out", str(tmp_path / "x.png")]) == 2
    assert "ending in .gif or .mp4" in capsys.readouterr().err
    with pytest.raises(OptionError, match="raise --speed"):
        build_animation([a], speed=1e-4, fps=20.0)
    if Path("/proc").is_dir():  # checked before drawing, a clear message
        assert main(["animate", str(a), "--out", "/proc/x.gif"]) == 2
        assert "does not accept new files" in capsys.readouterr().err
    lone = tmp_path / "lone.csv"
    lone.write_text(a.read_text())
    with pytest.raises(OptionError, match="no metadata"):
        build_animation([lone])
    from matplotlib import animation
    if not animation.writers.is_available("ffmpeg"):
        assert main(["animate", str(a), "--out", str(tmp_path / "x.mp4")]) == 2
        assert "MP4 needs ffmpeg" in capsys.readouterr().err
