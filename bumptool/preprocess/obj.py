"""Wavefront OBJ and MTL reading: every face corner keeps the position, UV and normal the file gives it.

``read_obj(path, text, notice)`` returns ``(MeshData, normals_from_file)`` pairs, one per
(object, group, material) of the file, in the order of their first face:

- vertices are split on distinct ``(v, vt, vn)`` index triples of the corners that use them, so
  UV seams and normal (hard-edge) seams come through exactly; polygons are fan-triangulated
  (corner 0, i, i + 1); negative indices count back from the last element defined before the
  face; index 0 is refused (OBJ indices start at 1);
- the mesh is named after its ``o`` object (``g`` group appended when it differs), or the file's
  stem; a name holding several materials gets ``.<material>`` appended;
- ``mtllib`` files and their maps are read from inside the OBJ's folder tree only
  (:func:`bumptool.fileio.confined_path`); a missing MTL or texture file is a notice, never a
  placeholder image.

MTL to ``Material`` (metallic 0, as an MTL material is a dielectric):

- ``Kd`` is the base-colour factor, ``d`` (or ``1 - Tr``) its alpha, ``map_Kd`` the base-colour
  texture; as the MTL spec says, the texture is multiplied by ``Kd``;
- ``norm`` is a tangent-space normal map; ``map_Bump`` / ``bump`` (and ``disp`` when there is
  no bump map) are told apart by their pixels (:func:`classify_bump_map`): a one-channel or grey
  image is a height map, a colour image whose texels decode to unit vectors pointing out of the
  surface (mean z > 0.4, mean length 0.75 - 1.25) is a normal map (Blender writes its normal maps
  as ``map_Bump -bm 1.0 file``). ``-bm`` becomes the normal scale or the height scale;
- ``-o`` / ``-s`` become a ``KHR_texture_transform`` (converted to glTF's v-down space) and
  ``-clamp on`` a clamp-to-edge sampler;
- everything the renderer does not use (specular, emissive, PBR extension maps, ...) is listed in
  one notice per file.

Parsing is vectorised: one regular expression pass finds every record, numpy converts the
numbers and resolves the indices; Python loops run over meshes, materials and MTL lines only.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bumptool.errors import InputError
from bumptool.fileio import confined_path
from bumptool.preprocess.mesh import MeshData

Notice = Callable[[str], None]

_RECORD = re.compile(r"^[ \t]*(v|vt|vn|f|l|p|o|g|usemtl|mtllib)(?:[ \t]+([^\n]*?))?[ \t]*$", re.M)
_COMMENT = re.compile(r"(^|[ \t])#[^\n]*", re.M)
_CORNER = r"-?\d+(?:/-?\d*){0,2}"
_FACES = re.compile(rf"(?:(?:{_CORNER}(?:[ \t]+{_CORNER})*)?\n)*")
_CORNER_PARTS = re.compile(r"(\n)|(-?\d+)(?:/(-?\d*))?(?:/(-?\d*))?")
_XYZ = re.compile(r"^(\S+)[ \t]+(\S+)[ \t]+(\S+)", re.M)
_UV = re.compile(r"^(\S+)(?:[ \t]+(\S+))?", re.M)


def _clean(text: str) -> str:
    text = text.replace("\r\n", "\n").replace("\r", "\n").replace("\\\n", " ")
    return _COMMENT.sub(r"\1", text)


def _line_of(text: str, keyword: str, k: int) -> int:
    """The line number of the k-th (0-based) ``keyword`` record (error messages only)."""
    seen = 0
    for match in _RECORD.finditer(text):
        if match.group(1) == keyword:
            if seen == k:
                return text.count("\n", 0, match.start()) + 1
            seen += 1
    return 0


def _numbers(rests: np.ndarray, pattern: re.Pattern, text: str, keyword: str, path: Path) -> np.ndarray:
    """(len(rests), groups) float64 from the records of one keyword, each matched at its start."""
    if len(rests) == 0:
        return np.zeros((0, pattern.groups))
    found = pattern.findall("\n".join(rests))
    if len(found) == len(rests):
        table = np.array(found, dtype=object).reshape(len(rests), -1)
        table[table == ""] = "0"  # 'vt u' alone: v defaults to 0
        try:
            return table.astype(np.float64)
        except ValueError:
            pass
    for k, rest in enumerate(rests):  # error path: find the first bad record
        match = pattern.match(rest)
        try:
            if match is None:
                raise ValueError
            [float(x) for x in match.groups() if x]
        except ValueError:
            need = {"v": "x y z", "vn": "x y z", "vt": "u [v]"}[keyword]
            raise InputError(
                f"line {_line_of(text, keyword, k)}: '{keyword} {rest}' is not '{keyword} {need}' "
                "with numbers", path,
            ) from None
    raise InputError(f"has malformed '{keyword}' lines", path)


def _last(kinds: np.ndarray, keyword: str) -> np.ndarray:
    """For each record, the index of the latest ``keyword`` record at or before it (-1: none)."""
    marks = np.where(kinds == keyword, np.arange(len(kinds)), -1)
    return np.maximum.accumulate(marks) if len(marks) else marks


def read_obj(path: Path, text: str, notice: Notice | None = None) -> list[tuple[MeshData, bool]]:
    """Parse the OBJ ``text`` of ``path`` into meshes (see the module docstring)."""
    say = notice or (lambda message: None)
    text = _clean(text)
    records = _RECORD.findall(text)
    if not records:
        raise InputError("contains no mesh (no triangles found in the OBJ data)", path)
    kinds_list, rests_list = zip(*records)
    kinds = np.array(kinds_list)
    rests = np.array(rests_list, dtype=object)

    positions = _numbers(rests[kinds == "v"], _XYZ, text, "v", path)
    uvs = _numbers(rests[kinds == "vt"], _UV, text, "vt", path)
    normals = _numbers(rests[kinds == "vn"], _XYZ, text, "vn", path)
    face_records = np.flatnonzero(kinds == "f")
    if len(face_records) == 0:
        lines = int((kinds == "l").sum())
        if lines:
            raise InputError(
                f"has no faces (polylines only: {lines} 'l' line{'s' if lines != 1 else ''}); "
                "bake mesh needs triangles", path,
            )
        if len(positions):
            n = len(positions)
            raise InputError(
                f"is a point cloud ({n} {'vertex' if n == 1 else 'vertices'}, no faces); "
                "bake mesh needs triangles", path,
            )
        raise InputError("contains no mesh (no triangles found in the OBJ data)", path)

    # Corners: one regular-expression pass over all face records.
    face_text = "\n".join(rests[face_records]) + "\n"
    if _FACES.fullmatch(face_text) is None:
        for k, rest in enumerate(rests[face_records]):
            if _FACES.fullmatch(rest + "\n") is None:
                raise InputError(
                    f"line {_line_of(text, 'f', k)}: 'f {rest}' is not a face (corners are "
                    "v, v/vt, v//vn or v/vt/vn with integer indices)", path,
                )
    parts = np.array(_CORNER_PARTS.findall(face_text), dtype=object).reshape(-1, 4)
    newline = parts[:, 0] == "\n"
    corner_face = np.cumsum(newline)[~newline]  # face number of each corner
    fields = parts[~newline, 1:]
    missing = fields == ""
    fields[missing] = "0"
    index = fields.astype(np.int64)
    counts = np.bincount(corner_face, minlength=len(face_records))

    # Resolve indices: 1-based, negative counts back from the last element defined before the face.
    resolved = np.full(index.shape, -1, dtype=np.int64)
    for column, (keyword, total) in enumerate((("v", len(positions)), ("vt", len(uvs)),
                                               ("vn", len(normals)))):
        given = ~missing[:, column]
        idx = index[:, column]
        zero = given & (idx == 0)
        if zero.any():
            k = int(corner_face[np.argmax(zero)])
            raise InputError(
                f"line {_line_of(text, 'f', k)}: face index 0 ({keyword}); OBJ indices start at 1",
                path,
            )
        before = np.cumsum(kinds == keyword)[face_records][corner_face]
        value = np.where(idx > 0, idx - 1, before + idx)
        bad = given & ((value < 0) | (value >= total))
        if bad.any():
            first = int(np.argmax(bad))
            k = int(corner_face[first])
            raise InputError(
                f"line {_line_of(text, 'f', k)}: face index {int(idx[first])} refers to a "
                f"'{keyword}' that does not exist ({total} defined)", path,
            )
        resolved[:, column] = np.where(given, value, -1)

    # Fan triangulation: (0, i, i + 1) per polygon.
    starts = np.cumsum(counts) - counts
    short = counts < 3
    if short.any():
        say(f"{path.name}: dropped {int(short.sum())} face(s) with fewer than 3 corners")
    n_tri = np.where(short, 0, counts - 2)
    tri_face = np.repeat(np.arange(len(counts)), n_tri)
    local = np.arange(len(tri_face)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    tri_corners = starts[tri_face][:, None] + np.stack([np.zeros_like(local), local + 1, local + 2], 1)

    # Meshes: one per (object, group, material) name triple.
    codes, names = [], []
    for keyword in ("o", "g", "usemtl"):
        last = _last(kinds, keyword)[face_records]
        labels = np.where(last >= 0, rests[np.maximum(last, 0)], "")
        uniq, code = np.unique(labels.astype(str), return_inverse=True)
        codes.append(code)
        names.append(uniq)
    key = np.stack(codes, axis=1)
    from bumptool.preprocess.meshio import weld_rows

    group_of_face = weld_rows(key)
    materials_per_base: dict[str, set[str]] = {}
    order = np.unique(group_of_face, return_index=True)[1]
    groups = []
    for g in np.argsort(order):  # groups in order of their first face
        face = int(order[g])
        o_name, g_name, material = (str(names[i][key[face, i]]) for i in range(3))
        base = "/".join(dict.fromkeys(x for x in (o_name, g_name) if x)) or path.stem
        materials_per_base.setdefault(base, set()).add(material)
        groups.append((g, base, material))

    mtl = _materials(path, rests[kinds == "mtllib"], set(names[2]) - {""}, say)
    tri_group = group_of_face[tri_face]
    meshes: list[tuple[MeshData, bool]] = []
    for g, base, material in groups:
        corners = tri_corners[tri_group == g].reshape(-1)
        if len(corners) == 0:
            continue
        triples = resolved[corners]
        vertex = weld_rows(triples)
        first = np.full(int(vertex.max()) + 1, len(vertex), dtype=np.int64)
        np.minimum.at(first, vertex, np.arange(len(vertex)))
        rank = np.empty_like(first)
        rank[np.argsort(first)] = np.arange(len(first))
        faces = rank[vertex].reshape(-1, 3)
        rep = np.sort(first)  # the first corner of each vertex, in vertex order
        v_idx, vt_idx, vn_idx = triples[rep].T
        name = base if len(materials_per_base[base]) == 1 else f"{base}.{material or 'default'}"
        mesh_uvs = mesh_normals = None
        has_uv = vt_idx >= 0
        if has_uv.any():
            mesh_uvs = np.where(has_uv[:, None], uvs[np.maximum(vt_idx, 0)], 0.0)
            if not has_uv.all():
                say(f"mesh '{name}': {int((~has_uv).sum())} of {len(has_uv)} vertices have no "
                    "UV in the file; they get (0, 0)")
        has_n = vn_idx >= 0
        if has_n.any():
            mesh_normals = normals[np.maximum(vn_idx, 0)]
            if not has_n.all():
                from bumptool.preprocess.meshio import angle_weighted_normals

                computed = angle_weighted_normals(positions[v_idx], faces)
                mesh_normals = np.where(has_n[:, None], mesh_normals, computed)
                say(f"mesh '{name}': {int((~has_n).sum())} of {len(has_n)} vertices have no "
                    "normal in the file; computed (angle-weighted)")
        mesh = MeshData(
            positions=positions[v_idx], faces=faces, normals=mesh_normals, uvs=mesh_uvs,
            name=name, material=mtl.get(material) if material else None,
        )
        mesh.extras["obj_vertex_indices"] = v_idx  # which 'v' each vertex came from
        meshes.append((mesh, bool(has_n.any() and has_n.all())))
    if not meshes:
        raise InputError("has no faces with 3 or more corners; bake mesh needs triangles", path)
    return meshes


# --------------------------------------------------------------------------------------------
# MTL

#: map statement options and how many values each takes ((low, high): a variable count).
_MAP_OPTIONS = {
    "-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
    "-texres": 1, "-type": 1, "-mm": 2, "-o": (1, 3), "-s": (1, 3), "-t": (1, 3),
}
#: MTL statements the renderer does not use, named in the per-file notice.
_UNUSED = {
    "Ks": "specular colour (Ks)", "Ns": "specular exponent (Ns)", "map_Ks": "specular map (map_Ks)",
    "map_Ns": "specular exponent map (map_Ns)", "Ka": "ambient colour (Ka)",
    "map_Ka": "ambient map (map_Ka)", "map_d": "alpha map (map_d)", "Ke": "emissive colour (Ke)",
    "map_Ke": "emissive map (map_Ke)", "Pr": "roughness (Pr)", "map_Pr": "roughness map (map_Pr)",
    "Pm": "metallic (Pm)", "map_Pm": "metallic map (map_Pm)", "Ps": "sheen (Ps)",
    "map_Ps": "sheen map (map_Ps)", "Pc": "clearcoat (Pc)", "aniso": "anisotropy (aniso)",
    "refl": "reflection map (refl)", "decal": "decal map (decal)", "Ni": "index of refraction (Ni)",
    "Tf": "transmission filter (Tf)",
}
_MAP_KEYS = {"map_kd": "map_Kd", "map_bump": "map_Bump", "bump": "bump", "norm": "norm",
             "disp": "disp"}


def parse_map(rest: str) -> tuple[str, dict[str, list[str]]]:
    """A map statement's file name (spaces kept) and its options, e.g. ``-bm 1.0 my file.png``."""
    tokens = rest.split()
    options: dict[str, list[str]] = {}
    i = 0
    while i < len(tokens) and tokens[i].lower() in _MAP_OPTIONS and i < len(tokens) - 1:
        name = tokens[i].lower()
        arity = _MAP_OPTIONS[name]
        low, high = arity if isinstance(arity, tuple) else (arity, arity)
        values = []
        j = i + 1
        while j < len(tokens) - 1 and len(values) < high:
            if len(values) >= low:
                try:
                    float(tokens[j])
                except ValueError:
                    break
            values.append(tokens[j])
            j += 1
        options[name] = values
        i = j
    return " ".join(tokens[i:]), options


