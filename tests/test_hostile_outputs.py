"""Outputs are never overwritten without asking, signals clean up, odd inputs get a true one-line refusal.

Every case runs the real CLI in a subprocess on files built here: concurrent writers racing onto
one new path, SIGTERM / SIGINT in the middle of a write, stale temporary files, FIFOs, devices
and symlink loops as inputs, and the viewer's own outputs and options.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot
from peak_memory import run_cli_with_peak
from PIL import Image

from bumptool.errors import OutputError
from bumptool.fileio import atomic_output, check_output_path

CLI = [sys.executable, "-m", "bumptool"]


def no_display_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def refused(args: list[str], cwd: Path, problem: str, env: dict | None = None) -> str:
    """Run the CLI, expect exit 2 with one ``error:`` line holding ``problem`` and the folder unchanged."""
    before = snapshot(cwd)
    result = run_bumptool(args, cwd=cwd, timeout=60, env=env or no_display_env())
    return assert_refused(result, problem, unchanged=before)


def height_png(path: Path, size: int, bits: int = 8, seed: int = 0) -> Path:
    """Random noise (it compresses badly, so writing its normal map takes a while)."""
    rng = np.random.default_rng(seed)
    top = 255 if bits == 8 else 65535
    data = (rng.random((size, size)) * top).astype(np.uint8 if bits == 8 else np.uint16)
    Image.fromarray(data).save(path)
    return path


def parts(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


# ------------------------------------------------------------------ nothing is overwritten


def test_atomic_output_does_not_replace_a_file_that_appeared_meanwhile(tmp_path):
    target = tmp_path / "out.png"
    check_output_path(target, [], force=False)  # new and not forced: created exclusively
    with pytest.raises(OutputError, match="already exists"):
        with atomic_output(target) as tmp:
            tmp.write_bytes(b"ours")
            target.write_bytes(b"theirs")  # another process got there first
    assert target.read_bytes() == b"theirs"
    assert parts(tmp_path) == []
    forced = tmp_path / "forced.png"
    check_output_path(forced, [], force=True)
    with atomic_output(forced) as tmp:
        tmp.write_bytes(b"ours")
        forced.write_bytes(b"theirs")
    assert forced.read_bytes() == b"ours"  # --force: replaced, as asked


def test_exclusive_creation_without_hard_links(tmp_path, monkeypatch):
    """Where the file system has no hard links (FAT, some network mounts: EPERM), the name is
    reserved with O_EXCL and the result renamed onto it; a file already there still wins."""
    import errno

    def no_links(src, dst):
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    target = tmp_path / "out.png"
    with atomic_output(target, exclusive=True) as tmp:
        tmp.write_bytes(b"ours")
    assert target.read_bytes() == b"ours"
    with pytest.raises(OutputError, match="already exists"):
        with atomic_output(target, exclusive=True) as tmp:
            tmp.write_bytes(b"second")
    assert target.read_bytes() == b"ours" and parts(tmp_path) == []


# Each racer imports everything first, then waits for the starting gun, so all four pass the
# "does the output exist?" check before any of them has finished writing.
RACER = """
import os, sys, time
import bumptool.cli, bumptool.preprocess.normalmap, bumptool.preprocess.imageio
open(f"ready-{os.getpid()}", "w").close()
while not os.path.exists("go"):
    time.sleep(0.001)
sys.argv = ["bumptool", "bake", "normal", "h.png", "-o", "out.png", "--blur", "2"]
bumptool.cli.main()
"""


def test_four_concurrent_bakes_onto_one_new_path_exactly_one_wins(tmp_path):
    height_png(tmp_path / "h.png", 1024)
    racers = [
        subprocess.Popen([sys.executable, "-c", RACER], cwd=tmp_path, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("ready-*"))) < 4:  # all four have imported and are waiting
        assert time.monotonic() < deadline and all(p.poll() is None for p in racers), "a racer did not start"
        time.sleep(0.01)
    (tmp_path / "go").touch()
    results = [(p.wait(timeout=120), *p.communicate()) for p in racers]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2, 2, 2], results
    for code, _stdout, stderr in results:
        if code == 2:
            (line,) = stderr.strip().splitlines()
            assert line.startswith("error: out.png: already exists"), line
    lost_at_link = sum("meanwhile" in stderr for _, _, stderr in results)
    print(f"\n{lost_at_link} of 3 losers lost at the final link (the rest at the up-front check)")
    assert lost_at_link >= 1  # the race really happened past the check
    assert Image.open(tmp_path / "out.png").size == (1024, 1024)
    assert parts(tmp_path) == []


# ------------------------------------------------------------------ signals


SWALLOWER = """
import os, signal, sys
from bumptool import interrupts
from bumptool.fileio import atomic_output
interrupts.install()
try:
    with atomic_output(sys.argv[1]) as tmp:
        tmp.write_bytes(b"half")
        try:
            os.kill(os.getpid(), signal.SIGTERM)
        except BaseException:  # a library that swallows everything, as trimesh's loaders do
            pass
        tmp.write_bytes(b"whole")
