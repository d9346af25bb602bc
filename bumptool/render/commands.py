"""The library behind ``bumptool render``, ``bench`` and ``plugins``: check options, build the scene, render headless.

The option strings are parsed in the CLI layer (:mod:`bumptool.cli.options`); this module takes
their values.

Nothing here prints: functions return images, summaries (JSON-ready dicts) and notices, and
raise :class:`~bumptool.errors.InputError` / :class:`~bumptool.errors.OutputError` for what the
user gave (the CLI turns them into one line and exit code 2) and
:class:`~bumptool.render.headless.RenderUnavailable` when no EGL context can be made. All
option checks run before a GL context is created, so a bad option costs no GL start-up.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError, OutputError
from bumptool.render.renderer import is_software, make_renderer
from bumptool.render.scene import DEFAULT_TECHNIQUE, Light, Scene, set_shading

ALL = "all"  # --technique all: every registered technique side by side
DEFAULT_SIZE = (1280, 720)
GPU_MS_NOTE = (
    "GPU ms n/a (software renderer: {renderer}): GL timer queries are not representative there, "
    "it rasterises largely outside the timed span, so compare frame ms (until the pixels are read back)"
)

Progress = Callable[[int, int, str], None]


# ---------------------------------------------------------------------------------- options
MAX_SIDE = 16384  # --size of render, bench and view (and the viewer's scripted resizes), per side


def apply_relief_options(scene: Scene, relief: tuple[float, float | None] | None, preset: str | None) -> None:
    """``--preset`` (under the scene's own params) then ``--relief`` on every object."""
    from bumptool.render.scene import apply_preset, set_relief

    if preset is not None:
        apply_preset(scene, preset)
    if relief is not None:
        set_relief(scene, *relief)


def apply_texture_options(scene: Scene, textures: Mapping[str, Path], normal_convention: str | None = None) -> None:
    """``--texture`` maps on every object (an explicit height without a normal map gets a
    derived normal map), with the given normal map's convention (``:directx``)."""
    for obj in scene.objects:
        for role, path in textures.items():
            obj.textures[role] = path
        if normal_convention is not None and "normal" in textures:
            obj.normal_convention = normal_convention


def scene_inputs(scene: Scene, *extra: Path | None) -> list[Path]:
    """Every file ``scene`` reads (its scene file, mesh files and texture files), plus the
    ``extra`` ones (the command's own inputs): the paths no output may be written to."""
    from bumptool.render.scene import BUILTIN_MESHES

    inputs = [Path(p) for p in (scene.source, *extra) if p is not None]
    for obj in scene.objects:
        mesh = [] if isinstance(obj.mesh, str) and obj.mesh in BUILTIN_MESHES else [obj.mesh]
        inputs += [Path(v) for v in (*mesh, *obj.textures.values()) if isinstance(v, (str, Path))]
    return inputs


def check_out_path(out: Path, inputs: Sequence[Path | None], force: bool) -> Path:
    """An output PNG path: a ``.png`` name in an existing folder, not an input, new unless ``force``."""
    from bumptool.fileio import check_output_path

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise OutputError("the output must be a .png file", out)
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError("the output folder does not exist", folder)
    return check_output_path(out, [p for p in inputs if p is not None], force)


def write_image(out: Path, image: np.ndarray) -> Path:
    """Write an (h, w, 3) uint8 image as PNG atomically (no partial file on failure)."""
    from bumptool.preprocess.pngwrite import write_png

    return write_png(Path(out), np.ascontiguousarray(image))


# ------------------------------------------------------------------------------------ scene
@dataclass
class RenderRequest:
    """What ``bumptool render`` was asked for (every field already parsed).

    ``technique``: None keeps each object's own technique, :data:`ALL` renders every
    registered one side by side (``columns`` per row, default one row). ``camera``: an orbit
    (azimuth°, elevation°, distance) around the scene's centre; None keeps the scene's camera
    or frames the whole scene. ``lights``: None keeps the scene's. ``params``: key → value
    strings, checked against the techniques drawn. ``textures``: role → file, overriding every
    object's map. ``anisotropy``: None = the driver's maximum on hardware, off on software
    renderers (as the viewer does); 0 = off. ``relief``: (depth, midlevel or None) for every
    object (``--relief``); ``preset``: a :data:`bumptool.render.scene.PRESETS` name.
    """

    source: Path | None = None
    technique: str | None = None
    size: tuple[int, int] = DEFAULT_SIZE
    camera: tuple[float, float, float] | None = None
    lights: list[Light] | None = None
    params: dict[str, str] = field(default_factory=dict)
    textures: dict[str, Path] = field(default_factory=dict)
    frames: int = 1
    samples: int = 0
    columns: int | None = None
    anisotropy: float | None = None
    relief: tuple[float, float | None] | None = None
    preset: str | None = None
    shading: str | None = None  # every object's lighting model (SHADING_MODELS); None: the scene's
    normal_convention: str | None = None  # of the --texture normal map ("opengl" / "directx")

    def check(self) -> None:
        if isinstance(self.frames, bool) or not isinstance(self.frames, int) or not 1 <= self.frames <= 100_000:
            raise InputError(f"--frames: must be an integer in 1..100000, got {self.frames!r}")
        if self.samples not in (0, 1, 2, 4, 8, 16, 32):
            raise InputError(f"--samples: must be 0 (off), 1, 2, 4, 8, 16 or 32, got {self.samples!r}")
        if self.columns is not None and self.columns < 1:
            raise InputError(f"--columns: must be >= 1, got {self.columns!r}")
        if self.anisotropy is not None and not (math.isfinite(self.anisotropy) and 0.0 <= self.anisotropy <= 16.0):
            raise InputError(f"--anisotropy: must lie in [0, 16], got {self.anisotropy!r}")


def load_source(source: Path | None, registry) -> Scene:
    """The default scene (None), a TOML scene or a mesh file; InputError naming the file."""
    from bumptool.render.scene_reader import load_scene_or_mesh

    if source is not None:
        from bumptool.fileio import check_input_file

        check_input_file(source)
    return load_scene_or_mesh(source, registry)


def techniques_drawn(scene: Scene, technique: str | None, registry) -> list[str]:
    """The technique names a render draws (checked against the registry)."""
    if technique == ALL:
        names = registry.names()
        if not names:
            raise InputError("--technique all: no technique is registered (see `bumptool plugins`)")
        return names
    if technique is not None:
        registry.get(technique)  # InputError naming the known techniques
        return [technique]
    names: list[str] = []
    for obj in scene.objects:
        if obj.visible and obj.technique not in names:
            registry.get(obj.technique)
            names.append(obj.technique)
    return names


def apply_params(scene: Scene, params: Mapping[str, str], names: Sequence[str], registry) -> None:
    """Set ``--param`` values on every object, after checking each against every drawn
    technique that declares it. A key no drawn technique declares, or a value one of them
    rejects, raises InputError naming the key and the parameters allowed."""
    from bumptool.render.technique import TechniqueError

    declared = {name: registry.get(name) for name in names}
    for key, value in params.items():
        owners = [t for t in declared.values() if any(p.name == key for p in t.params)]
        if not owners:
            allowed = "; ".join(
                f"{t.name}: {', '.join(p.name for p in t.params) or 'none'}" for t in declared.values()
            )
            raise InputError(f"--param {key}: unknown parameter {key!r} (allowed: {allowed})")
        for technique in owners:
            param = technique.param(key)
            try:
                param.coerce(value)
            except TechniqueError as error:
                bounds = ""
                if param.type in ("float", "int") and (param.min is not None or param.max is not None):
                    bounds = f"; allowed: {param.min if param.min is not None else '-inf'}..{param.max if param.max is not None else 'inf'}"
                problem = error.problem.replace(f"parameter {key!r}: ", "", 1)
                raise InputError(f"--param {key}: {problem} (technique {technique.name!r}{bounds})") from None
    for obj in scene.objects:
        obj.params.update(params)  # each technique coerces the strings it declares, ignores others


def build_scene(request: RenderRequest, registry) -> tuple[Scene, list[str]]:
    """The scene ``request`` asks for, with its techniques, textures, lights and params applied;
    returns it and the technique names to draw. Needs no GL."""
    request.check()
    scene = load_source(request.source, registry)
    names = techniques_drawn(scene, request.technique, registry)
    if request.technique not in (None, ALL):
        for obj in scene.objects:
            obj.technique = request.technique
    apply_texture_options(scene, request.textures, request.normal_convention)
    if request.shading is not None:
        try:
            set_shading(scene, request.shading)
        except ValueError as error:  # a name outside SHADING_MODELS: the caller's input
            raise InputError(str(error)) from None
    if request.lights is not None:
        scene.lights = [light.copy() for light in request.lights]
    apply_relief_options(scene, request.relief, request.preset)
    apply_params(scene, request.params, names, registry)
    return scene, names


def orbit_camera(scene: Scene, assets, spec: tuple[float, float, float]):
    """An :class:`OrbitCamera` at (azimuth, elevation, distance) around the scene's centre,
    with the scene camera's field of view (else the default framing's)."""
    from bumptool.render.assets import scene_bounds
    from bumptool.render.camera import FRAMING_FOV, OrbitCamera

    lo, hi = scene_bounds(scene, assets)
    center = (lo + hi) / 2.0
    fov = getattr(scene.camera, "fov", None) or FRAMING_FOV
    azimuth, elevation, distance = spec
    return OrbitCamera(
        target=tuple(float(c) for c in center), azimuth=azimuth, elevation=elevation, distance=distance, fov=fov
    )


def effective_camera(scene: Scene, assets, spec: tuple[float, float, float] | None, size: tuple[int, int]):
    """The camera a render uses: ``--camera``, the scene's own, or the one framing the scene."""
    from bumptool.render.assets import scene_bounds
    from bumptool.render.camera import frame_bounds

    if spec is not None:
        return orbit_camera(scene, assets, spec)
    if scene.camera is not None:
        return scene.camera
    lo, hi = scene_bounds(scene, assets)
    return frame_bounds(lo, hi, size[0] / size[1])


# ---------------------------------------------------------------------------------- render
@dataclass
class RenderOutcome:
    """A finished render: the image to save and one :class:`RenderResult` summary per technique."""

    image: np.ndarray
    results: list[dict[str, Any]]
    notices: list[str]
    gl_renderer: str
    gl_error: str
    camera: dict[str, Any]
    columns: int | None = None

    def summary(self, all_techniques: bool) -> dict[str, Any]:
        """One JSON object: the technique's own keys, or with ``all_techniques``
        ``technique: "all"`` and a ``techniques`` list holding one such object per technique."""
        if not all_techniques:
            data = dict(self.results[0])
            data.update(gl_error=self.gl_error, camera=self.camera)
            return data
        first = self.results[0]
        return {
            "technique": ALL,
            "size": first["size"],
            "image_size": [int(self.image.shape[1]), int(self.image.shape[0])],
            "columns": self.columns,
            "frames": first["frames"],
            "gl_renderer": self.gl_renderer,
            "gpu_ms_representative": first["gpu_ms_representative"],
            "gl_error": self.gl_error,
            "camera": self.camera,
            "techniques": self.results,
        }


def _summary(result, renderer, request: RenderRequest, error: str | None = None) -> dict[str, Any]:
    data = result.summary()
    data["samples"] = request.samples
    data["anisotropy"] = renderer.anisotropy
    data["gpu_ms_representative"] = not is_software(renderer.gl_renderer)
    data["error"] = error
    return data


def _failed_summary(name: str, renderer, request: RenderRequest, error: str) -> dict[str, Any]:
    return {
        "technique": name,
        "size": list(request.size),
        "frames": 0,
        "cpu_ms_median": None,
        "gpu_ms_median": None,
        "frame_ms_median": None,
        "primitives": 0,
        "gl_renderer": renderer.gl_renderer,
        "objects": [],
        "samples": request.samples,
        "anisotropy": renderer.anisotropy,
        "gpu_ms_representative": not is_software(renderer.gl_renderer),
        "error": error,
    }


def render(
    request: RenderRequest,
    registry=None,
    ctx=None,
    progress: Progress | None = None,
    prepared: tuple[Scene, list[str]] | None = None,
) -> RenderOutcome:
    """Render ``request`` headless (EGL unless ``ctx`` is given) and return the outcome.
    ``prepared``: what :func:`build_scene` returned for it (else it is called here).

    One technique (or the scene's own): the image of the last of ``frames`` frames. ``all``:
    each registered technique rendered the same way, then laid side by side with labels
    (:func:`bumptool.render.headless.side_by_side`); a technique that cannot run here gets a
    panel saying why and a notice. A single named technique that cannot run raises InputError.
    """
    from bumptool.render import headless
    from bumptool.render.assets import AssetCache
    from bumptool.render.programs import TechniqueUnavailable
    from bumptool.render.registry import default_registry

    registry = registry if registry is not None else default_registry()
    scene, names = prepared if prepared is not None else build_scene(request, registry)
    assets = AssetCache()
    camera = effective_camera(scene, assets, request.camera, request.size)
    own_context = ctx is None
    if own_context:
        ctx = headless.create_context()
    renderer = make_renderer(ctx, registry, assets, request.anisotropy)
    try:
        max_samples = int(getattr(ctx, "max_samples", 0) or 0)
        if request.samples > max(max_samples, 1):
            raise InputError(f"--samples: this context supports at most {max_samples} samples, got {request.samples}")
        everything = request.technique == ALL
        draw_as = names if everything else [request.technique]
        notices: list[str] = list(scene.notices)
        images, labels, results = [], [], []
        for index, name in enumerate(draw_as):
            if progress is not None:
                progress(index, len(draw_as), f"rendering {name or 'scene'}")
            if name is not None:
                usable, reason = renderer.technique_status(name)
                if not usable:
                    if not everything:
                        raise TechniqueUnavailable(one_line(reason))
                    notices.append(f"technique {name!r} cannot run here: {one_line(reason)}")
                    images.append(headless.failed_panel(request.size, f"{name}: {reason}"))
                    labels.append(name)
                    results.append(_failed_summary(name, renderer, request, reason))
                    continue
            result = headless.render_frames(
                renderer, scene, request.size, technique=name, camera=camera,
                frames=request.frames, samples=request.samples,
            )
            for obj in result.objects:
                if obj.get("error"):
                    notices.append(f"object {obj['name']!r} ({obj['technique']}): {one_line(obj['error'])}")
            images.append(result.image)
            labels.append(name or "scene")
            results.append(_summary(result, renderer, request))
        if everything:  # a labelled error panel for every technique whose plugin failed earlier
            for name, reason in registry.unavailable():
                notices.append(f"technique {name!r} is unavailable: {one_line(reason)}")
                images.append(headless.failed_panel(request.size, f"{name}: {reason}"))
                labels.append(name)
                results.append(_failed_summary(name, renderer, request, reason))
        if progress is not None:
            progress(len(draw_as), len(draw_as), "done")
        if everything:
            image = headless.side_by_side(images, [_label(registry, n) for n in labels], columns=request.columns)
        else:
            image = images[0]
        gl_error = str(ctx.error)
        for notice in renderer.assets.notices:
            if notice not in notices:
                notices.append(notice)
        return RenderOutcome(
            image=image,
            results=results,
            notices=notices,
            gl_renderer=renderer.gl_renderer,
            gl_error=gl_error,
            camera=camera.to_dict(),
            columns=request.columns if everything else None,
        )
    finally:
        renderer.release()
        if own_context:
            ctx.release()


def one_line(message: str) -> str:
    """A (compile) error on one line: its heading and first log line; the rest is counted."""
    lines = [line.strip() for line in str(message).splitlines() if line.strip()]
    if len(lines) <= 1:
        return lines[0] if lines else ""
    text = f"{lines[0]} {lines[1]}"
    if len(lines) > 2:
        text += f" (+{len(lines) - 2} more lines; `bumptool plugins` shows the whole log)"
    return text


def _label(registry, name: str) -> str:
    try:
        technique = registry.get(name)
    except InputError:
        return name
    return f"{name}: {technique.label}" if technique.label and technique.label != name else name


# ----------------------------------------------------------------------------------- bench
FLOOR = "floor"  # bench's row for clear + one full-screen constant quad + read-back


def bench(
    source: Path | None = None,
    size: tuple[int, int] = DEFAULT_SIZE,
    frames: int = 10,
    *,
    baseline: str = DEFAULT_TECHNIQUE,
    techniques: Sequence[str] | None = None,
    rounds: int = 1,
    samples: int = 0,
    anisotropy: float | None = None,
    throughput: bool = False,
    vs_pyrender: bool = False,
    peer_python: Path | None = None,
    device: int | str | None = None,
    registry=None,
    ctx=None,
    progress: Progress | None = None,
    relief: tuple[float, float | None] | None = None,
    preset: str | None = None,
    shading: str | None = None,
    textures: Mapping[str, Path] | None = None,
    normal_convention: str | None = None,
) -> list[dict[str, Any]]:
    """Render ``frames`` frames of the scene with each technique (``techniques``, default every
    registered one; same camera and lights), then the :data:`FLOOR` row (clear, one full-screen
    quad with a constant shader, read-back, at ``size``) and with ``vs_pyrender`` the
    ``pyrender`` and ``pyrender_normal`` rows (:mod:`bumptool.render.peer_pyrender`), all in one
    run; ``rounds`` times over, interleaved (every row's frames of round 1, then of round 2, ...),
    so a change in the machine's load reaches every row alike.

    Returns one summary per row (as ``render --json``: medians, p95 and every frame's ms over
    all rounds) with ``cpu_ratio``, ``gpu_ratio``, ``frame_ratio`` (its median over
    ``baseline``'s; None without a usable baseline), ``floor_ratio`` (frame ms over the
    floor's), ``rounds`` and ``loadavg``. With ``throughput`` each bumptool row also draws
    ``frames`` frames back to back without read-back per round: ``fps_throughput`` (what a
    window without vsync could show; on a real GPU the figure to hold against FPS targets).
    A technique that cannot run here has ``error`` set and no timings.
    ``progress(done, total, message)`` counts frames.
    """
    import contextlib
    import tempfile

    from bumptool.render import headless, peer_pyrender
    from bumptool.render.assets import AssetCache
    from bumptool.render.registry import default_registry

    registry = registry if registry is not None else default_registry()
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 1 <= rounds <= 1000:
        raise InputError(f"--rounds: must be an integer in 1..1000, got {rounds!r}")
    rows = {*registry.names(), FLOOR, *(("pyrender", "pyrender_normal") if vs_pyrender else ())}
    if baseline not in rows:
        raise InputError(f"--baseline {baseline!r} is not a registered technique or a bench row (known: {', '.join(sorted(rows))})")
    request = RenderRequest(
        source=source, technique=ALL, size=size, frames=frames, samples=samples, anisotropy=anisotropy,
        relief=relief, preset=preset, shading=shading, textures=dict(textures or {}),
        normal_convention=normal_convention,
    )
    scene, names = build_scene(request, registry)  # every input checked before GL starts
    if techniques is not None:
        names = [name for name in techniques if registry.get(name)]
    python = peer_pyrender.require_python(peer_python) if vs_pyrender else None
    assets = AssetCache()
    camera = effective_camera(scene, assets, request.camera, request.size)
    own_context = ctx is None
    if own_context:
        ctx = headless.create_context(device=device)
    renderer = make_renderer(ctx, registry, assets, request.anisotropy)
    total = (len(names) + 1 + (2 if vs_pyrender else 0)) * frames * rounds
    done = [0]

    def tick(message: str):
        if progress is not None:
            progress(done[0], total, message)

        def on_frame(_index: int) -> None:
            done[0] += 1
            if progress is not None:
                progress(done[0], total, message)

        return on_frame

    merged: dict[str, headless.RenderResult] = {}
    extra = frames if throughput else 0

    def add(name: str, result) -> None:
        if name not in merged:
            merged[name] = result
            return
        into = merged[name]
        into.cpu_ms += result.cpu_ms
        into.gpu_ms += result.gpu_ms  # saturated frames are already left out
        into.frame_ms += result.frame_ms
        into.throughput_ms += result.throughput_ms
        into.image, into.primitives, into.objects = result.image, result.primitives, result.objects

    failed: dict[str, str] = {}
    peer = None
    try:
        with contextlib.ExitStack() as stack:
            max_samples = int(getattr(ctx, "max_samples", 0) or 0)
            if request.samples > max(max_samples, 1):
                raise InputError(f"--samples: this context supports at most {max_samples} samples, got {request.samples}")
            if python is not None:
                folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bumptool-peer-")))
                device_info = headless.context_device(ctx)
                job = peer_pyrender.export_job(scene, renderer, camera, request.size, frames, folder)
                peer = peer_pyrender.PeerRun(job, python, device_info["index"] if device_info else None)
            for round_index in range(rounds):
                of = f" (round {round_index + 1}/{rounds})" if rounds > 1 else ""
                for name in names:
                    usable, reason = renderer.technique_status(name)
                    if not usable:
                        failed[name] = reason
                        done[0] += frames
                        continue
                    add(name, headless.render_frames(
                        renderer, scene, request.size, technique=name, camera=camera, frames=frames,
                        samples=samples, on_frame=tick(f"bench {name}{of}"), throughput_frames=extra,
                    ))
                add(FLOOR, headless.render_floor(
                    ctx, request.size, frames, samples, on_frame=tick(f"bench {FLOOR}{of}"), renderer=renderer,
                    throughput_frames=extra,
                ))
                if peer is not None:
                    tick(f"bench pyrender, in its venv{of}")
                    peer.run()
                    done[0] += 2 * frames
            if progress is not None:
                progress(total, total, "done")
    finally:
        renderer.release()
        if own_context:
            ctx.release()
    results: list[dict[str, Any]] = []
    for name in [*names, FLOOR]:
        if name in failed:
            results.append(_failed_summary(name, renderer, request, failed[name]))
        else:
            results.append(_summary(merged[name], renderer, request))
    if peer is not None:
        results.extend(peer.rows())
    load = [round(v, 2) for v in os.getloadavg()] if hasattr(os, "getloadavg") else None
    base = next((r for r in results if r["technique"] == baseline and not r.get("error")), None)
    floor_ms = next((r["frame_ms_median"] for r in results if r["technique"] == FLOOR), None)
    for entry in results:
        for key in ("cpu", "gpu", "frame"):
            value, reference = entry.get(f"{key}_ms_median"), base and base.get(f"{key}_ms_median")
            entry[f"{key}_ratio"] = (value / reference) if value is not None and reference else None
        value = entry.get("frame_ms_median")
        entry["floor_ratio"] = value / floor_ms if value is not None and floor_ms else None
        entry["baseline"] = baseline if base is not None else None
        entry["rounds"] = rounds
        entry["loadavg"] = load  # the machine's load when the run ended: how noisy its figures are
    return results


def timing_note(gl_renderer: str) -> str | None:
    """The caveat to print next to GPU ms on a software renderer, else None."""
    return GPU_MS_NOTE.format(renderer=gl_renderer) if is_software(gl_renderer) else None


# --------------------------------------------------------------------------------- plugins
def plugin_report(compile_shaders: bool = True, registry=None, ctx=None) -> tuple[list[dict[str, Any]], list[str]]:
    """Every plugin as a dict (name, module, distribution, version, hooks, techniques, status,
    error, errors), and notices. With ``compile_shaders`` every technique is also compiled on a
    headless context, so shader errors show as failures (with file:line); when no context can
    be made, a notice says the shaders were not checked."""
    from bumptool.render.registry import default_registry

    registry = registry if registry is not None else default_registry()
    notices: list[str] = []
    if compile_shaders and registry.techniques:
        from bumptool.render import headless

        own_context = ctx is None
        try:
            if own_context:
                ctx = headless.create_context()
        except headless.RenderUnavailable as error:
            notices.append(f"shaders not checked: {error}")
            ctx = None
        if ctx is not None:
            renderer = make_renderer(ctx, registry)
            try:
                renderer.check_techniques()  # failures are recorded on their plugins
            finally:
                renderer.release()
                if own_context:
                    ctx.release()
    return registry.to_list(), notices


__all__ = [
    "ALL",
    "RenderOutcome",
    "RenderRequest",
    "apply_params",
    "bench",
    "build_scene",
    "check_out_path",
    "scene_inputs",
    "effective_camera",
    "load_source",
    "orbit_camera",
    "plugin_report",
    "render",
    "techniques_drawn",
    "timing_note",
    "write_image",
]
