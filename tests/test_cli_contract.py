"""The tests' CLI runner (cli_contract.run_bumptool): a run forked from the fork server is the
run a fresh ``python -m bumptool`` gives, byte for byte, with its own environment and working
directory, and a run past its timeout is killed."""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import cli_contract
import numpy as np
import pytest
from cli_contract import run_bumptool
from PIL import Image

from bumptool.preprocess import pngwrite

HOSTILE_SLEEP = Path(__file__).parent / "data" / "plugins" / "hostile" / "bumptool_hostile_sleep.py"


@pytest.mark.parametrize("args, code", [
    (["--help"], 0),
    (["bake", "normal", "--help"], 0),
    (["bake", "normal", "--no-such-option"], 2),  # a usage error
    (["bake", "normal", "missing.png", "-o", "n.png"], 2),  # a user error
    (["--version"], 0),
    (["plugins", "--json"], 0),
    (["render", "--technique", "normal", "--size", "48x32", "--out", "r.png"], 0),  # (--json holds timings)
], ids=["help", "bake-normal-help", "usage-error", "missing-input", "version", "plugins-json", "render"])
def test_a_forked_run_is_the_run_a_fresh_interpreter_gives(tmp_path, args, code):
    fresh = run_bumptool(args, cwd=tmp_path, fork=False)
    image = (tmp_path / "r.png").read_bytes() if (tmp_path / "r.png").exists() else None
    (tmp_path / "r.png").unlink(missing_ok=True)
    forked = run_bumptool(args, cwd=tmp_path, fork=True)
    assert fresh.returncode == code, fresh.stderr
    assert (forked.returncode, forked.stdout, forked.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    if image is not None:
        assert (tmp_path / "r.png").read_bytes() == image
    if args == ["--help"]:
        assert "Usage: python -m bumptool [OPTIONS] COMMAND [ARGS]..." in forked.stdout  # click's prog name


def test_the_environment_and_the_working_directory_reach_the_command(tmp_path):
    cache = tmp_path / "elsewhere" / "cache"
    env = dict(os.environ, BUMPTOOL_CACHE=str(cache))
    info = run_bumptool(["cache", "info", "--json"], cwd=tmp_path, env=env, fork=True)
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout)["path"] == str(cache / "derived-normals")
    pngwrite.write_png(tmp_path / "h.png", np.arange(64, dtype=np.uint8).reshape(8, 8) * 4)
    baked = run_bumptool(["bake", "normal", "h.png", "-o", "n.png"], cwd=tmp_path, fork=True)
    assert baked.returncode == 0, baked.stderr
    assert (tmp_path / "n.png").stat().st_size > 0


