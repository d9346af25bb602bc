"""pyrender as a peer in ``bench --vs-pyrender``: export the scene, render it with pyrender in its own venv, time it.

pyrender pins PyOpenGL 3.1.0, so it lives in its own environment (``make peers`` creates
``.peers/pyrender``) and never in bumptool's. The host side (:func:`bench_rows`) writes the
scene's meshes (with their tangents, UVs scaled by the repetitions), diffuse and normal maps as
``.npy`` files into a temporary folder and passes a small JSON job on stdin to this very file,
run with the peer venv's python; the peer side (:func:`main`) imports only the standard library,
numpy and pyrender, renders the frames offscreen through EGL (``PYOPENGL_PLATFORM=egl``) with
pyrender's stock ``OffscreenRenderer.render`` (which resolves its fixed 4x MSAA and reads the
colour and depth buffers back) and prints the per-frame times as JSON.

The job: ``size`` [w, h], ``frames``, ``variants`` (``"plain"``: base colour maps only;
``"normal"``: with normal maps and the exported tangents), ``objects`` (mesh ``.npz`` with
positions, normals, uvs, tangents, faces; 4x4 ``model``; ``diffuse``/``normal`` ``.npy``),
``lights`` (position, colour, pyrender intensity), ``camera`` (4x4 pose, yfov radians, aspect,
znear, zfar), ``ambient``, ``background`` and optionally ``image_dir`` (the last frame of each
variant is saved there as ``<variant>.npy``).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

PEER = "pyrender"
ENV_PYTHON = "BUMPTOOL_PYRENDER_PYTHON"  # the peer venv's python, where it is not .peers/pyrender
PEER_DIR = Path(".peers") / "pyrender"
VARIANTS = {"plain": "pyrender", "normal": "pyrender_normal"}  # job variant -> bench row
PEER_MSAA = 4  # pyrender's OffscreenRenderer always renders into a 4x multisampled framebuffer
MAKE_HINT = "create it with `make peers` (a venv with pyrender in .peers/pyrender)"


# ------------------------------------------------------------------------------------- host
def find_python(explicit: str | Path | None = None) -> Path | None:
    """The peer venv's python: ``explicit``, ``$BUMPTOOL_PYRENDER_PYTHON``, else
    ``.peers/pyrender/bin/python`` in the bumptool checkout or the current folder."""
    candidates: list[Path] = []
    if explicit:
        candidates.append(Path(explicit))
    elif os.environ.get(ENV_PYTHON, "").strip():
        candidates.append(Path(os.environ[ENV_PYTHON].strip()))
    else:
        checkout = Path(__file__).resolve().parents[2]
        candidates += [checkout / PEER_DIR / "bin" / "python", Path.cwd() / PEER_DIR / "bin" / "python"]
    return next((c for c in candidates if c.is_file() and os.access(c, os.X_OK)), None)


def require_python(explicit: str | Path | None = None) -> Path:
    """:func:`find_python`, or InputError saying how to make the peer venv."""
    from bumptool.errors import InputError

    python = find_python(explicit)
    if python is None:
        where = explicit or os.environ.get(ENV_PYTHON, "").strip()
        found = f" ({where} is not an executable python)" if where else ""
        raise InputError(f"--vs-pyrender: the pyrender peer environment is missing{found}; {MAKE_HINT}")
    return python


def _camera(view, projection) -> dict[str, Any]:
    import numpy as np

    p = np.asarray(projection, float)
    near = p[2, 3] / (p[2, 2] - 1.0)
    far = p[2, 3] / (p[2, 2] + 1.0)
    return {
        "pose": np.linalg.inv(np.asarray(view, float)).tolist(),
        "yfov": float(2.0 * np.arctan(1.0 / p[1, 1])),
        "aspect": float(p[1, 1] / p[0, 0]),
        "znear": float(near),
        "zfar": float(far),
    }


def _uint8(image):
    import numpy as np

    image = np.asarray(image)
    if image.dtype != np.uint8:
        image = (np.clip(image, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    return np.ascontiguousarray(image[..., :3])


def export_job(scene, renderer, camera, size: tuple[int, int], frames: int, folder: Path,
               variants=tuple(VARIANTS), image_dir: Path | None = None) -> dict[str, Any]:
    """Write the visible objects' meshes and maps into ``folder`` and return the job.

    Meshes come from the renderer's asset cache (the same arrays bumptool draws); the UVs are
    multiplied by each object's repetitions (pyrender has no UV transform). Lights keep their
    positions and colours; pyrender's point lights fall off as 1/d² and its Lambert term is
    albedo/π, bumptool's lights by their attenuation with albedo·N·L, so each intensity is
    scaled by π·d²/attenuation(d) at the scene centre's distance d: the same diffuse brightness
    there. The GGX roughness matching the Blinn-Phong shininess s is (2 / (s + 2))^(1/4).
    """
    import numpy as np

    from bumptool.render.assets import load_colour, scene_bounds

    folder = Path(folder)
    view, projection, _eye = renderer.camera_matrices(scene, camera, size[0] / size[1])
    objects = []
    for index, obj in enumerate(o for o in scene.objects if o.visible):
        mesh = renderer.assets.mesh(obj)
        path = folder / f"mesh{index}.npz"
        np.savez(
            path,
            positions=mesh.positions.astype(np.float32),
            normals=mesh.normals.astype(np.float32),
            uvs=(mesh.uvs * np.asarray(obj.repetitions, np.float32)).astype(np.float32),
            tangents=mesh.tangents.astype(np.float32),
            faces=mesh.faces.astype(np.uint32),
        )
        entry: dict[str, Any] = {"name": obj.name, "mesh": str(path), "model": obj.transform.matrix().tolist()}
        sources = renderer.assets.texture_sources(obj, frozenset({"diffuse", "normal"}))
        for role in ("diffuse", "normal"):
            if role in sources:
                image_path = folder / f"{role}{index}.npy"
                np.save(image_path, _uint8(load_colour(sources[role])))
                entry[role] = str(image_path)
        objects.append(entry)
    lo, hi = scene_bounds(scene, renderer.assets)
    centre = (lo + hi) / 2.0
    lights = []
    for light in scene.lights:
        d = float(np.linalg.norm(np.asarray(light.position, float) - centre))
        kc, kl, kq = light.attenuation
        falloff = kc + kl * d + kq * d * d
        lights.append({
            "position": list(map(float, light.position)),
            "colour": list(map(float, light.colour)),
            "intensity": float(light.intensity) * math.pi * d * d / max(falloff, 1e-9),
        })
    lighting = scene.lighting
    job = {
        "size": [int(size[0]), int(size[1])],
        "frames": int(frames),
        "variants": list(variants),
        "objects": objects,
        "lights": lights,
        "camera": _camera(view, projection),
        "ambient": [float(lighting.ambient * c) for c in lighting.ambient_colour],
        "roughness": float((2.0 / (lighting.shininess + 2.0)) ** 0.25),
        "background": [*map(float, scene.background), 1.0],
    }
    if image_dir is not None:
        job["image_dir"] = str(image_dir)
    return job


def run_job(job: dict[str, Any], python: Path, device: int | None = None, timeout: float | None = None) -> dict[str, Any]:
    """Run the peer on ``job``; its JSON answer. RuntimeError with its last stderr line on failure."""
    env = dict(os.environ, PYOPENGL_PLATFORM="egl")
    if device is not None:
        env["EGL_DEVICE_ID"] = str(device)  # pyrender's own switch; the same eglQueryDevicesEXT order
    try:
        result = subprocess.run(  # -I: this file's folder (bumptool.render) is not put on sys.path
            [str(python), "-I", str(Path(__file__).resolve())], input=json.dumps(job), capture_output=True,
            text=True, env=env, timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"pyrender peer: no answer within {timeout:g} s") from None
    if result.returncode != 0:
        lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
        raise RuntimeError(f"pyrender peer failed: {lines[-1] if lines else f'exit code {result.returncode}'}")
    try:
        return json.loads(result.stdout)
    except ValueError:
        raise RuntimeError(f"pyrender peer: its answer is not JSON ({result.stdout[:80]!r})") from None


def peer_row(name: str, size: tuple[int, int], frame_ms: Sequence[float], gl_renderer: str = "",
             version: str | None = None, error: str | None = None) -> dict[str, Any]:
    """One ``bench`` row for the peer (the keys of its other rows; CPU and GPU ms are None:
    pyrender's ``render`` is timed as a whole, read-back included)."""
    import statistics

    from bumptool.render.headless import percentile

    return {
        "technique": name,
        "size": list(size),
        "frames": len(frame_ms),
        "cpu_ms_median": None,
        "gpu_ms_median": None,
        "frame_ms_median": statistics.median(frame_ms) if frame_ms else None,
        "cpu_ms_p95": None,
        "gpu_ms_p95": None,
        "frame_ms_p95": percentile(frame_ms, 95),
        "frame_ms_min": min(frame_ms) if frame_ms else None,
        "gpu_ms_note": "n/a (pyrender: timed as a whole)",
        "frame_ms_frames": [round(v, 4) for v in frame_ms],
        "fps_throughput": None,
        "primitives": None,
        "gl_renderer": gl_renderer,
        "egl_device": None,
        "objects": [],
        "samples": PEER_MSAA,
        "anisotropy": None,
        "gpu_ms_representative": False,
        "peer_version": version,
        "error": error,
    }


PEER_TIMEOUT = 600.0  # seconds for one run of the peer (start-up, two variants, all frames): a hang ends


class PeerRun:
    """The peer's frames over one or more runs of the same job (bench's interleaved rounds)."""

    def __init__(self, job: dict[str, Any], python: Path, device: int | None = None):
        self.job, self.python, self.device = job, python, device
        self.frame_ms: dict[str, list[float]] = {name: [] for name in VARIANTS.values()}
        self.gl_renderer: str = ""
        self.version: str | None = None
        self.error: str | None = None

    def run(self) -> None:
        """Run the job once more and add its frames (after a failure, nothing more is run)."""
        if self.error is not None:
            return
        try:
            answer = run_job(self.job, self.python, self.device, timeout=PEER_TIMEOUT)
        except RuntimeError as error:
            self.error = str(error)
            return
        self.gl_renderer, self.version = answer.get("gl_renderer", ""), answer.get("version")
        for result in answer["results"]:
            self.frame_ms[VARIANTS[result["variant"]]].extend(float(v) for v in result["frame_ms"])

    def rows(self) -> list[dict[str, Any]]:
        size = tuple(self.job["size"])
        if self.error is not None:
            return [peer_row(name, size, [], error=self.error) for name in VARIANTS.values()]
        return [peer_row(name, size, ms, self.gl_renderer, self.version) for name, ms in self.frame_ms.items()]


# ------------------------------------------------------------------------------------- peer
def _build_scene(job: dict[str, Any], variant: str):
    import numpy as np
    import pyrender

    scene = pyrender.Scene(ambient_light=job["ambient"], bg_color=job["background"])
    for entry in job["objects"]:
        data = np.load(entry["mesh"])
        material: dict[str, Any] = {"metallicFactor": 0.0, "roughnessFactor": job["roughness"], "doubleSided": True}
        if "diffuse" in entry:
            material["baseColorTexture"] = pyrender.Texture(source=np.load(entry["diffuse"]), source_channels="RGB")
        with_normal = variant == "normal" and "normal" in entry
        if with_normal:
            material["normalTexture"] = pyrender.Texture(source=np.load(entry["normal"]), source_channels="RGB")
        primitive = pyrender.Primitive(
            positions=data["positions"], normals=data["normals"], texcoord_0=data["uvs"],
            tangents=data["tangents"] if with_normal else None, indices=data["faces"],
            material=pyrender.MetallicRoughnessMaterial(**material),
        )
        scene.add(pyrender.Mesh([primitive]), pose=np.asarray(entry["model"], float))
    for light in job["lights"]:
        pose = np.eye(4)
        pose[:3, 3] = light["position"]
        scene.add(pyrender.PointLight(color=light["colour"], intensity=light["intensity"]), pose=pose)
    camera = job["camera"]
    scene.add(
        pyrender.PerspectiveCamera(yfov=camera["yfov"], aspectRatio=camera["aspect"], znear=camera["znear"], zfar=camera["zfar"]),
        pose=np.asarray(camera["pose"], float),
    )
    return scene


def main() -> None:
    """The peer: read a job on stdin, render each variant's frames, print the times as JSON."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    job = json.load(sys.stdin)
    import numpy as np
    import pyrender

    width, height = job["size"]
    renderer = pyrender.OffscreenRenderer(width, height)
    flags = pyrender.RenderFlags.SKIP_CULL_FACES  # bumptool draws without culling too
    results = []
    try:
        for variant in job["variants"]:
            scene = _build_scene(job, variant)
            renderer.render(scene, flags)  # warm-up: uploads meshes and textures, compiles shaders
            frame_ms = []
            colour = None
            for _ in range(max(1, int(job["frames"]))):
                start = time.perf_counter()
                colour, _depth = renderer.render(scene, flags)
                frame_ms.append((time.perf_counter() - start) * 1000.0)
            if job.get("image_dir"):
                np.save(Path(job["image_dir"]) / f"{variant}.npy", np.ascontiguousarray(colour))
            results.append({"variant": variant, "frame_ms": frame_ms})
        gl_renderer = ""
        try:
            from OpenGL.GL import GL_RENDERER, glGetString

            renderer._platform.make_current()
            gl_renderer = (glGetString(GL_RENDERER) or b"").decode(errors="replace")
            renderer._platform.make_uncurrent()
        except Exception:  # noqa: BLE001 - the name is a nicety
            pass
    finally:
        renderer.delete()
    print(json.dumps({"version": pyrender.__version__, "gl_renderer": gl_renderer, "results": results}))


if __name__ == "__main__":
    main()