def _mtl_statements(text: str) -> dict[str, dict[str, str]]:
    """material name -> {statement: rest of line} (the last statement of each kind wins)."""
    materials: dict[str, dict[str, str]] = {}
    current: dict[str, str] | None = None
    for line in _clean(text).split("\n"):  # MTL files are small: one loop over their lines
        parts = line.strip().split(None, 1)
        if not parts:
            continue
        keyword, rest = parts[0], parts[1].strip() if len(parts) > 1 else ""
        if keyword == "newmtl":
            current = materials.setdefault(rest, {})
        elif current is not None:
            current[keyword] = rest
    return materials


def _materials(path: Path, libs: np.ndarray, used: set[str], say: Notice) -> dict:
    """Material name -> ``Material`` for the materials the OBJ uses, from its ``mtllib`` files."""
    from bumptool.preprocess import meshio

    statements: dict[str, tuple[Path, dict[str, str]]] = {}
    found = 0
    for rest in libs:
        rest = str(rest).replace("\\", "/")
        candidates = [rest] if (path.parent / rest).is_file() else rest.split()
        for name in candidates:
            file = confined_path(path.parent, name, path)
            if not file.is_file():
                say(f"{path.name}: material library '{name}' not found; its materials get the "
                    "default white")
                continue
            from bumptool.fileio import check_input_file

            found += 1
            data = check_input_file(file).read_bytes()
            text = meshio._decode_text(data, file, "MTL")
            for material, body in _mtl_statements(text).items():
                statements.setdefault(material, (file, body))
    undefined = sorted(used - set(statements))
    if undefined and found:
        say(f"{path.name}: material(s) {', '.join(undefined)} not defined in its MTL files; "
            "default white")
    unused: dict[str, list[str]] = {}
    out = {}
    for name in sorted(used & set(statements)):
        mtl_path, body = statements[name]
        out[name] = _material(name, mtl_path, body, say)
        for keyword, label in _UNUSED.items():
            if keyword in body and not _is_default(keyword, body[keyword]):
                unused.setdefault(label, []).append(name)
    if unused:
        items = "; ".join(f"{label} in {', '.join(names)}" for label, names in unused.items())
        say(f"{path.name}: material inputs the renderer does not use: {items}")
    return out