except interrupts.Interrupted as interrupted:
    sys.exit(interrupted.exit_code)
"""


def test_a_signal_swallowed_by_a_library_still_commits_nothing(tmp_path):
    result = subprocess.run([sys.executable, "-c", SWALLOWER, str(tmp_path / "out.bin")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 143, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no output, no .part


ANOTHER_THREAD = """
import signal, sys, threading, time
from bumptool import interrupts
interrupts.install()
def other():  # the kernel's choice, made here: the SIGINT lands on this thread
    time.sleep(0.2)
    signal.pthread_kill(threading.get_ident(), signal.SIGINT)
    time.sleep(60)
threading.Thread(target=other, daemon=True).start()
start = time.monotonic()
try:
    any(threading.Event().wait(piece) for piece in interrupts.slices(float(sys.argv[1])))
    print("not interrupted")
except interrupts.Interrupted as interrupted:
    print(f"{interrupted.exit_code} after {time.monotonic() - start:.2f} s")
"""


def test_a_signal_on_another_thread_ends_a_sliced_wait_within_a_slice():
    result = subprocess.run([sys.executable, "-c", ANOTHER_THREAD, "20"], capture_output=True, text=True, timeout=60)
    code, after, seconds, _ = result.stdout.split()
    assert (code, after) == ("130", "after"), result.stdout + result.stderr
    assert 0.2 <= float(seconds) < 10  # 0.2 s, plus a slice (0.1 s), plus this machine's load; not 20 s
    quick = subprocess.run([sys.executable, "-c", ANOTHER_THREAD.replace("time.sleep(0.2)", "time.sleep(5)"), "0.3"],
                           capture_output=True, text=True, timeout=60)
    assert quick.stdout == "not interrupted\n", quick.stderr  # and a wait still ends when its time is up


@pytest.fixture(scope="module")
def big_height(tmp_path_factory) -> Path:
    return height_png(tmp_path_factory.mktemp("big") / "h.png", 4096, bits=16)


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_write_cleans_up_and_says_so(tmp_path, big_height, signum, code):
    out = tmp_path / "n.png"
    process = subprocess.Popen(
        CLI + ["bake", "normal", str(big_height), "-o", str(out), "--bits", "16"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.monotonic() + 60
    while not parts(tmp_path) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)
    assert parts(tmp_path), "the bake finished before its temporary file was seen"
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == code, stderr
    assert stderr.strip().splitlines() == ["interrupted; nothing written"]
    assert stdout == ""
    assert os.listdir(tmp_path) == []  # no output, no .part


def grid_obj(path: Path, n: int) -> Path:
    """An n x n vertex height-field grid as OBJ (2 (n-1)^2 triangles, no UVs)."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    positions = np.stack([u.ravel(), v.ravel(), 0.1 * (np.sin(u * 20) * np.cos(v * 17)).ravel()], 1)
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, 1:].ravel(), index[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + 1
    lines = [f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in positions] + [f"f {f[0]} {f[1]} {f[2]}" for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except OSError:
        return False


def test_sigterm_during_bake_mesh_stops_the_xatlas_worker_and_removes_its_files(tmp_path):
    grid_obj(tmp_path / "grid.obj", 120)
    temp = tmp_path / "tmp"
    temp.mkdir()
    process = subprocess.Popen(
        CLI + ["bake", "mesh", "grid.obj", "-o", "grid.glb", "--unwrap", "always"], cwd=tmp_path,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ, TMPDIR=str(temp)),
    )
    deadline = time.monotonic() + 60
    while not children(process.pid) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    workers = children(process.pid)
    assert workers, "no xatlas worker was seen"
    time.sleep(0.3)  # let it get into the unwrap proper
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert stderr.strip().splitlines() == ["interrupted; nothing written"]
    assert not any(alive(pid) for pid in workers)
    assert list(temp.iterdir()) == []  # the worker's job folder is gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.obj", "tmp"]


def test_stale_part_files_of_our_naming_are_swept(tmp_path):
    height_png(tmp_path / "h.png", 64)
    old = time.time() - 3600
    stale = tmp_path / ".n.png.ab_12xyz.part"  # what a killed `bake normal -o n.png` leaves
    fresh = tmp_path / ".n.png.cd_34xyz.part"  # a write in progress right now
    foreign = tmp_path / ".n.png.backup.part"  # not our naming (6 characters)
    other = tmp_path / ".other.png.ef_56xyz.part"  # beside another output
    for path in (stale, fresh, foreign, other):
        path.write_bytes(b"partial")
        if path is not fresh:
            os.utime(path, (old, old))
    result = run_bumptool(["bake", "normal", "h.png", "-o", "n.png"], cwd=tmp_path, timeout=60)
    assert result.returncode == 0, result.stderr
    assert not stale.exists()
    assert fresh.exists() and foreign.exists() and other.exists()


# ------------------------------------------------------------------ odd inputs, true messages


def odd_inputs(folder: Path) -> dict[str, str]:
    """Input paths that are not regular files -> what the one-line refusal must say."""
    os.mkfifo(folder / "fifo.png")
    os.symlink("loop_b.png", folder / "loop_a.png")
    os.symlink("loop_a.png", folder / "loop_b.png")
    os.symlink("gone.png", folder / "dangling.png")
    return {
        "fifo.png": "is not a regular file (a FIFO)",
        "/dev/zero": "is not a regular file (a character device)",
        "loop_a.png": "is a symlink loop",
        "dangling.png": "is a symlink to a missing file (gone.png)",
    }


def test_bake_names_what_an_odd_input_really_is(tmp_path):
    for name, problem in odd_inputs(tmp_path).items():
        line = refused(["bake", "normal", name, "-o", "n.png"], tmp_path, problem)
        assert name in line


def test_view_input_script_must_be_a_regular_file(tmp_path):
    cases = odd_inputs(tmp_path)
    for name in ("fifo.png", "/dev/zero", "loop_a.png"):  # a FIFO must not block, /dev/zero not grow
        refused(["view", "--exit-after", "1", "--input-script", name], tmp_path, cases[name])


# ------------------------------------------------------------------ the viewer's outputs


def test_view_refuses_outputs_that_exist_or_are_inputs(tmp_path):
    (tmp_path / "scene.toml").write_text('[[objects]]\nmesh = "plane"\n\n[[objects]]\nmesh = "tri.obj"\n')
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "events.jsonl").write_text('{"frame": 0, "type": "key_down", "key": "W"}\n')
    (tmp_path / "old.png").write_bytes(b"an earlier screenshot")
    (tmp_path / "old.json").write_text("{}")
    view = ["view", "scene.toml", "--exit-after", "1", "--input-script", "events.jsonl"]
    refused(view + ["--screenshot", "old.png"], tmp_path, "old.png: already exists (use --force")
    refused(view + ["--dump-state", "old.json"], tmp_path, "old.json: already exists (use --force")
    refused(view + ["--dump-state", "scene.toml", "--force"], tmp_path, "scene.toml: the output path is the input file")
    refused(view + ["--dump-state", "events.jsonl", "--force"], tmp_path, "events.jsonl: the output path is the input file")
    refused(view + ["--screenshot", "scene.toml", "--force"], tmp_path, "must be a .png file")
    refused(view + ["--dump-state", "tri.obj", "--force"], tmp_path, "tri.obj: the output path is the input file")
    refused(view + ["--screenshot", "x.jpg"], tmp_path, "x.jpg: the output must be a .png file")
    refused(view + ["--screenshot", "a.png", "--dump-state", "a.png"], tmp_path, "is both the --screenshot and the --dump-state")


