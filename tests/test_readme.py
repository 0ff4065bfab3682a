"""The README's examples run as written, and its measured figures are the benchmarks' JSON.

The examples name user files (``photo.jpg``, ``bunny.ply``, ``scan_cost.npy``); the test makes
small ones under those
names in a temporary folder and runs every ``bash`` line starting with ``eikgeo`` and every
``python`` block of the "Your own data" section there, in order (later blocks use the names of
earlier ones, as a reader would).
"""

import os
import re
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import meshgeo
from tests.conftest import REPO_ROOT
from validation.bench import tables

README = (REPO_ROOT / "README.md").read_text(encoding="utf-8")


def _section(title):
    start = README.index(f"## {title}")
    end = README.find("\n## ", start + 1)
    return README[start:end if end > 0 else None]


def _blocks(text):
    return re.findall(r"```(\w+)\n(.*?)```", text, flags=re.S)


def test_readme_bench_block_is_generated_from_the_json():
    assert tables.readme_block(README) == tables.tables()


def test_readme_first_screen_has_the_two_commands_and_is_short():
    first = README[:README.index("## What the report answers")]
    # the first screen (what it is, the two commands, their times) fits a terminal or two; the
    # whole README stays a page a user scrolls, the benchmark tables included
    assert len(first.splitlines()) < 60
    assert len(README.splitlines()) < 320
    assert "python3 -m venv .venv" in first
    assert "eikgeo report --out" in first and "bash .ci/run" in first


def _make_user_files(folder):
    rows, cols = np.mgrid[0:240, 0:260]
    inside = ((rows - 115) / 70.0) ** 2 + ((cols - 130) / 80.0) ** 2 < 1
    rng = np.random.default_rng(0)
    grey = np.where(inside, 60, 200) + rng.normal(0, 8, inside.shape)
    rgb = np.repeat(np.clip(grey, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
    Image.fromarray(rgb).save(folder / "photo.jpg", quality=95)
    v, f = meshgeo.icosphere(3)
    meshgeo.write_mesh(folder / "bunny.ply", v * np.array([1.0, 0.8, 0.6]), f)
    cost = np.ones((60, 64, 64))
    cost[30, :, :40] = np.inf                          # a wall with a gap the path must go round
    np.save(folder / "scan_cost.npy", cost)
    i = np.arange(400) + 0.5                           # a scan: 400 points on a sphere
    polar, azimuth = np.arccos(1 - 2 * i / 400), np.pi * (1 + 5 ** 0.5) * i
    scan = np.c_[np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)]
    np.savetxt(folder / "scan.xyz", np.c_[scan, scan], header="X Y Z Nx Ny Nz", comments="//")
    v, f = meshgeo.icosphere(2)                         # a fin: a third face on one edge
    meshgeo.write_mesh(folder / "fin.ply", np.vstack([v, 0.7 * (v[f[0, 0]] + v[f[0, 1]])]),
                       np.vstack([f, [f[0, 0], f[0, 1], len(v)]]))


@pytest.mark.slow
def test_readme_user_data_examples_run_as_written(tmp_path):
    _make_user_files(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT), MPLBACKEND="Agg",
               EIKGEO_CACHE=str(tmp_path / "cache"))
    namespace = {}
    commands = 0
    for language, body in _blocks(_section("Your own data")):
        if language == "bash":
            for line in body.splitlines():
                if not line.startswith("eikgeo "):
                    continue
                argv = [sys.executable, "-m", "eikgeo", *line.split()[1:], "--no-progress"]
                done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True,
                                      timeout=600)
                assert done.returncode == 0, (line, done.stderr[-2000:])
                commands += 1
        elif language == "python":
            cwd = os.getcwd()
            os.chdir(tmp_path)
            try:
                exec(compile(body, "README.md", "exec"), namespace)
            finally:
                os.chdir(cwd)
    assert commands == 5
    # the outputs the README's comments promise
    mask = np.asarray(Image.open(tmp_path / "seg" / "segment" / "photo_mask.png"))
    assert mask.shape == (240, 260) and set(np.unique(mask)) <= {0, 255}
    assert (tmp_path / "seg" / "segment" / "photo_contour.csv").is_file()
    fps = np.loadtxt(tmp_path / "fps" / "fps" / "bunny_fps.txt", dtype=int)
    assert len(fps) == 500 and len(set(fps.tolist())) == 500
    spectrum = np.load(tmp_path / "spec" / "spectral" / "bunny_spectrum.npz")
    assert spectrum["evals"].shape == (100,)
    assert (tmp_path / "spec" / "spectral" / "bunny_fields.ply").is_file()
    assert namespace["samples"].shape == (500,) and namespace["hks"].shape[1] == 10
    rows = (tmp_path / "scan" / "spectral" / "scan_spectrum.csv").read_text().splitlines()
    assert len(rows) == 21 and rows[1].endswith("point-cloud Laplacian (robust, on the local "
                                                "tangent triangulations)")
    assert len(np.loadtxt(tmp_path / "fin" / "fps" / "fin_fps.txt")) == 50
    assert namespace["evals"].shape == (20,) and namespace["d"].shape == (400,)
    assert namespace["T"].shape == (500, 800)
    line = namespace["centre_line"]
    assert namespace["T3"].shape == (60, 64, 64) and line.shape[1] == 3
    assert np.allclose(line[0], (59, 50, 50)) and np.allclose(line[-1], (0, 10, 10), atol=1.0)
    crossing = line[np.abs(line[:, 0] - 30) < 0.5]
    assert len(crossing) and (crossing[:, 2] >= 39.5).all()    # through the gap, not the wall
