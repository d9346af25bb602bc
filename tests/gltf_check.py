"""Test helper: run the real Khronos glTF-Validator (npm `gltf-validator`) through node.

``validate(path)`` returns the validator's report dict; ``assert_valid(path)`` asserts 0 errors
and 0 warnings and prints the infos and hints (visible with ``pytest -s`` or on failure).
"""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = Path(__file__).resolve().parent / "gltf_validate.mjs"


def validate(*paths: str | Path) -> list[dict]:
    """Validator reports, one per path (each has ``issues`` with numErrors, numWarnings, ...)."""
    node = shutil.which("node")
    assert node, "node is not installed (make setup installs the test tools)"
    result = subprocess.run(
        [node, str(SCRIPT), *map(str, paths)], capture_output=True, text=True, cwd=ROOT,
        timeout=120,
    )
    assert result.returncode == 0, f"gltf_validate.mjs failed ({result.returncode}): {result.stderr}"
    return [item["report"] for item in json.loads(result.stdout)]


def assert_valid(*paths: str | Path) -> list[dict]:
    """Assert each file has 0 errors and 0 warnings; print what else the validator said."""
    reports = validate(*paths)
    for path, report in zip(paths, reports):
        issues = report["issues"]
        for message in issues["messages"]:
            print(f"gltf-validator {Path(path).name}: severity {message['severity']} "
                  f"{message['code']}: {message['message']} at {message.get('pointer')}")
        bad = [m for m in issues["messages"] if m["severity"] <= 1]
        assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, (
            f"{path}: {issues['numErrors']} errors, {issues['numWarnings']} warnings: {bad}"
        )
    return reports


def split_glb(data: bytes) -> tuple[dict, bytes]:
    """A GLB's JSON document and its binary chunk (no checks: for building test inputs)."""
    json_len = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20 : 20 + json_len]), data[20 + json_len + 8 :]


def join_glb(doc: dict, binary: bytes) -> bytes:
    """A GLB container from a JSON document and a binary chunk, padded as the spec asks."""
    binary += b"\0" * (-len(binary) % 4)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<II", len(text), 0x4E4F534A)
            + text + struct.pack("<II", len(binary), 0x004E4942) + binary)
