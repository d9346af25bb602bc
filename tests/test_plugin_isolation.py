"""Plugins cannot take the host down (issue 8 §4) and the isolation holes of issue 10 §6, each
through real entry points (fixture dist-infos on PYTHONPATH) and the real CLI in a subprocess."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_contract import run_bumptool
from PIL import Image

DATA = Path(__file__).parent / "data" / "plugins"
HOSTILE = DATA / "hostile"
FIXTURES = DATA  # bumptool-fixtures 1.0 and bumptool-toon 2.1


def cli(*args: str, path: Path = HOSTILE, timeout: float = 120, **env_changes: str) -> subprocess.CompletedProcess:
    """``bumptool ARGS`` with the fixture folder ``path`` installed (on PYTHONPATH)."""
    env = dict(os.environ)
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS", "BUMPTOOL_PLUGIN_PATH", "BUMPTOOL_PLUGIN_TIMEOUT"):
        env.pop(name, None)
    env["PYTHONPATH"] = str(path)
    env.update(env_changes)
    return run_bumptool(args, env=env, timeout=timeout)


def plugins_json(**env_changes: str) -> dict[str, dict]:
    result = cli("plugins", "--json", "--no-compile", **env_changes)
    assert result.returncode == 0, result.stderr
    return {p["name"]: p for p in json.loads(result.stdout)}


def assert_one_line_error(result: subprocess.CompletedProcess, *needles: str) -> str:
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# ------------------------------------------------------------------ issue 8 §4: at import


EXITING = {  # plugin -> (phase, message, location)
    "hostile_exit": ("import", "the plugin called sys.exit()", "bumptool_hostile_exit.py:5"),
    "hostile_exit5": ("import", "the plugin called sys.exit(5)", "bumptool_hostile_exit5.py:5"),
    "hostile_interrupt": ("import", "KeyboardInterrupt raised by the plugin", "bumptool_hostile_interrupt.py:3"),
    "hostile_hook_exit": ("register", "the plugin called sys.exit(3)", "bumptool_hostile_hook_exit.py:10"),
}


def test_exit_and_interrupt_from_a_plugin_only_fail_that_plugin():
    allow = "bumptool," + ",".join(EXITING)
    result = cli("render", "--technique", "basic", "--size", "64x48", "--json", BUMPTOOL_PLUGINS=allow)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["technique"] == "basic"  # the command did its work
    plugins = plugins_json(BUMPTOOL_PLUGINS=allow)
    assert all(plugins[name]["status"] == "ok" for name in ("basic", "normal", "parallax"))
    for plugin, (phase, message, line) in EXITING.items():
        record = plugins[plugin]
        assert record["status"] == "failed", plugin
        (error,) = record["errors"]
        assert error["phase"] == phase and message in error["message"], error
        assert error["location"].endswith(line), error


def test_a_hanging_import_is_abandoned_after_the_timeout_and_named():
    result = cli("plugins", "--json", "--no-compile", BUMPTOOL_PLUGINS="basic,hostile_sleep,hostile_print", BUMPTOOL_PLUGIN_TIMEOUT="4")
    assert result.returncode == 0, result.stderr
    plugins = {p["name"]: p for p in json.loads(result.stdout)}
    (error,) = plugins["hostile_sleep"]["errors"]
    assert error["phase"] == "timeout" and "did not finish within 4 s" in error["message"]
    assert error["location"].endswith("bumptool_hostile_sleep.py:9")  # where it is stuck
    # The plugins after it still loaded, and the process exited although the thread still runs.
    assert plugins["hostile_print"]["status"] == "ok" and plugins["basic"]["status"] == "ok"


LATE = """
import sys, time
from bumptool.render.registry import load_plugins
registry = load_plugins(timeout=0.5)
for _ in range(600):  # until the abandoned hook has called register() (it sleeps 1.5 s first)
    if sys.modules["bumptool_hostile_late"].OUTCOME is not None:
        break
    time.sleep(0.05)
