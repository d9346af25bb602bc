"""Batch baking (`bake normal` / `bake mesh` with several inputs, folders, globs), through the CLI.

A batch writes OUTDIR/<stem>_normal.png (or OUTDIR/<stem>.glb) for every good input, lists each
bad one (on stderr, and with its message in --json), leaves no partial output, and exits 2 when
any input was bad; name collisions refuse the whole batch before any work.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool
from PIL import Image

from bumptool.preprocess import batch, normalmap, pngwrite


def bumptool(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return run_bumptool(args, cwd=cwd, timeout=120)


def height_png(path: Path, seed: int, size: int = 40) -> np.ndarray:
    """A random 16-bit height PNG at ``path``; returns the heights as bake normal reads them."""
    codes = np.random.default_rng(seed).integers(0, 65536, (size, size + seed), dtype=np.uint16)
    pngwrite.write_png(path, codes)
    return codes.astype(np.float32) / np.float32(65535)


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_folder_with_good_and_bad_files(tmp_path):
    maps = tmp_path / "maps"
    maps.mkdir()
    heights = {name: height_png(maps / f"{name}.png", seed) for seed, name in enumerate(("a", "b", "c"))}
    (maps / "notes.png").write_text("not an image\n")
    (maps / "empty.tif").write_bytes(b"")
    (maps / "readme.txt").write_text("ignored: not an image suffix\n")
    out = tmp_path / "normals"
    result = bumptool("bake", "normal", str(maps), "-o", str(out), "--strength", "3", "--json")
    assert result.returncode == 2, result.stderr
    report = json.loads(result.stdout)
    assert (report["inputs"], report["written"], report["failed"]) == (5, 3, 2)
    errors = {Path(e["input"]).name: e for e in report["errors"]}
    assert set(errors) == {"notes.png", "empty.tif"}
    assert "is not an image file" in errors["notes.png"]["error"]
    assert "is empty (0 bytes)" in errors["empty.tif"]["error"]
    assert all(e["exit_code"] == 2 and str(maps) in e["error"] for e in errors.values())
    # the good ones are written with the values bake normal gives each alone; nothing else is there
    assert listing(out) == ["a_normal.png", "b_normal.png", "c_normal.png"]
    for name, height in heights.items():
        expected = normalmap.encode_normal(normalmap.height_to_normal(height, strength=3.0))
        assert np.array_equal(np.asarray(Image.open(out / f"{name}_normal.png")), expected)
    assert result.stderr == ""  # --json: no bar, no lines; the errors are in the JSON


def test_errors_and_summary_without_json(tmp_path):
    height_png(tmp_path / "good.png", 1)
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    out = tmp_path / "out"
    result = bumptool("bake", "normal", str(tmp_path / "good.png"), str(tmp_path / "bad.png"),
                      "-o", str(out))
    assert assert_refused(result).startswith(f"error: {tmp_path / 'bad.png'}: ")  # the good one is baked
    assert result.stdout.strip().startswith(f"baked 1 of 2 normal maps into {out} in ")
    assert result.stdout.strip().endswith("; 1 failed")
    assert listing(out) == ["good_normal.png"]


def test_glob(tmp_path):
    for seed, name in enumerate(("rock_height", "sand_height", "rock_albedo")):
        height_png(tmp_path / f"{name}.png", seed)
    result = bumptool("bake", "normal", "*_height.png", "-o", "out", "--json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert [Path(r["input"]).name for r in json.loads(result.stdout)["results"]] == [
        "rock_height.png", "sand_height.png"]
    assert listing(tmp_path / "out") == ["rock_height_normal.png", "sand_height_normal.png"]
    missing = bumptool("bake", "normal", "*.exr", "-o", "out2", cwd=tmp_path)
    assert missing.returncode == 2 and missing.stderr.strip() == "error: *.exr: the pattern matches no file"


def test_name_collision_refused_before_any_work(tmp_path):
    height_png(tmp_path / "bricks.png", 0)
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(tmp_path / "bricks.tif")
    out = tmp_path / "out"
    result = bumptool("bake", "normal", str(tmp_path / "bricks.png"), str(tmp_path / "bricks.tif"),
                      "-o", str(out))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"error: {out / 'bricks_normal.png'}: both {tmp_path / 'bricks.png'} and "
        f"{tmp_path / 'bricks.tif'} would be written here; rename one or bake them in separate runs"]
    assert not out.exists()


def test_an_output_that_is_an_input_is_refused(tmp_path):
    height_png(tmp_path / "a.png", 0)
    height_png(tmp_path / "a_normal.png", 1)
    before = (tmp_path / "a_normal.png").read_bytes()
    result = bumptool("bake", "normal", str(tmp_path), "-o", str(tmp_path), "--force")
    assert result.returncode == 2
    assert "is an input of this batch" in result.stderr and len(result.stderr.splitlines()) == 1
    assert (tmp_path / "a_normal.png").read_bytes() == before
    assert listing(tmp_path) == ["a.png", "a_normal.png"]


def test_jobs_1_and_2_give_identical_bytes(tmp_path):
    for seed in range(4):
        height_png(tmp_path / f"m{seed}.png", seed, size=300)
    outputs = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"out{jobs}"
        result = bumptool("bake", "normal", *(str(tmp_path / f"m{s}.png") for s in range(4)),
                          "-o", str(out), "--jobs", jobs, "--bits", "16", "--filter", "sobel")
        assert result.returncode == 0, result.stderr
        outputs[jobs] = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(outputs["1"]) == 4 and outputs["1"] == outputs["2"]


def test_one_input_into_an_existing_folder(tmp_path):
    height_png(tmp_path / "h.png", 0)
    (tmp_path / "out").mkdir()
    result = bumptool("bake", "normal", str(tmp_path / "h.png"), "-o", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert listing(tmp_path / "out") == ["h_normal.png"]
    again = bumptool("bake", "normal", str(tmp_path / "h.png"), "-o", str(tmp_path / "out"), "--json")
    assert again.returncode == 2
    assert "already exists (use --force to overwrite)" in json.loads(again.stdout)["errors"][0]["error"]


QUAD_OBJ = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
f 1/1 2/2 3/3 4/4
"""


