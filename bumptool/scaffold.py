"""``bumptool new-technique``: write a complete technique plugin distribution to start from.

The new technique is a copy of a built-in one (``basic``, ``normal`` or ``parallax``): its
declaration is read from the registry and written out as Python (public API only), its shader
folder is copied with the stage files renamed after the new technique, so the result renders
exactly like the original until it is edited. The built-in templates name no vertex stage (they
use the host's standard one, ``lib/standard.vert``), so neither does the copy: it ships only a
fragment stage. Written: ``pyproject.toml`` (the ``bumptool``
entry point, package-data for the shaders), ``src/bumptool_NAME/__init__.py``, the shaders,
``tests/test_NAME.py`` and ``tests/conftest.py`` (through :mod:`bumptool.testing`) and a README.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path

from bumptool import PLUGIN_API
from bumptool.errors import InputError, OutputError
from bumptool.fileio import plain_mode
from bumptool.render.technique import RESERVED_NAMES, Param, Technique, TechniqueError

TEMPLATES = ("basic", "normal", "parallax")
SHADER_SUFFIXES = (".vert", ".frag", ".tesc", ".tese", ".glsl")


def _param_source(param: Param) -> str:
    defaults = {f.name: f.default for f in dataclasses.fields(Param) if f.default is not dataclasses.MISSING}
    parts = [repr(param.name), repr(param.type), repr(param.default)]
    for name in ("min", "max", "step", "label", "group", "help", "choices"):
        value = getattr(param, name)
        if value != defaults.get(name):
            parts.append(f"{name}={value!r}")
    return f"Param({', '.join(parts)})"


def module_source(name: str, package: str, base: Technique, stages: dict[str, str]) -> str:
    """The plugin module: one hook registering ``name``, declared like ``base``."""
    params = "".join(f"\n                {_param_source(p)}," for p in base.params)
    stage_lines = "".join(f"\n            {stage}={file!r}," for stage, file in stages.items())
    if "vertex" not in stages:
        stage_lines = "\n            # no vertex=: the host's standard vertex stage (lib/standard.vert)" + stage_lines
    optional = ""
    if base.primitive != "triangles":
        optional += f"\n            primitive={base.primitive!r},\n            patch_vertices={base.patch_vertices!r},"
    if base.debug_views:
        optional += f"\n            debug_views={base.debug_views!r},"
    return f'''"""{name}: a bumptool technique plugin (started from bumptool's built-in {base.name!r})."""

from pathlib import Path

from bumptool import Param, Technique, hookimpl

PLUGIN_API = {PLUGIN_API}  # the bumptool.PLUGIN_API this plugin was written for
SHADERS = Path(__file__).parent / "shaders"


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name={name!r},
            label={name.replace("_", " ").capitalize()!r},
            description={("Started from: " + base.description)!r},
            shader_dir=SHADERS,{stage_lines}
            params=({params}
            ),
            needs=frozenset({sorted(base.needs)!r}),
            min_gl={base.min_gl},{optional}
            plugin_api=PLUGIN_API,
        )
    )
'''


def test_source(name: str, base: Technique) -> str:
    """A pytest module: the technique renders the default scene, and (when it has a bounded
    float parameter) that parameter changes the picture."""
    ranged = next((p for p in base.params if p.type == "float" and p.min is not None and p.max is not None), None)
    param_test = ""
    if ranged is not None:
        param_test = f'''

def test_{name}_{ranged.name}_changes_the_picture():
    low = render_technique({name!r}, params={{{ranged.name!r}: {ranged.min!r}}}, size=(96, 64))
    high = render_technique({name!r}, params={{{ranged.name!r}: {ranged.max!r}}}, size=(96, 64))
    assert np.abs(low.astype(int) - high.astype(int)).max() > 8
'''
    return f'''"""Tests for the {name} technique: pytest, with a headless OpenGL context (EGL; Mesa llvmpipe will do)."""

import numpy as np

from bumptool.testing import render_technique


