"""Shader hot reload in `bumptool view`: edit a plugin's shader under a running scripted viewer."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.window

TOON = Path(__file__).parent / "data" / "plugins" / "bumptool_fixture_toon"
BROKEN_LINE = 12  # the line of toon.frag the broken edit puts its error on


def _replace(path: Path, text: str) -> None:
    """Write ``path`` the way editors do: a temporary file beside it, renamed over it."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _wait_for(predicate, what: str, process: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if process.poll() is not None:
            raise AssertionError(f"the viewer ended before {what}: {process.stderr.read()[-3000:]}")
        if time.monotonic() > deadline:
            process.kill()
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def test_shader_edit_reloads_and_a_broken_edit_keeps_the_last_good_program(tmp_path, xvfb_env):
    plugin = tmp_path / "bumptool_fixture_toon"
    shutil.copytree(TOON, plugin)
    frag = plugin / "shaders" / "toon.frag"
    original = frag.read_text(encoding="utf-8")
    lines = original.splitlines()
    assert lines[BROKEN_LINE - 1].startswith("void main()")
    magenta = original.replace("    vec3 color = sample_diffuse(v_uv)", "    vec3 color = vec3(1.0, 0.0, 1.0) + 0.0 * sample_diffuse(v_uv)")
    assert magenta != original
    broken_lines = magenta.splitlines()
    broken_lines[BROKEN_LINE - 1] = "this is not glsl; void main() {"
    broken = "\n".join(broken_lines) + "\n"

    shots = tmp_path / "shots"
    shots.mkdir()
    ready = tmp_path / "watching.txt"
    events = [
        {"frame": 3, "type": "key_down", "key": "F12"},  # shot 0: the fixture as shipped
        {"frame": 4, "type": "wait_reload", "timeout": 120},  # the test edits the shader meanwhile
        {"frame": 6, "type": "key_down", "key": "F12"},  # shot 1: the edited program
        {"frame": 7, "type": "wait_reload", "timeout": 120},  # the test breaks the shader meanwhile
        {"frame": 9, "type": "key_down", "key": "F12"},  # shot 2: still the edited program
    ]
    script = tmp_path / "script.jsonl"
    script.write_text("".join(json.dumps(e) + "\n" for e in events))
    state_path = tmp_path / "state.json"
    env = {**xvfb_env, "BUMPTOOL_WATCH_READY": str(ready)}
    command = [
        sys.executable, "-m", "bumptool", "view", "--plugin", str(plugin), "--technique", "toon",
        "--size", "240x160", "--fps-cap", "0", "--hide-gui", "--fixed-dt", "0.016",
        "--exit-after", "11", "--input-script", str(script), "--dump-state", str(state_path),
        "--screenshot-dir", str(shots),
    ]
    process = subprocess.Popen(command, env=env, cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: ready.exists() and len(list(shots.glob("*.png"))) >= 1, "the first screenshot", process)
        _replace(frag, magenta)
        _wait_for(lambda: len(list(shots.glob("*.png"))) >= 2, "the screenshot after the edit", process)
        _replace(frag, broken)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr[-3000:]

    watched = ready.read_text(encoding="utf-8").splitlines()
    assert str(frag.resolve()) in watched
    assert any(path.endswith("lib/fragment.glsl") for path in watched)
    assert any(path.endswith("lib/tbn.glsl") for path in watched)  # included by lib/fragment.glsl

    state = json.loads(state_path.read_text())
    assert state["gl_errors"] == []
    assert state["script_misses"] == []  # both waits saw a change
    assert state["hot_reload"]["reloads"] == 1
    assert state["hot_reload"]["failures"] == 1
    assert state["objects"][0]["technique"] == "toon"
    assert f"toon.frag:{BROKEN_LINE}" in state["hot_reload"]["errors"][0]["log"]
    assert any(f"toon.frag:{BROKEN_LINE}" in notice for notice in state["notices"])  # on screen too

    before, edited, after = (np.asarray(Image.open(p).convert("RGB")).astype(int) for p in sorted(shots.glob("*.png")))
    magenta_pixels = (edited[..., 0] > 200) & (edited[..., 1] < 40) & (edited[..., 2] > 200)
    assert magenta_pixels.sum() > 500, "the edit did not reach the screen"
    assert ((before[..., 0] > 200) & (before[..., 1] < 40) & (before[..., 2] > 200)).sum() < 50
    assert np.abs(after - edited).max() <= 2, "the broken edit changed what is drawn"

    assert "hot reload of 'toon' failed" in stderr
    assert f"toon.frag:{BROKEN_LINE}" in stderr
    assert "reloaded technique 'toon'" in stderr


def test_no_watch_turns_watching_off(tmp_path, xvfb_env):
    ready = tmp_path / "watching.txt"
    state_path = tmp_path / "state.json"
    command = [
        sys.executable, "-m", "bumptool", "view", "--no-watch", "--size", "160x120", "--fps-cap", "0",
        "--hide-gui", "--fixed-dt", "0.016", "--exit-after", "2", "--dump-state", str(state_path),
    ]
    result = subprocess.run(
        command, env={**xvfb_env, "BUMPTOOL_WATCH_READY": str(ready)}, cwd=tmp_path,
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    state = json.loads(state_path.read_text())
    assert state["hot_reload"]["watching"] is False
    assert state["hot_reload"]["files"] == 0
    assert not ready.exists()
