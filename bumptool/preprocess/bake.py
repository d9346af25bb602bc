"""`bake mesh`: load a mesh file, unwrap UVs where needed, add MikkTSpace tangents, write a GLB.

Per mesh of the file (a scene's meshes stay separate):

- UVs: ``unwrap="auto"`` unwraps (xatlas, see ``unwrap.py``) only when the UVs are missing or
  unusable (see :func:`uv_problem`); ``"always"`` unwraps every mesh; ``"never"`` keeps the
  file's UVs and raises ``InputError`` for a mesh without UVs (or with NaN/Inf UVs, which no
  valid file can carry); other UV problems become a note in the report.
- Normals: the file's when present, else ``geometry.vertex_normals`` (angle-weighted, the default ``render`` uses too).
- Tangents: a TANGENT attribute of the file is kept as it is (``tangents="keep"``, the default)
  unless the UVs are unwrapped anew or the tangents are unusable (non-finite or zero); otherwise,
  and with ``tangents="regenerate"``, MikkTSpace (``tangents.generate_tangents``), fed the v-up
  UVs, i.e. (u, 1 - v) of a glTF file. Degenerate UV triangles are counted in the report, not
  fatal.

The report (a JSON-ready dict) has ``faces``, ``vertices_in``, ``vertices_out``, ``uv_charts``,
``unwrapped``, ``mirrored_triangles``, ``degenerate_uv_triangles``, ``seconds`` (totals over
the meshes), ``meshes`` (the same per mesh, with more detail, and ``tangents``: "file" or
"MikkTSpace"), ``input``, ``output`` and ``notes`` (the loader's notices about the file first:
missing textures, material inputs the renderer does not use, ...).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bumptool.errors import InputError, OutputError, check_choice
from bumptool.fileio import check_input_file, check_output_path
from bumptool.preprocess.choices import TANGENT_MODES, UNWRAP_MODES
from bumptool.preprocess.geometry import face_areas, weld
from bumptool.preprocess.mesh import MeshData

#: progress(done, total, message); ``done``/``total`` in faces of the current mesh's unwrap.
ProgressCallback = Callable[[int, int, str], None]

#: UVs are unusable when at least this fraction of the surface lies on zero-area UV triangles.
DEGENERATE_AREA_LIMIT = 0.10
#: a UV triangle is "zero-area" below this fraction of the UV bounding box's area.
ZERO_UV_AREA = 1e-10


def uv_problem(mesh: MeshData) -> str | None:
    """Why ``mesh``'s UVs cannot be used (a short phrase), or None when they can.

    Unusable: no UVs; NaN or infinite UVs; all UVs (of the vertices faces use) equal; or at
    least ``DEGENERATE_AREA_LIMIT`` of the surface area on UV triangles with zero area (below
    ``ZERO_UV_AREA`` of the UV bounding box). A few degenerate UV triangles are fine: they are
    counted in the report.
    """
    if mesh.uvs is None:
        return "the file has no UVs"
    in_use = np.zeros(mesh.vertex_count, dtype=bool)
    in_use[mesh.faces.reshape(-1)] = True
    used = mesh.uvs[in_use]
    if not np.isfinite(used).all():
        return "some UVs are NaN or infinite"
    extent = np.ptp(used.astype(np.float64), axis=0)
    if extent.max() <= 0:
        return "all UVs are equal"
    uv_area = face_areas(mesh.uvs, mesh.faces)
    area = face_areas(mesh.positions, mesh.faces)
    total = area.sum()
    zero = uv_area <= ZERO_UV_AREA * max(extent[0] * extent[1], extent.max() ** 2 * 1e-6)
    fraction = float(area[zero].sum() / total) if total > 0 else float(zero.mean())
    if fraction >= DEGENERATE_AREA_LIMIT:
        return f"{fraction:.0%} of the surface has zero-area UV triangles"
    return None


def count_uv_charts(mesh: MeshData) -> int:
    """The number of UV islands: faces connected through corners with equal position and UV."""
    if mesh.uvs is None or mesh.face_count == 0:
        return 0
    from bumptool.preprocess.unwrap import chart_labels

    ids = weld(np.concatenate([mesh.positions, mesh.uvs], axis=1))
    face_charts, _ = chart_labels(ids[mesh.faces.astype(np.int64)], int(ids.max()) + 1)
    return int(len(np.unique(face_charts)))


def _has_textures(material) -> bool:
    return any(
        getattr(material, attr, None) is not None
        for attr in ("base_color_texture", "normal_texture", "metallic_roughness_texture",
                     "occlusion_texture", "emissive_texture", "height_texture")
    )


def bake_mesh(
    mesh: MeshData,
    *,
    unwrap: str = "auto",
    tangents: str = "keep",
    progress: ProgressCallback | None = None,
    path: str | Path | None = None,
) -> tuple[MeshData, dict]:
    """Bake one mesh: UVs (kept or unwrapped), normals, tangents (the file's, else MikkTSpace).

    Returns the output mesh and its report entry. ``path`` names the file in errors.
    """
    from bumptool.preprocess import tangents as tangent_module
    from bumptool.preprocess import unwrap as unwrap_module

    check_choice("unwrap", unwrap, UNWRAP_MODES)
    check_choice("tangents", tangents, TANGENT_MODES)
    notes: list[str] = []
    entry: dict = {
        "name": mesh.name,
        "faces": mesh.face_count,
        "vertices_in": mesh.vertex_count,
        "normals": "file" if mesh.extras.get("normals_from_file", mesh.normals is not None)
        else "computed (angle-weighted)",
    }
    if mesh.normals is None:
        from bumptool.preprocess.geometry import vertex_normals

        mesh = mesh.copy(normals=vertex_normals(mesh.positions, mesh.faces))
    problem = uv_problem(mesh)
    if unwrap == "never" and problem is not None:
        if mesh.uvs is None or not np.isfinite(mesh.uvs).all():
            raise InputError(
                f"mesh '{mesh.name}': {problem}, and --unwrap never was given "
                "(use --unwrap auto to unwrap it with xatlas)",
                path,
            )
        notes.append(f"mesh '{mesh.name}': UVs kept as --unwrap never asks, although {problem}")
    do_unwrap = unwrap == "always" or (unwrap == "auto" and problem is not None)
    entry["unwrapped"] = do_unwrap
    if do_unwrap:
        entry["unwrap_reason"] = "--unwrap always" if unwrap == "always" else problem
        if _has_textures(mesh.material):
            notes.append(
                f"mesh '{mesh.name}': its material's textures were made for the old UVs and "
                "will not line up with the new ones"
            )

        def report_progress(done: int, total: int, message: str) -> None:
            if progress is not None:
                progress(done, total, f"{mesh.name}: {message}")

        info: dict = {}
        start = time.perf_counter()
        try:
            vmap, faces, uvs, charts = unwrap_module.unwrap(
                mesh.positions, mesh.faces, progress=report_progress, info=info
            )
        except unwrap_module.UnwrapError as error:
            raise unwrap_module.UnwrapError(
                f"mesh '{mesh.name}' could not be unwrapped: {error.problem}", path
            ) from None
        entry["unwrap_seconds"] = round(time.perf_counter() - start, 3)
        entry["unwrap_pieces"] = info.get("pieces")
        entry["unwrap_retries"] = info.get("failures", [])
        if info.get("degenerate_faces"):
            notes.append(f"mesh '{mesh.name}': left {info['degenerate_faces']} zero-area faces out of "
                         "the unwrap (their corners reuse neighbouring UVs)")
        mesh = mesh.copy(
            positions=mesh.positions[vmap],
            faces=faces,
            normals=mesh.normals[vmap],
            uvs=uvs,
            tangents=None,
        )
        entry["uv_charts"] = int(charts)
    else:
        entry["uv_charts"] = count_uv_charts(mesh)

    kept = _usable_tangents(mesh, notes) if tangents == "keep" else None
    if kept is not None:
        out = mesh.copy(tangents=kept)
        stats = {
            "mirrored_triangles": int((kept[mesh.faces.astype(np.int64), 3] < 0).all(axis=1).sum()),
            "degenerate_uv_triangles": int((face_areas(mesh.uvs, mesh.faces) == 0).sum()),
            "degenerate_triangles": int((face_areas(mesh.positions, mesh.faces) == 0).sum()),
        }
        entry["tangents"] = "file"
    else:
        if progress is not None:
            progress(0, 1, f"{mesh.name}: MikkTSpace tangents")
        out, stats = tangent_module.generate_tangents(mesh)
        entry["tangents"] = "MikkTSpace"
    entry.update(
        vertices_out=out.vertex_count,
        mirrored_triangles=int(stats.get("mirrored_triangles", 0)),
        degenerate_uv_triangles=int(stats.get("degenerate_uv_triangles", 0)),
        degenerate_triangles=int(stats.get("degenerate_triangles", 0)),
        notes=notes,
    )
    return out, entry


def _usable_tangents(mesh: MeshData, notes: list[str]) -> np.ndarray | None:
    """The mesh's own tangents when it has usable ones (finite, non-zero xyz), else None."""
    t = mesh.tangents
    if t is None:
        return None
    length = np.linalg.norm(t[:, :3].astype(np.float64), axis=1)
    bad = ~np.isfinite(t).all(axis=1) | ~(length > 1e-6)
    if bad.any():
        notes.append(f"mesh '{mesh.name}': the file's TANGENT is unusable at {int(bad.sum())} "
                     "vertices (non-finite or zero); MikkTSpace tangents generated instead")
        return None
    w = np.where(t[:, 3] < 0, -1.0, 1.0)
    return np.c_[t[:, :3] / length[:, None], w].astype(np.float32)


def bake_mesh_file(
    mesh: str | Path,
    out: str | Path,
    *,
    unwrap: str = "auto",
    tangents: str = "keep",
    force: bool = False,
    progress: ProgressCallback | bool | None = None,
) -> dict:
    """Bake every mesh of the file ``mesh`` into the GLB ``out``; return the report dict.

    ``tangents``: "keep" the file's TANGENT where usable, or "regenerate" (MikkTSpace).
    The output is checked first (a .glb path, not the input, not existing unless ``force``)
    and written atomically, so a failure leaves no file at ``out``. ``progress`` is a callback
    ``(done, total, message)``; ``True``/``False`` mean no callback (the library never prints).
    """
    from bumptool.preprocess import meshio

    start = time.perf_counter()
    callback = progress if callable(progress) else None
    src = check_input_file(mesh)
    dst = Path(out)
    if dst.suffix.lower() != ".glb":
        raise OutputError("the output must be a .glb file", dst)
    check_output_path(dst, [src], force)
    if not (dst.parent if str(dst.parent) else Path(".")).is_dir():
        raise OutputError("the output folder does not exist", dst.parent)
    check_choice("unwrap", unwrap, UNWRAP_MODES)

    if callback is not None:
        callback(0, 1, f"reading {src.name}")
    file_notes: list[str] = []
    meshes = meshio.load_meshes(src, notice=file_notes.append)
    results, entries = [], []
    for item in meshes:
        baked, entry = bake_mesh(item, unwrap=unwrap, tangents=tangents, progress=callback,
                                 path=src)
        results.append(baked)
        entries.append(entry)
    if callback is not None:
        callback(1, 1, f"writing {dst.name}")
    meshio.write_glb(dst, results)

    notes = file_notes + [note for entry in entries for note in entry["notes"]]
    return {
        "input": str(src),
        "output": str(dst),
        "faces": sum(e["faces"] for e in entries),
        "vertices_in": sum(e["vertices_in"] for e in entries),
        "vertices_out": sum(e["vertices_out"] for e in entries),
        "uv_charts": sum(e["uv_charts"] for e in entries),
        "unwrapped": any(e["unwrapped"] for e in entries),
        "mirrored_triangles": sum(e["mirrored_triangles"] for e in entries),
        "degenerate_uv_triangles": sum(e["degenerate_uv_triangles"] for e in entries),
        "seconds": round(time.perf_counter() - start, 3),
        "meshes": entries,
        "notes": notes,
    }


def format_report(report: dict) -> str:
    """A short human summary of a ``bake_mesh_file`` report."""
    meshes = report["meshes"]
    lines = [
        f"wrote {report['output']}: {len(meshes)} mesh{'es' if len(meshes) != 1 else ''}, "
        f"{report['faces']:,} faces, {report['vertices_in']:,} -> {report['vertices_out']:,} "
        f"vertices, {report['seconds']:.2f} s"
    ]
    for entry in meshes:
        if entry["unwrapped"]:
            uv = f"UVs unwrapped by xatlas ({entry['unwrap_reason']}): {entry['uv_charts']} charts"
            if entry.get("unwrap_retries"):
                uv += f" after {len(entry['unwrap_retries'])} retr" + (
                    "y" if len(entry["unwrap_retries"]) == 1 else "ies"
                ) + f" ({'; '.join(entry['unwrap_retries'])})"
        else:
            uv = f"UVs from the file: {entry['uv_charts']} charts"
        lines.append(
            f"  {entry['name']}: {entry['faces']:,} faces; {uv}; normals {entry['normals']}; "
            f"tangents: {entry['mirrored_triangles']:,} mirrored, "
            f"{entry['degenerate_uv_triangles']:,} degenerate-UV triangles"
        )
    lines.extend(f"note: {note}" for note in report.get("notes", []))
    return "\n".join(lines)