def _is_default(keyword: str, value: str) -> bool:
    """Values that say nothing (black emission, zero PBR extras): not worth a notice."""
    try:
        numbers = [float(x) for x in value.split()]
    except ValueError:
        return False
    return keyword in ("Ke", "Pm", "Ps", "Pc", "Tf", "Ka") and all(
        x == (1.0 if keyword == "Tf" else 0.0) for x in numbers
    )


def _floats(value: str | None, count: int, default: tuple[float, ...]) -> tuple[float, ...]:
    if value is None:
        return default
    try:
        numbers = [float(x) for x in value.split()[:count]]
    except ValueError:
        return default
    if len(numbers) == 1 and count == 3:
        numbers *= 3
    return tuple(numbers) if len(numbers) == count else default


def _material(name: str, mtl_path: Path, body: dict[str, str], say: Notice):
    from bumptool.preprocess import meshio

    kd = _floats(body.get("Kd"), 3, (1.0, 1.0, 1.0))
    if "d" in body:
        alpha = _floats(body["d"], 1, (1.0,))[0]
    elif "Tr" in body:
        alpha = 1.0 - _floats(body["Tr"], 1, (0.0,))[0]
    else:
        alpha = 1.0
    material = meshio.Material(
        name=name, base_color_factor=(*kd, float(np.clip(alpha, 0, 1))), metallic_factor=0.0,
    )
    lowered = {key.lower(): key for key in body}
    maps = {}
    for low, label in _MAP_KEYS.items():
        if low in lowered:
            file, options = parse_map(body[lowered[low]])
            texture = _texture(mtl_path, file, options, label, name, say)
            if texture is not None:
                maps[label] = (texture, options)
    if "map_Kd" in maps:
        material.base_color_texture = maps["map_Kd"][0]
    bump = next((maps[k] for k in ("norm", "map_Bump", "bump") if k in maps), None)
    kind = None
    if bump is not None:
        texture, options = bump
        kind = "normal" if "norm" in maps else classify_bump_map(texture.image)
        scale = _floats(" ".join(options.get("-bm", [])) or None, 1, (1.0,))[0]
        if kind == "normal":
            material.normal_texture, material.normal_scale = texture, scale
        else:
            material.height_texture, material.height_scale = texture, scale
    if "disp" in maps and material.height_texture is None:
        material.height_texture = maps["disp"][0]
        material.height_scale = _floats(" ".join(maps["disp"][1].get("-bm", [])) or None, 1, (1.0,))[0]
    material.extras["mtl_bump"] = kind
    return material