def test_mesh_batch(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    (models / "quad.obj").write_text(QUAD_OBJ)
    (models / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    (models / "broken.glb").write_text("not a glb")
    out = tmp_path / "glb"
    result = bumptool("bake", "mesh", str(models), "-o", str(out), "--json", "--jobs", "2")
    assert result.returncode == 2, result.stderr
    report = json.loads(result.stdout)
    assert [e["input"] for e in report["errors"]] == [str(models / "broken.glb")]
    assert "is not a GLB file" in report["errors"][0]["error"]
    faces = {Path(r["input"]).name: r["report"]["faces"] for r in report["results"] if r["ok"]}
    assert faces == {"quad.obj": 2, "tri.obj": 1}
    assert listing(out) == ["quad.glb", "tri.glb"]


def test_exit_code_folds_failures():
    assert batch.exit_code([{"ok": True}]) == 0
    assert batch.exit_code([{"ok": True}, {"ok": False, "exit_code": 2}]) == 2
    assert batch.exit_code([{"ok": False, "exit_code": 2}, {"ok": False, "exit_code": 1}]) == 1
    assert batch.worker_threads(2, cores=2) == 1 and batch.worker_threads(1, cores=4) == 4


def test_sigterm_stops_the_workers_and_leaves_no_partial_file(tmp_path):
    """SIGTERM once the first output exists: exit 143, the interrupted line names what was
    finished, every output there is complete, no temporary file is left, no worker lives on."""
    import signal
    import time

    maps = tmp_path / "maps"
    maps.mkdir()
    rng = np.random.default_rng(0)
    for index in range(24):  # white noise: slow to encode, so most are unfinished at the signal
        pngwrite.write_png(maps / f"n{index:02d}.png", rng.integers(0, 65536, (1024, 1024), dtype=np.uint16))
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "bumptool", "bake", "normal", str(maps), "-o", str(out),
                                "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if out.is_dir() and any(not p.name.startswith(".") for p in out.iterdir()):
            break
        time.sleep(0.01)
    children = [int(pid) for pid in Path(f"/proc/{process.pid}/task/{process.pid}/children").read_text().split()]
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    if process.returncode == 0:
        pytest.skip("the batch finished before the signal arrived")
    assert process.returncode == 143, stderr
    assert stderr.startswith("interrupted; nothing more written (finished before: "), stderr
    written = list(out.iterdir())
    assert written and not [p for p in written if p.name.startswith(".")]
    for path in written:  # every output that is there is complete
        assert np.asarray(Image.open(path)).shape == (1024, 1024, 3)
        assert str(path) in stderr
    assert len(written) < 24
    for pid in children:
        assert not Path(f"/proc/{pid}").exists() or "zombie" in Path(f"/proc/{pid}/status").read_text()


def test_a_batch_into_a_file_name_is_refused(tmp_path):
    height_png(tmp_path / "a_height.png", 0)
    result = bumptool("bake", "normal", "*_height.png", "-o", "normal.png", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        "error: normal.png: names a file, but a batch (several inputs, a folder or a glob) writes "
        "into a folder: give -o a folder"]
    assert listing(tmp_path) == ["a_height.png"]