def test_{name}_renders_the_default_scene(bumptool_context):  # the fixture fails the test on a GL error
    image = render_technique({name!r}, size=(96, 64), ctx=bumptool_context)
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    background = image[0, 0].astype(int)
    drawn = np.any(np.abs(image.astype(int) - background) > 8, axis=2)
    assert drawn.mean() > 0.05  # the plane, sphere and teapot were drawn
{param_test}'''


def pyproject_source(name: str, package: str) -> str:
    return f'''[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "bumptool-{name.replace("_", "-")}"
version = "0.1.0"
description = "The {name} technique for bumptool"
readme = "README.md"
requires-python = ">=3.10"
dependencies = ["bumptool"]

[project.entry-points.bumptool]
{name} = "{package}"

[tool.setuptools.packages.find]
where = ["src"]

[tool.setuptools.package-data]
{package} = ["shaders/*"]  # without this a wheel has no shaders
'''


def readme_source(name: str, package: str, base: Technique) -> str:
    return f"""# bumptool-{name.replace("_", "-")}

The `{name}` technique for [bumptool](https://pypi.org/project/bumptool/), started from the
built-in `{base.name}` technique (`bumptool new-technique {name} --from {base.name}`).

```sh
bumptool render --plugin src/{package} --technique {name} --out {name}.png   # without installing
bumptool plugins --check {name} --plugin src/{package}                      # compile, link, render, warn
pip install -e .                                                            # then it is an ordinary plugin
bumptool render --technique {name} --out {name}.png
python -m pytest tests                                                      # needs EGL (Mesa llvmpipe will do)
python -m build                                                             # the wheel carries the shaders
```

Edit `src/{package}/shaders/` (the shader library is included with `#include "lib/..."`) and the
declaration in `src/{package}/__init__.py`. The guide and reference: bumptool's `docs/plugins.md`.
"""


def new_technique(name: str, directory: str | Path, template: str = "basic", force: bool = False, registry=None) -> dict[str, Path]:
    """Write the distribution for technique ``name`` into ``directory`` (created; refused when
    it exists and is not empty, unless ``force``). Returns role -> path (``package``,
    ``module``, ``pyproject``, ``test``, ``conftest``, ``readme``, ``shaders``). Nothing is left behind on error."""
    from bumptool.render.registry import default_registry

    probe = Technique(name=name, label="x", description="", shader_dir=Path("."), vertex="v", fragment="f")
    try:
        probe.validate()
    except TechniqueError as error:
        if name in RESERVED_NAMES or "must match" in error.problem:
            raise InputError(f"new-technique: {error.problem}") from None
    if template not in TEMPLATES:
        raise InputError(f"new-technique --from: {template!r} is not one of {', '.join(TEMPLATES)}")
    registry = registry if registry is not None else default_registry()
    if name in registry:
        raise InputError(f"new-technique: technique {name!r} already exists (plugin {registry.get(name).plugin!r}); choose another name")
    base = registry.get(template)
    directory = Path(directory)
    if directory.exists() and (not directory.is_dir() or (any(directory.iterdir()) and not force)):
        raise OutputError(f"{directory}: exists and is not an empty folder (use --force to write into it)")
    package = f"bumptool_{name}"
    parent = directory.resolve().parent
    if not parent.is_dir():
        raise OutputError(f"{directory}: the folder {parent} does not exist")
    staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=parent))
    staging.chmod(plain_mode(folder=True))  # mkdtemp makes it 0700: the result gets a plain mkdir's mode
    try:
        shaders = staging / "src" / package / "shaders"
        shaders.mkdir(parents=True)
        # The template's own stage files (not the host's standard vertex stage, which the copy
        # keeps using by naming no vertex stage either).
        own = {stage: path for stage, path in base.stages.items() if not (stage == "vertex" and base.uses_standard_vertex)}
        renamed = {path.name: f"{name}{path.suffix}" for path in own.values()}
        for source in sorted(base.shader_dir.iterdir()):
            if source.is_file() and source.suffix in SHADER_SUFFIXES:
                shutil.copyfile(source, shaders / renamed.get(source.name, source.name))
        stages = {stage: renamed[path.name] for stage, path in own.items()}
        files = {
            "pyproject": staging / "pyproject.toml",
            "readme": staging / "README.md",
            "module": staging / "src" / package / "__init__.py",
            "test": staging / "tests" / f"test_{name}.py",
        }
        files["test"].parent.mkdir()
        files["pyproject"].write_text(pyproject_source(name, package))
        files["readme"].write_text(readme_source(name, package, base))
        files["module"].write_text(module_source(name, package, base, stages))
        files["test"].write_text(test_source(name, base))
        files["conftest"] = staging / "tests" / "conftest.py"
        files["conftest"].write_text('pytest_plugins = ["bumptool.testing"]  # bumptool_context, bumptool_plugin\n')
        if directory.exists():
            for item in staging.iterdir():
                target = directory / item.name
                if target.exists():
                    raise OutputError(f"{target}: exists (new-technique does not overwrite files)")
            for item in staging.iterdir():
                item.rename(directory / item.name)
            staging.rmdir()
        else:
            staging.rename(directory)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    result = {role: directory / path.relative_to(staging) for role, path in files.items()}
    result["package"] = directory / "src" / package
    result["shaders"] = result["package"] / "shaders"
    return result


__all__ = ["TEMPLATES", "new_technique"]