def classify_bump_map(image) -> str:
    """'normal' or 'height' for the image a ``map_Bump`` / ``bump`` statement names.

    One channel or R = G = B (within 3/255 on 99 % of the texels): a height map. Otherwise the
    texels decoded as ``2 c - 1`` must look like tangent-space normals (mean z > 0.4, mean length
    in [0.75, 1.25]) to be a normal map; any other colour image is read as a height map.
    """
    bands = image.getbands()
    if len(bands) < 3 and "P" not in bands:
        return "height"
    rgb = np.asarray(image.convert("RGB"), dtype=np.float32) / 255.0
    flat = rgb.reshape(-1, 3)
    grey = (np.abs(flat[:, 0] - flat[:, 1]) <= 3 / 255) & (np.abs(flat[:, 1] - flat[:, 2]) <= 3 / 255)
    if grey.mean() >= 0.99:
        return "height"
    n = flat * 2.0 - 1.0
    length = np.linalg.norm(n, axis=1)
    if n[:, 2].mean() > 0.4 and 0.75 <= length.mean() <= 1.25:
        return "normal"
    return "height"


def _texture(mtl_path: Path, file: str, options: dict, label: str, material: str, say: Notice):
    from bumptool.preprocess import meshio

    if not file:
        say(f"{mtl_path.name}: material '{material}': {label} names no file; ignored")
        return None
    target = confined_path(mtl_path.parent, file.replace("\\", "/"), mtl_path)
    if not target.is_file():
        say(f"{mtl_path.name}: material '{material}': {label} file '{file}' not found; "
            "the material has no such texture")
        return None
    texture = meshio.read_texture_file(target)
    if options.get("-clamp", ["off"])[0].lower() == "on":
        texture.sampler = {"wrapS": 33071, "wrapT": 33071}
    scale = _uv_pair(options.get("-s"), 1.0)
    offset = _uv_pair(options.get("-o"), 0.0)
    if scale != (1.0, 1.0) or offset != (0.0, 0.0):
        # MTL u' = s u + o with v up; glTF v_down = 1 - v: offset_v = 1 - s_v - o_v.
        texture.transform = {"offset": [offset[0], 1.0 - scale[1] - offset[1]],
                             "scale": [scale[0], scale[1]]}
    return texture


def _uv_pair(values: list[str] | None, default: float) -> tuple[float, float]:
    """The (u, v) of an ``-o`` / ``-s`` option: 'u [v [w]]', v defaulting as the MTL spec says."""
    try:
        numbers = [float(x) for x in (values or [])]
    except ValueError:
        return (default, default)
    if not numbers:
        return (default, default)
    return (numbers[0], numbers[1] if len(numbers) > 1 else default)
