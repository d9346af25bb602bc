"""displacement: hardware tessellation (patches of 3) displaced by the height map (built-in plugin)."""

from __future__ import annotations

import math

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir

MAX_LEVEL = 64  # GL's guaranteed minimum of GL_MAX_TESS_GEN_LEVEL


def tess_triangles(level: int) -> int:
    """Triangles one triangle becomes with every level = ``level`` (equal spacing)."""
    n = max(int(level), 1)
    return (3 * n * n) // 2 if n % 2 == 0 else (3 * n * n - 1) // 2


def level_range(faces: int, min_triangles: float, max_triangles: float, max_level: int = MAX_LEVEL) -> tuple[int, int]:
    """(level_min, level_max) keeping ``faces`` faces within the budget (as levels.glsl does)."""
    faces = max(int(faces), 1)
    lo = math.ceil(math.sqrt((min_triangles / faces + 0.5) / 1.5) - 1e-4)
    hi = math.floor(math.sqrt((max_triangles / faces) / 1.5) + 1e-4)
    lo = min(max(lo, 1), max_level)
    hi = min(max(hi, 1), max_level)
    return lo, max(hi, lo)


def describe(params, face_count):
    lo, hi = level_range(face_count, params["min_triangles"], params["max_triangles"])
    return {
        "tess levels": f"{lo}-{hi}",
        "triangles": f"{face_count * tess_triangles(lo)}-{face_count * tess_triangles(hi)}",
    }


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="displacement",
            label="Displacement (tessellation)",
            description=(
                "Hardware tessellation of 3-vertex patches; levels between a minimum and maximum "
                "derived from the face count and a triangle budget, interpolated by camera "
                "distance, outer levels per edge (crack-free); vertices moved along the normal onto "
                "the object's relief, by (h - midlevel) x depth; normals recomputed with Blinn's "
                "method from the same relief."
            ),
            shader_dir=shaders_dir() / "techniques" / "displacement",
            vertex="displacement.vert",
            tess_control="displacement.tesc",
            tess_evaluation="displacement.tese",
            fragment="displacement.frag",
            params=(
                Param(
                    "height_scale",
                    "float",
                    None,
                    min=0.0,
                    max=0.5,
                    step=0.001,
                    label="Height scale (override)",
                    group="Relief",
                    help="Unset: the object's relief depth. Set: the relief depth in world units; "
                    "the same meaning as in parallax.",
                ),
                Param(
                    "midlevel",
                    "float",
                    None,
                    min=0.0,
                    max=1.0,
                    step=0.01,
                    label="Midlevel (override)",
                    group="Relief",
                    help="Unset: the object's midlevel. Set: the height that stays on the mesh "
                    "(0 raises the relief out, 1 carves it in).",
                ),
                Param("min_triangles", "int", 5000, min=1, max=10_000_000, step=1000, label="Min triangles", group="Tessellation budget"),
                Param("max_triangles", "int", 500_000, min=1, max=10_000_000, step=1000, label="Max triangles", group="Tessellation budget"),
                Param("lod_near", "float", 2.0, min=0.0, max=1000.0, step=0.1, label="LOD near distance", group="Tessellation budget", help="At this camera distance or closer: the maximum level."),
                Param("lod_far", "float", 20.0, min=0.0, max=1000.0, step=0.1, label="LOD far distance", group="Tessellation budget", help="At this camera distance or farther: the minimum level."),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height", "welded"}),
            primitive="patches",
            patch_vertices=3,
            min_gl=410,
            order=50,
            debug_views=("tess_level",),
            describe=describe,
        )
    )