@pytest.mark.parametrize("value", ["inf", "nan", "-0.5"])
def test_view_refuses_a_fixed_dt_that_is_not_a_finite_time(tmp_path, value):
    line = refused(["view", "--exit-after", "1", f"--fixed-dt={value}"], tmp_path, "--fixed-dt must be a finite number")
    assert value.lstrip("-") in line


@pytest.mark.window
def test_view_with_force_replaces_its_outputs_and_clamps_huge_resizes(tmp_path, xvfb_env):
    shot, state = tmp_path / "shot.png", tmp_path / "state.json"
    shot.write_bytes(b"old")
    state.write_text("old")
    script = tmp_path / "events.jsonl"
    events = [
        {"frame": 1, "type": "resize", "width": 20000, "height": 24},  # a TypeError before (saturated timer)
        {"frame": 3, "type": "resize", "width": 32768, "height": 16},  # a segfault before
    ]
    script.write_text("".join(json.dumps(e) + "\n" for e in events))
    result = subprocess.run(
        CLI + ["view", "--size", "96x64", "--fps-cap", "0", "--exit-after", "5", "--input-script", str(script),
               "--screenshot", str(shot), "--dump-state", str(state), "--force"],
        cwd=tmp_path, env=xvfb_env, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(state.read_text())
    assert data["window_size"] == [16384, 16] and data["gl_errors"] == []
    assert Image.open(shot).size == (16384, 16)
    assert parts(tmp_path) == []


@pytest.mark.window
def test_a_huge_input_script_is_streamed_and_read_only_up_to_exit_after(tmp_path, xvfb_env):
    line = '{"frame": %d, "type": "mouse_move", "x": 10.5, "y": 20.25}\n'
    (tmp_path / "small.jsonl").write_text("".join(line % f for f in range(6)))
    with open(tmp_path / "huge.jsonl", "w") as handle:  # 1.2 M events, 62 MB, in frame order
        for start in range(0, 1_200_000, 10_000):
            handle.write("".join(line % f for f in range(start, start + 10_000)))
        handle.write("not JSON: never reached, parsing stopped at frame 3\n")
    peaks = {}
    for name in ("small", "huge"):
        result, peaks[name] = run_cli_with_peak(
            ["view", "--size", "64x48", "--fps-cap", "0", "--exit-after", "3", "--input-script", f"{name}.jsonl"],
            tmp_path, env=xvfb_env,
        )
        assert result.returncode == 0, result.stderr
    print(f"\nviewer peak RSS: {peaks['small']:.0f} MiB (6 events), {peaks['huge']:.0f} MiB (62 MB script)")
    # Read whole and parsed, the script would cost ~60 MiB of text plus ~480 MiB of events.
    assert peaks["huge"] < peaks["small"] + 25


@pytest.mark.window
def test_sigterm_ends_the_viewer_at_a_frame_boundary_and_says_what_it_wrote(tmp_path, xvfb_env):
    (tmp_path / "events.jsonl").write_text('{"frame": 2, "type": "key_down", "key": "F12"}\n')
    process = subprocess.Popen(
        CLI + ["view", "--size", "96x64", "--exit-after", "100000", "--input-script", "events.jsonl",
               "--dump-state", "state.json", "--screenshot-dir", "."],
        cwd=tmp_path, env=xvfb_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob("bumptool-*.png")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    (shot,) = tmp_path.glob("bumptool-*.png")  # F12 at frame 2: the viewer is running frames
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert stderr.strip().splitlines() == [
        f"screenshot saved: {shot.resolve()}",  # F12 says where it wrote
        f"interrupted; nothing more written (finished before: {shot.name})",
    ]
    assert not (tmp_path / "state.json").exists()  # the run did not finish: no state dump
    assert parts(tmp_path) == []


WARNING_PLUGIN = '''
import warnings

warnings.warn("an odd value, handled", UserWarning)

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    pass
'''


def test_library_warnings_are_one_notice_line_without_source(tmp_path):
    (tmp_path / "warning_plugin.py").write_text(WARNING_PLUGIN)
    info = tmp_path / "warning_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: warning-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[bumptool]\nwarning_plugin = warning_plugin\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    result = run_bumptool(["plugins", "--json", "--no-compile"], cwd=tmp_path, env=env, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "warning-plugin" in {p["distribution"] for p in json.loads(result.stdout)}
    assert result.stderr.splitlines() == ["notice: an odd value, handled (UserWarning)"]
    debug = run_bumptool(["--debug", "plugins", "--json", "--no-compile"], cwd=tmp_path, env=env, timeout=60)
    assert "warning_plugin.py:4: UserWarning: an odd value, handled" in debug.stderr  # --debug: Python's own form