record = {r.name: r for r in registry.plugins}["hostile_late"]
print(sys.modules["bumptool_hostile_late"].OUTCOME, "late" in registry, record.techniques, record.errors[0].phase)
"""


def test_an_abandoned_hook_cannot_register_later():
    env = dict(os.environ, PYTHONPATH=str(HOSTILE), BUMPTOOL_PLUGINS="hostile_late")
    result = subprocess.run([sys.executable, "-c", LATE], env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["_Abandoned", "False", "[]", "timeout"]


def test_a_plugin_that_hangs_after_registering_leaves_no_technique_behind():
    result = cli("plugins", "--json", "--no-compile", BUMPTOOL_PLUGINS="basic,hostile_halfway", BUMPTOOL_PLUGIN_TIMEOUT="3")
    assert result.returncode == 0, result.stderr
    plugins = {p["name"]: p for p in json.loads(result.stdout)}
    record = plugins["hostile_halfway"]
    assert record["status"] == "failed" and record["errors"][0]["phase"] == "timeout", record
    assert record["techniques"] == []
    unknown = cli("render", "--technique", "halfway", "--size", "32x32", "--json",
                  BUMPTOOL_PLUGINS="basic,hostile_halfway", BUMPTOOL_PLUGIN_TIMEOUT="3")
    assert unknown.returncode == 2 and "halfway" in unknown.stderr


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_a_bad_timeout_is_one_line(value):
    assert_one_line_error(cli("plugins", "--json", BUMPTOOL_PLUGIN_TIMEOUT=value), "BUMPTOOL_PLUGIN_TIMEOUT")


def test_plugin_output_at_import_goes_to_stderr_and_json_stays_clean():
    result = cli("render", "--technique", "printer", "--size", "64x48", "--json", BUMPTOOL_PLUGINS="hostile_print")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["technique"] == "printer"  # stdout is exactly the JSON
    assert "hello from import" in result.stderr and "hello from the hook" in result.stderr
    assert "hello through fd 1" in result.stderr


def test_the_reserved_name_all_is_refused():
    record = plugins_json(BUMPTOOL_PLUGINS="bumptool,hostile_all")["hostile_all"]
    assert record["status"] == "failed" and record["techniques"] == []
    assert "reserved" in record["errors"][0]["message"]
    source = HOSTILE / "bumptool_hostile_all.py"
    line = next(i for i, text in enumerate(source.read_text().splitlines(), 1) if "register(technique(" in text)
    assert record["technique_errors"]["all"].startswith(f"{source}:{line}")  # the register() call


def test_a_real_ctrl_c_during_loading_still_stops_bumptool():
    env = dict(os.environ, PYTHONPATH=str(HOSTILE), BUMPTOOL_PLUGINS="hostile_sleep", BUMPTOOL_PLUGIN_TIMEOUT="600")
    process = subprocess.Popen(
        [sys.executable, "-m", "bumptool", "plugins", "--json", "--no-compile"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert process.stderr.readline() == "hostile_sleep: importing forever\n"  # inside the plugin's import
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    # interrupted (Python's KeyboardInterrupt exit), not reported as a plugin failure
    assert process.returncode in (130, -signal.SIGINT), (process.returncode, stderr)
    assert stdout == "" and "timeout" not in stderr


def test_a_ctrl_c_the_kernel_hands_to_another_thread_still_stops_bumptool_at_once():
    """A process's SIGINT may land on any thread not blocking it (here: sent to each thread but
    the main one, as tgkill does); CPython then only marks it pending, and a main thread asleep in
    a plain ``Event.wait(600)`` would sleep on for the plugin's whole timeout."""
    import ctypes

    env = dict(os.environ, PYTHONPATH=str(HOSTILE), BUMPTOOL_PLUGINS="hostile_sleep", BUMPTOOL_PLUGIN_TIMEOUT="600")
    process = subprocess.Popen(
        [sys.executable, "-m", "bumptool", "plugins", "--json", "--no-compile"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert process.stderr.readline() == "hostile_sleep: importing forever\n"
        tgkill = ctypes.CDLL(None, use_errno=True).tgkill
        others = [int(tid) for tid in os.listdir(f"/proc/{process.pid}/task") if int(tid) != process.pid]
        assert others, "no thread but the main one"
        start = time.monotonic()
        for tid in others:
            tgkill(process.pid, tid, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
        took = time.monotonic() - start
    finally:
        process.kill()
    assert process.returncode == 130, (process.returncode, stderr)
    assert stderr == "interrupted; nothing written\n" and stdout == ""
    assert took < 30, took  # not the 600-s timeout (a slice is 0.1 s; the rest is this machine's load)


def test_plugin_api_mismatch_is_a_warning_not_a_failure():
    record = plugins_json(BUMPTOOL_PLUGINS="hostile_oldapi")["hostile_oldapi"]
    assert record["status"] == "ok" and record["techniques"] == ["oldapi"]
    assert record["warnings"] == ["technique 'oldapi' was written for plugin API 0; this bumptool has plugin API 1"]


# ------------------------------------------------------------------ issue 10 §6: isolation holes


def test_1_builtins_win_a_technique_name_clash_reported_on_the_newcomer():
    plugins = plugins_json(BUMPTOOL_PLUGINS="bumptool,abc-clash")
    assert plugins["normal"]["status"] == "ok" and plugins["normal"]["techniques"] == ["normal"]
    clash = plugins["abc_clash"]
    assert clash["status"] == "failed"
    assert "technique 'normal' is already registered by plugin 'normal' (bumptool" in clash["errors"][0]["message"]


def test_2_entry_point_names_do_not_collide_across_distributions():
    plugins = plugins_json(BUMPTOOL_PLUGINS="bumptool,abc-hijack")
    assert plugins["basic"]["status"] == "ok" and plugins["basic"]["distribution"] == "bumptool"
    hijack = plugins["abc-hijack:basic"]
    assert hijack["status"] == "ok" and hijack["techniques"] == ["hijack"]
    assert "also used by bumptool" in hijack["warnings"][0]
    blocked = plugins_json(BUMPTOOL_PLUGINS="bumptool,abc-hijack", BUMPTOOL_BLOCK_PLUGINS="basic")
    assert blocked["basic"]["status"] == "disabled" and blocked["abc-hijack:basic"]["status"] == "ok"
    other = plugins_json(BUMPTOOL_PLUGINS="bumptool,abc-hijack", BUMPTOOL_BLOCK_PLUGINS="abc-hijack:basic")
    assert other["basic"]["status"] == "ok" and other["abc-hijack:basic"]["status"] == "disabled"
    table = cli("plugins", "--no-compile", BUMPTOOL_PLUGINS="bumptool,abc-hijack", BUMPTOOL_BLOCK_PLUGINS="basic")
    assert table.returncode == 0, table.stderr
    assert "disabled (BUMPTOOL_BLOCK_PLUGINS)" in table.stdout
    assert "abc-hijack:basic: warning: entry point name 'basic' is also used by bumptool" in table.stdout


def test_3_strict_mode_fails_on_a_shader_compile_failure():
    strict = {"path": FIXTURES, "BUMPTOOL_PLUGINS": "basic,fixture_badshader", "BUMPTOOL_STRICT_PLUGINS": "1"}
    line = assert_one_line_error(cli("plugins", **strict), "plugin 'fixture_badshader'", "bad.frag:9", "compile failed")
    assert "undeclared_albedo" in line
    assert_one_line_error(
        cli("render", "--technique", "all", "--size", "64x48", "--json", **strict), "fixture_badshader", "bad.frag:9"
    )
    relaxed = cli("plugins", path=FIXTURES, BUMPTOOL_PLUGINS="basic,fixture_badshader")
    assert relaxed.returncode == 0, relaxed.stderr


def test_4_unknown_technique_says_which_plugin_failed_what_and_where():
    assert_one_line_error(
        cli("render", "--technique", "fixture_broken", "--json", path=FIXTURES),
        "plugin 'fixture_broken' (bumptool-fixtures 1.0) failed to load (import)",
        "bumptool_fixture_broken.py:3", "ModuleNotFoundError",
    )
    assert_one_line_error(
        cli("render", "--technique", "fixture_badparams", "--json", path=FIXTURES),
        "plugin 'fixture_badparams'", "(validate)", "bumptool_fixture_badparams.py:12", "type 'vector'",
    )
    # (the fixture folder, not the hostile one: its hanging plugins would cost a plugin timeout each)
    assert_one_line_error(
        cli("render", "--technique", "parallax", "--json", path=FIXTURES, BUMPTOOL_BLOCK_PLUGINS="parallax"),
        "plugin 'parallax' (bumptool", "is disabled by BUMPTOOL_BLOCK_PLUGINS",
    )
    assert_one_line_error(cli("render", "--technique", "nosuch", "--json", path=FIXTURES),
                          "unknown technique 'nosuch' (known: basic")
    assert_one_line_error(cli("view", "--technique", "parallax", "--exit-after", "1", path=FIXTURES,
                              BUMPTOOL_BLOCK_PLUGINS="parallax"),
                          "is disabled by BUMPTOOL_BLOCK_PLUGINS")


def test_4_technique_all_shows_a_labelled_error_panel_for_every_failed_technique(tmp_path):
    out = tmp_path / "all.png"
    result = cli("render", "--technique", "all", "--size", "64x48", "--json", "--out", str(out), path=FIXTURES,
                 BUMPTOOL_PLUGINS="basic,toon,fixture_broken,fixture_raises,fixture_badparams,fixture_badshader")
    assert result.returncode == 0, result.stderr
    entries = {e["technique"]: e for e in json.loads(result.stdout)["techniques"]}
    assert set(entries) == {"basic", "toon", "fixture_valid", "fixture_badshader", "fixture_broken", "fixture_raises", "fixture_badparams"}
    assert entries["basic"]["error"] is None and entries["toon"]["error"] is None
    assert "bad.frag:9" in entries["fixture_badshader"]["error"]
    assert "import failed" in entries["fixture_broken"]["error"] and "bumptool_fixture_broken.py:3" in entries["fixture_broken"]["error"]
    assert "fixture hook exploded" in entries["fixture_raises"]["error"]
    assert "type 'vector'" in entries["fixture_badparams"]["error"]
    with Image.open(out) as image:
        width, height = image.size
    assert width == 7 * 64 + 6 * 4  # one panel each, 4 px apart
    for name in ("fixture_broken", "fixture_raises", "fixture_badparams"):
        assert f"technique {name!r} is unavailable" in result.stderr


VIEWER_STATUS = """
import sys
from bumptool.render import headless
from bumptool.viewer.app import ViewerOptions
from bumptool.viewer.scene_view import SceneView
ctx = headless.create_context()
view = SceneView(ctx, ViewerOptions(), (4, 1))
for name in sys.argv[1:]:
    print(name, "|", view.technique_status(name)[1].replace(chr(10), "\\\\n"))
"""


def test_5_6_viewer_says_disabled_or_failed_and_prints_the_whole_shader_log():
    env = dict(os.environ, PYTHONPATH=str(FIXTURES), BUMPTOOL_BLOCK_PLUGINS="parallax")
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_STRICT_PLUGINS"):
        env.pop(name, None)
    result = subprocess.run(
        [sys.executable, "-c", VIEWER_STATUS, "parallax", "fixture_broken", "fixture_badshader"],
        env=env, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    status = dict(line.split(" | ", 1) for line in result.stdout.splitlines())
    assert "is disabled by BUMPTOOL_BLOCK_PLUGINS" in status["parallax"]
    assert "failed to load (import)" in status["fixture_broken"] and "bumptool_fixture_broken.py:3" in status["fixture_broken"]
    # The whole compile log reaches stderr: the heading and the file:line message lines.
    logged = [line for line in result.stderr.splitlines() if "bad.frag" in line or "fixture_badshader" in line]
    assert any("technique 'fixture_badshader' cannot run" in line for line in logged)
    assert any("bad.frag:9" in line and "undeclared_albedo" in line for line in logged)
    assert result.stderr.count("\n") >= 2  # more than the first line


def test_7_strict_mode_plugin_exception_names_plugin_and_location_exit_2():
    line = assert_one_line_error(
        cli("plugins", "--json", path=FIXTURES, BUMPTOOL_PLUGINS="basic,fixture_raises", BUMPTOOL_STRICT_PLUGINS="1"),
        "plugin 'fixture_raises' (bumptool-fixtures 1.0)", "register failed", "bumptool_fixture_raises.py:8",
        "fixture hook exploded",
    )
    assert "internal error" not in line
    exit5 = cli("render", "--technique", "basic", "--json", BUMPTOOL_PLUGINS="bumptool,hostile_exit5", BUMPTOOL_STRICT_PLUGINS="1")
    assert_one_line_error(exit5, "plugin 'hostile_exit5'", "bumptool_hostile_exit5.py:5", "sys.exit(5)")
    hang = cli("plugins", "--json", BUMPTOOL_PLUGINS="hostile_sleep", BUMPTOOL_STRICT_PLUGINS="1", BUMPTOOL_PLUGIN_TIMEOUT="1")
    assert_one_line_error(hang, "plugin 'hostile_sleep'", "timeout failed", "bumptool_hostile_sleep.py:9")
    debug = cli("--debug", "plugins", "--json", path=FIXTURES, BUMPTOOL_PLUGINS="fixture_raises", BUMPTOOL_STRICT_PLUGINS="1")
    assert debug.returncode != 0 and "Traceback" in debug.stderr and "RuntimeError" in debug.stderr


def test_8_plugins_json_technique_errors_include_validate_failures():
    record = plugins_json(path=FIXTURES, BUMPTOOL_PLUGINS="fixture_badparams")["fixture_badparams"]
    assert record["techniques"] == ["fixture_valid"]
    error = record["technique_errors"]["fixture_badparams"]
    assert error.startswith(str(FIXTURES / "bumptool_fixture_badparams.py") + ":12") and "type 'vector'" in error