def test_start_time_variables_need_a_fresh_interpreter():
    server = cli_contract._fork_server("cli", os.environ)
    assert server is not None and server.serves(dict(os.environ))
    assert not server.serves(dict(os.environ, PYTHONPATH="/elsewhere"))
    assert not server.serves(dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    assert not server.serves(dict(os.environ, TERMINAL_WIDTH="50"))  # read by typer at import: "env_read"
    assert server.serves(dict(os.environ, BUMPTOOL_CACHE="/elsewhere"))


def test_a_start_environment_seen_twice_gets_a_server_started_with_it(tmp_path):
    """PYTHONWARNINGS acts at start: a run with it goes afresh once, then on a server of its own
    whose runs show warnings as a fresh interpreter's do (its sys.warnoptions, its filters)."""
    script = "import sys, warnings; print(sys.warnoptions); warnings.warn('w')"
    (tmp_path / "plugin_warns.py").write_text(script + "\n")
    env = dict(os.environ, PYTHONWARNINGS="error::UserWarning:plugin_warns", BUMPTOOL_PLUGIN_PATH="plugin_warns.py",
               BUMPTOOL_PLUGINS="plugin_warns")
    args = ["plugins", "--json", "--no-compile"]
    fresh = run_bumptool(args, cwd=tmp_path, env=env, fork=False)
    assert fresh.stderr == "['error::UserWarning:plugin_warns']\n"  # the plugin's print goes to stderr
    (plugin,) = [record for record in json.loads(fresh.stdout) if record["name"] == "plugin_warns"]
    assert plugin["errors"][0]["message"] == "UserWarning: w"  # the filter made the warning an error
    before = {server.process.pid for server in cli_contract._servers.get("cli", [])}
    runs = [run_bumptool(args, cwd=tmp_path, env=env) for _ in range(2)]
    assert all((run.returncode, run.stdout, run.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr) for run in runs)
    started = [server for server in cli_contract._servers["cli"] if server.process.pid not in before]
    assert [server.env["PYTHONWARNINGS"] for server in started] == [env["PYTHONWARNINGS"]]


def test_a_resource_limit_reaches_the_forked_command(tmp_path):
    import resource

    script = "import resource; print(resource.getrlimit(resource.RLIMIT_NOFILE))"
    (tmp_path / "plugin_limits.py").write_text(script + "\n")
    env = dict(os.environ, BUMPTOOL_PLUGIN_PATH="plugin_limits.py", BUMPTOOL_PLUGINS="plugin_limits")
    for fork in (True, False):
        run = run_bumptool(["plugins", "--json", "--no-compile"], cwd=tmp_path, env=env, fork=fork,
                           rlimits={resource.RLIMIT_NOFILE: 200})
        assert run.returncode == 0 and "(200, 200)" in run.stderr, (fork, run.stderr)


def test_a_run_past_its_timeout_is_killed(tmp_path):
    env = dict(os.environ, BUMPTOOL_PLUGIN_PATH=str(HOSTILE_SLEEP), BUMPTOOL_PLUGIN_TIMEOUT="600")
    start = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired) as raised:
        run_bumptool(["plugins", "--json", "--no-compile"], cwd=tmp_path, env=env, timeout=10, fork=True)
    assert time.monotonic() - start < 30
    assert b"hostile_sleep: importing forever" in raised.value.stderr
    server = cli_contract._fork_server("cli", os.environ)
    assert server is not None
    children = Path(f"/proc/{server.process.pid}/task/{server.process.pid}/children").read_text().split()
    assert children == []  # killed and reaped
    assert run_bumptool(["--version"], cwd=tmp_path, fork=True).returncode == 0  # and the server serves on


def test_a_forked_viewer_run_is_a_fresh_one(tmp_path, xvfb_env):
    """The "view" flavour (GL bindings, glfw and imgui imported before the fork): the same image,
    state and output as a fresh interpreter's."""
    runs = {}
    for fork in (True, False):
        folder = tmp_path / ("forked" if fork else "fresh")  # the same names in each: the same output
        folder.mkdir()
        (folder / "none.jsonl").write_text("")
        args = ["view", "--size", "320x200", "--fps-cap", "0", "--hide-gui", "--exit-after", "3",
                "--input-script", "none.jsonl", "--screenshot", "shot.png", "--dump-state", "state.json"]
        result = run_bumptool(args, cwd=folder, env=xvfb_env, fork=fork, flavour="view")
        assert result.returncode == 0, result.stderr
        state = json.loads((folder / "state.json").read_text())
        runs[fork] = (result.stdout, result.stderr, np.asarray(Image.open(folder / "shot.png")), state)
    (out_a, err_a, image_a, state_a), (out_b, err_b, image_b, state_b) = runs[True], runs[False]
    assert (out_a, err_a) == (out_b, err_b)
    assert np.array_equal(image_a, image_b)
    for key in ("frames", "gl_renderer", "gl_version", "window_size", "framebuffer_size", "camera", "lights", "gl_errors"):
        assert state_a[key] == state_b[key], key
    assert any(server.env["DISPLAY"] == xvfb_env["DISPLAY"] for server in cli_contract._servers["view"])
