"""Wavefront OBJ and MTL reading: every face corner keeps the position, UV and normal of the file.

``read_obj(path, data, notice)`` returns ``(MeshData, normals_from_file)`` pairs, one per
(object, group, material) of the file, in the order of their first face:

- vertices are split on distinct ``(v, vt, vn)`` index triples of the corners that use them, so
  UV seams and normal (hard-edge) seams come through exactly; polygons are fan-triangulated
  (corner 0, i, i + 1); negative indices count back from the last element defined before the
  face; index 0 is refused (OBJ indices start at 1);
- the mesh is named after its ``o`` object (``g`` group appended when it differs), or the file's
  stem; a name holding several materials gets ``.<material>`` appended;
- ``mtllib`` files and their maps are read from inside the OBJ's folder tree only
  (:func:`bumptool.fileio.confined_path`); an absolute one is never read, but a file of its
  base name beside the model is used, with a notice; a missing MTL or texture file is a notice,
  never a placeholder image.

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

Parsing is vectorised over the file's bytes: numpy classifies every line by its keyword and
counts each line's tokens, and ``numpy.fromstring`` converts each kind's block of numbers and
(when every corner has one form, as exporters write) every face index in C. Python loops run over
object/material statements, meshes and MTL lines, over corners only in files that mix corner
forms, and over lines only to name the bad one in an error. ``benchmarks/bench_obj.py`` times it
against trimesh.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path, PurePosixPath

import numpy as np

from bumptool.errors import InputError
from bumptool.fileio import check_input_file, confined_path
from bumptool.preprocess.geometry import first_of_each, vertex_normals, weld
from bumptool.preprocess.mesh import Material, MeshData, Texture, read_texture_file
from bumptool.preprocess.meshio import _decode_text

Notice = Callable[[str], None]

_COMMENT = re.compile(r"(^|[ \t])#[^\n]*", re.M)
_CORNER = re.compile(rb"-?\d+(?:/-?\d*){0,2}")
_CORNER_PARTS = re.compile(rb"(-?\d+)(?:/(-?\d*))?(?:/(-?\d*))?")
_SPACE = np.zeros(256, dtype=bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True
#: line kinds
_OTHER, _V, _VT, _VN, _F, _L, _O, _G, _USEMTL, _MTLLIB = range(10)
_KEYWORD = {_V: "v", _VT: "vt", _VN: "vn", _F: "f", _L: "l", _O: "o", _G: "g",
            _USEMTL: "usemtl", _MTLLIB: "mtllib"}


def _clean(text: str) -> str:
    """MTL text with unified line ends, continuations joined and comments removed."""
    text = text.removeprefix("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    return _COMMENT.sub(r"\1", text.replace("\\\n", " "))


class _Lines:
    """An OBJ file's lines, each classified by its keyword, with numpy over the bytes."""

    def __init__(self, data: bytes):
        data = data.removeprefix(b"\xef\xbb\xbf")  # a UTF-8 byte-order mark
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n").replace(b"\t", b" ")
        data = data.replace(b"\\\n", b" ")  # line continuations
        if not data.endswith(b"\n"):
            data += b"\n"
        if b"#" in data:
            data = _strip_comments(data)
        if data.startswith(b" ") or b"\n " in data:
            data = re.sub(rb"(?m)^ +", b"", data)
        arr = np.frombuffer(data, dtype=np.uint8)
        self.data = data
        self.ends = np.flatnonzero(arr == 10)
        self.starts = np.r_[0, self.ends[:-1] + 1]
        last = len(arr) - 1
        c0, c1, c2 = (arr[np.minimum(self.starts + k, last)] for k in range(3))
        sp1, sp2 = _SPACE[c1], _SPACE[c2]
        kind = np.zeros(len(self.starts), dtype=np.int8)
        kind[(c0 == ord("v")) & sp1] = _V
        kind[(c0 == ord("v")) & (c1 == ord("t")) & sp2] = _VT
        kind[(c0 == ord("v")) & (c1 == ord("n")) & sp2] = _VN
        kind[(c0 == ord("f")) & sp1] = _F
        kind[(c0 == ord("l")) & sp1] = _L
        kind[(c0 == ord("o")) & sp1] = _O
        kind[(c0 == ord("g")) & sp1] = _G
        for i in np.flatnonzero((c0 == ord("u")) | (c0 == ord("m"))):  # usemtl / mtllib: few
            word = self.data[self.starts[i] : self.ends[i]].split(None, 1)[:1]
            if word == [b"usemtl"]:
                kind[i] = _USEMTL
            elif word == [b"mtllib"]:
                kind[i] = _MTLLIB
        self.kind = kind
        self.counts: dict[int, np.ndarray] = {}

    def rest(self, line: int) -> str:
        """The text after the keyword of one line, stripped."""
        raw = self.data[self.starts[line] : self.ends[line]]
        parts = raw.split(None, 1)
        text = parts[1] if len(parts) > 1 else b""
        try:
            return text.strip().decode("utf-8")
        except UnicodeDecodeError:
            return text.strip().decode("latin-1")

    def chunk(self, kind: int) -> tuple[np.ndarray, bytes]:
        """The line numbers (0-based) of the ``kind`` lines and those lines' bytes, each ending
        in a newline, cut out in runs of consecutive lines (exporters write each kind in a
        block)."""
        lines = np.flatnonzero(self.kind == kind)
        if lines.size == 0:
            return lines, b""
        breaks = np.flatnonzero(np.diff(lines) != 1)
        first = lines[np.r_[0, breaks + 1]]
        final = lines[np.r_[breaks, len(lines) - 1]]
        return lines, b"".join([self.data[self.starts[a] : self.ends[b] + 1]
                                for a, b in zip(first.tolist(), final.tolist())])

    def tokens(self, kind: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The lines of ``kind``: their line numbers (0-based), their tokens after the keyword
        (an ``S`` array) and each line's token count.

        The lines are split once; each line's first token is its keyword, which no number or
        corner equals, so the keyword tokens mark where the lines start."""
        lines, chunk = self.chunk(kind)
        if lines.size == 0:
            return lines, np.zeros(0, dtype="S1"), np.zeros(0, dtype=np.int64)
        tokens = np.array(chunk.split())
        heads = np.flatnonzero(tokens == _KEYWORD[kind].encode())
        if len(heads) != len(lines):  # a keyword token inside a line: count line by line
            counts = np.array([len(self.data[self.starts[i] : self.ends[i]].split()) - 1
                               for i in lines.tolist()])
            heads = np.cumsum(counts + 1) - counts - 1
        counts = np.diff(np.r_[heads, len(tokens)]) - 1
        keep = np.ones(len(tokens), dtype=bool)
        keep[heads] = False
        return lines, tokens[keep], counts

    def numbers(self, kind: int, columns: int, required: int, path: Path) -> np.ndarray:
        """(lines, columns) float64: the first ``columns`` numbers of each ``kind`` line (at
        least ``required`` of them; missing optional ones are 0). Each line's number count is
        kept in ``self.counts[kind]``."""
        lines, chunk = self.chunk(kind)
        fast = _uniform_numbers(chunk, len(lines), _KEYWORD[kind].encode())
        if fast is not None and fast.shape[1] >= required:
            self.counts[kind] = np.full(len(lines), fast.shape[1])
            out = np.zeros((len(lines), columns))
            out[:, : min(columns, fast.shape[1])] = fast[:, :columns]
            return out
        lines, tokens, counts = self.tokens(kind)
        self.counts[kind] = counts
        if lines.size == 0:
            return np.zeros((0, columns))
        offsets = np.cumsum(counts) - counts
        short = counts < required
        if not short.any():
            take = np.minimum(np.arange(columns)[None, :], np.maximum(counts[:, None] - 1, 0))
            index = offsets[:, None] + take
            try:
                values = tokens[index].astype(np.float64)
                values[np.arange(columns)[None, :] >= counts[:, None]] = 0.0
                return values
            except ValueError:
                pass
        for line in lines:  # error path: name the first bad line
            words = self.rest(line).split()
            try:
                if len(words) < required:
                    raise ValueError
                [float(w) for w in words[:columns]]
            except ValueError:
                keyword = _KEYWORD[kind]
                need = "u [v]" if kind == _VT else "x y z"
                raise InputError(
                    f"line {line + 1}: '{keyword} {self.rest(line)}' is not '{keyword} {need}' "
                    "with numbers", path,
                ) from None
        raise InputError(f"has malformed '{_KEYWORD[kind]}' lines", path)


def _table(characters: bytes) -> np.ndarray:
    table = np.zeros(256, dtype=bool)
    table[list(characters)] = True
    return table


_NUMBER_BYTES = _table(b"0123456789.+-eEnaifNAIFvt \n")  # numbers, nan/inf, the keywords
_FACE_BYTES = _table(b"0123456789-/f \n")


def _token_starts(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of a chunk of lines (uint8, each line ending in a newline): where each token starts, and
    each line's token count (numpy over the bytes: no split, no per-line loop)."""
    space = _SPACE[b]
    start = ~space
    start[1:] &= space[:-1]
    line_starts = np.r_[0, np.flatnonzero(b == 10)[:-1] + 1]
    counts = np.add.reduceat(start.view(np.uint8), line_starts, dtype=np.int64)
    return np.flatnonzero(start), counts


def _from_text(data: bytes, dtype) -> np.ndarray | None:
    """Whitespace-separated numbers, parsed in C; None when anything does not parse."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (instead of raising) on a partial read
        try:
            return np.fromstring(data, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def _uniform_numbers(chunk: bytes, n: int, keyword: bytes) -> np.ndarray | None:
    """(n, k) float64 when every line of ``chunk`` is ``keyword`` and the same number k of
    numbers; None otherwise (the token path then parses it, or names the bad line)."""
    if n == 0:
        return None
    b = np.frombuffer(chunk, dtype=np.uint8)
    _, counts = _token_starts(b)
    if counts[0] < 2 or not (counts == counts[0]).all() or not _NUMBER_BYTES[b].all():
        return None
    values = _from_text(chunk.replace(keyword, b" "), np.float64)
    if values is None or values.size != n * (int(counts[0]) - 1):
        return None
    return values.reshape(n, -1)


def _uniform_corners(chunk: bytes, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Of ``n`` face lines whose corners all have one form (v, v/vt, v//vn or v/vt/vn): the
    (corners, 3) indices as written, the mask of the ones given and each face's corner count.
    None for anything else (mixed forms, stray characters): the token path handles those."""
    b = np.frombuffer(chunk, dtype=np.uint8)
    if n == 0 or not _FACE_BYTES[b].all() or int((b == ord("f")).sum()) != n:
        return None
    minus = np.flatnonzero(b == ord("-"))
    if minus.size and not (_SPACE[b[minus - 1]] | (b[minus - 1] == ord("/"))).all():
        return None  # '-' only starts an index
    starts, counts = _token_starts(b)
    corners = counts - 1  # the first token of each line is the keyword
    slash = (b == ord("/")).view(np.uint8)
    double = np.r_[slash[:-1] & slash[1:], np.uint8(0)]
    is_corner = np.ones(len(starts), dtype=bool)
    is_corner[np.cumsum(counts) - counts] = False
    slashes = np.add.reduceat(slash, starts, dtype=np.int64)[is_corner]
    doubles = np.add.reduceat(double, starts, dtype=np.int64)[is_corner]
    if slashes.size == 0 or not ((slashes == slashes[0]).all() and (doubles == doubles[0]).all()):
        return None
    form = {(0, 0): (b"", (0,)), (1, 0): (b"/", (0, 1)), (2, 1): (b"//", (0, 2)),
            (2, 0): (b"/", (0, 1, 2))}.get((int(slashes[0]), int(doubles[0])))
    if form is None:
        return None
    separator, columns = form
    text = chunk.replace(b"f", b" ")
    values = _from_text(text.replace(separator, b" ") if separator else text, np.int64)
    if values is None or values.size != slashes.size * len(columns):
        return None
    if values.size and (values.max() == np.iinfo(np.int64).max
                        or values.min() == np.iinfo(np.int64).min):
        return None  # saturated: an index past int64, which the token path names
    index = np.zeros((slashes.size, 3), dtype=np.int64)
    given = np.zeros((slashes.size, 3), dtype=bool)
    index[:, columns] = values.reshape(-1, len(columns))
    given[:, columns] = True
    return index, given, corners


def _strip_comments(data: bytes) -> bytes:
    """``data`` without comments: from a '#' at a line start or after a space to the line end."""
    pieces, position, hash_at = [], 0, data.find(b"#")
    while hash_at >= 0:  # one step per '#' (memchr-fast in between)
        if hash_at == 0 or data[hash_at - 1] in (10, 32):
            end = data.find(b"\n", hash_at)
            pieces.append(data[position:hash_at])
            position = hash_at = end
        hash_at = data.find(b"#", hash_at + 1)
    pieces.append(data[position:])
    return b"".join(pieces)


def _corner_indices(lines: _Lines, face_lines: np.ndarray, tokens: np.ndarray,
                    path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(corners, 3) int64 v/vt/vn indices as written and a mask of the ones given, corner by
    corner with a regular expression: the path for files that mix corner forms (one form goes
    through :func:`_uniform_corners`)."""
    bad = np.array([_CORNER.fullmatch(t) is None for t in tokens], dtype=bool)
    if bad.any():  # name the line of the first bad corner
        face = int(np.searchsorted(np.cumsum(lines.tokens(_F)[2]), np.argmax(bad), side="right"))
        line = int(face_lines[face])
        raise InputError(
            f"line {line + 1}: 'f {lines.rest(line)}' is not a face (corners are v, v/vt, v//vn "
            "or v/vt/vn with integer indices)", path,
        )
    parts = np.array([_CORNER_PARTS.fullmatch(t).groups(b"") for t in tokens], dtype=object)
    given = parts != b""
    parts[~given] = b"0"
    try:
        return parts.astype(np.int64), given
    except (ValueError, OverflowError):
        raise InputError("has a face index too large to be one", path) from None


def read_obj(path: Path, data: bytes, notice: Notice | None = None) -> list[tuple[MeshData, bool]]:
    """Parse the OBJ bytes ``data`` of ``path`` into meshes (see the module docstring)."""
    say = notice or (lambda message: None)
    lines = _Lines(data)
    kinds = lines.kind
    positions = lines.numbers(_V, 3, 3, path)
    uvs = lines.numbers(_VT, 2, 1, path)
    normals = lines.numbers(_VN, 3, 3, path)
    if (lines.counts[_V] >= 6).any():
        say(f"{path.name}: vertex colours (v x y z r g b) are not used; ignored")
    face_lines, chunk = lines.chunk(_F)
    if len(face_lines) == 0:
        polylines = int((kinds == _L).sum())
        if polylines:
            raise InputError(
                f"has no faces (polylines only: {polylines} 'l' "
                f"line{'s' if polylines != 1 else ''}); bake mesh needs triangles", path,
            )
        if len(positions):
            n = len(positions)
            raise InputError(
                f"is a point cloud ({n} {'vertex' if n == 1 else 'vertices'}, no faces); "
                "bake mesh needs triangles", path,
            )
        raise InputError("contains no mesh (no triangles found in the OBJ data)", path)
    fast = _uniform_corners(chunk, len(face_lines))
    if fast is not None:
        index, given, counts = fast
    else:
        face_lines, tokens, counts = lines.tokens(_F)
        index, given = _corner_indices(lines, face_lines, tokens, path)
    corner_face = np.repeat(np.arange(len(face_lines)), counts)

    # Resolve indices: 1-based, negative counts back from the last element defined before the face.
    resolved = np.full(index.shape, -1, dtype=np.int64)
    for column, (kind, total) in enumerate(((_V, len(positions)), (_VT, len(uvs)),
                                            (_VN, len(normals)))):
        keyword = _KEYWORD[kind]
        idx = index[:, column]
        zero = given[:, column] & (idx == 0)
        if zero.any():
            line = int(face_lines[corner_face[np.argmax(zero)]])
            raise InputError(f"line {line + 1}: face index 0 ({keyword}); OBJ indices start at 1",
                             path)
        value = idx - 1
        negative = idx < 0
        if negative.any():
            before = np.cumsum(kinds == kind)[face_lines][corner_face]
            value = np.where(negative, before + idx, value)
        bad = given[:, column] & ((value < 0) | (value >= total))
        if bad.any():
            first = int(np.argmax(bad))
            line = int(face_lines[corner_face[first]])
            raise InputError(
                f"line {line + 1}: face index {int(idx[first])} refers to a '{keyword}' that does "
                f"not exist ({total} defined)", path,
            )
        resolved[:, column] = np.where(given[:, column], value, -1)

    # Fan triangulation: (0, i, i + 1) per polygon.
    starts = np.cumsum(counts) - counts
    short = counts < 3
    if short.any():
        say(f"{path.name}: dropped {int(short.sum())} face(s) with fewer than 3 corners")
    n_tri = np.where(short, 0, counts - 2)
    tri_face = np.repeat(np.arange(len(counts)), n_tri)
    local = np.arange(len(tri_face)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    fan = np.stack([np.zeros_like(local), local + 1, local + 2], axis=1)
    tri_corners = starts[tri_face][:, None] + fan

    # The object, group and material statement in force at each face.
    codes, names = [], []
    for kind in (_O, _G, _USEMTL):
        marks = np.where(kinds == kind, np.arange(len(kinds)), -1)
        last = np.maximum.accumulate(marks)[face_lines]
        statements = np.unique(last[last >= 0])
        text = {int(i): lines.rest(int(i)) for i in statements}
        uniq = sorted(set(text.values()) | {""})
        lookup = {i: uniq.index(t) for i, t in text.items()}
        code_of = np.zeros(len(kinds), dtype=np.int64)
        for i, c in lookup.items():
            code_of[i] = c
        codes.append(np.where(last >= 0, code_of[np.maximum(last, 0)], 0))
        names.append(np.array(uniq, dtype=object))
    mtllibs = [lines.rest(int(i)) for i in np.flatnonzero(kinds == _MTLLIB)]


    # Meshes: one per (object, group, material) name triple.
    key = np.stack(codes, axis=1)
    group_of_face = weld(key)
    materials_per_base: dict[str, set[str]] = {}
    order = np.unique(group_of_face, return_index=True)[1]
    groups = []
    for g in np.argsort(order):  # groups in order of their first face
        face = int(order[g])
        o_name, g_name, material = (str(names[i][key[face, i]]) for i in range(3))
        base = "/".join(dict.fromkeys(x for x in (o_name, g_name) if x)) or path.stem
        materials_per_base.setdefault(base, set()).add(material)
        groups.append((g, base, material))

    mtl = _materials(path, mtllibs, set(names[2]) - {""}, say)
    tri_group = group_of_face[tri_face]
    by_group = np.argsort(tri_group, kind="stable")
    bounds = np.searchsorted(tri_group[by_group], np.arange(int(group_of_face.max()) + 2))
    meshes: list[tuple[MeshData, bool]] = []
    for g, base, material in groups:
        corners = tri_corners[by_group[bounds[g] : bounds[g + 1]]].reshape(-1)
        if len(corners) == 0:
            continue
        triples = resolved[corners]
        vertex = weld(triples)
        first = first_of_each(vertex)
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
                computed = vertex_normals(positions[v_idx], faces)
                mesh_normals = np.where(has_n[:, None], mesh_normals, computed)
                say(f"mesh '{name}': {int((~has_n).sum())} of {len(has_n)} vertices have no "
                    "normal in the file; computed (angle-weighted)")
        mesh = MeshData(
            positions=positions[v_idx], faces=faces, normals=mesh_normals, uvs=mesh_uvs,
            name=name, material=mtl.get(material) if material else None,
        )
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
_HEIGHT_SCALE_UNUSED = "height map scale -bm {scale:g} (the renderer takes the relief depth from relief_depth)"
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


def _inside(base: Path, name: str, source: Path, say: Notice, what: str) -> Path:
    """A file an OBJ or MTL names, confined to ``base``'s folder tree (``\\`` read as ``/``).

    An absolute name (MTL files written on Windows often hold ``C:\\textures\\wood.png``) is
    never read; when its base name is in ``base``, that file is used, with a notice. Otherwise
    :func:`bumptool.fileio.confined_path` refuses it, as it refuses ``..`` escapes."""
    name = name.replace("\\", "/")
    if name.startswith("/") or (len(name) > 1 and name[1] == ":" and name[0].isalpha()):
        local = confined_path(base, PurePosixPath(name).name or ".", source)
        if local.is_file():
            say(f"{source.name}: {what} '{name}' is an absolute path, not read; using "
                f"'{local.name}' from the model's folder")
            return local
    return confined_path(base, name, source)


def _materials(path: Path, libs: list[str], used: set[str], say: Notice) -> dict:
    """Material name -> ``Material`` for the materials the OBJ uses, from its ``mtllib`` files."""
    statements: dict[str, tuple[Path, dict[str, str]]] = {}
    found = 0
    for rest in libs:
        try:  # one name with spaces, or several names
            candidates = [rest] if _inside(path.parent, rest, path, say, "mtllib").is_file() \
                else rest.split()
        except InputError:
            candidates = rest.split()
        for name in candidates:
            file = _inside(path.parent, name, path, say, "mtllib")
            if not file.is_file():
                say(f"{path.name}: material library '{name}' not found; its materials get the "
                    "default white")
                continue
            found += 1
            data = check_input_file(file).read_bytes()
            text = _decode_text(data, file, "MTL")
            for material, body in _mtl_statements(text).items():
                statements.setdefault(material, (file, body))
    undefined = sorted(used - set(statements))
    if undefined and found:
        say(f"{path.name}: material(s) {', '.join(undefined)} not defined in its MTL files; "
            "default white")
    elif undefined and not libs:
        say(f"{path.name}: uses material(s) {', '.join(undefined)} but names no material "
            "library (mtllib); default white")
    unused: dict[str, list[str]] = {}
    out = {}
    images: dict[Path, Texture] = {}  # each image file read once, shared by its textures
    for name in sorted(used & set(statements)):
        mtl_path, body = statements[name]
        out[name] = _material(name, mtl_path, body, say, images)
        material = out[name]
        if material.height_texture is not None and material.height_scale != 1.0:
            unused.setdefault(_HEIGHT_SCALE_UNUSED.format(scale=material.height_scale), []).append(name)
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


def _material(name: str, mtl_path: Path, body: dict[str, str], say: Notice,
              images: dict[Path, Texture]) -> Material:
    kd = _floats(body.get("Kd"), 3, (1.0, 1.0, 1.0))
    if "d" in body:
        alpha = _floats(body["d"], 1, (1.0,))[0]
    elif "Tr" in body:
        alpha = 1.0 - _floats(body["Tr"], 1, (0.0,))[0]
    else:
        alpha = 1.0
    material = Material(
        name=name, base_color_factor=(*kd, float(np.clip(alpha, 0, 1))), metallic_factor=0.0,
    )
    lowered = {key.lower(): key for key in body}
    maps = {}
    for low, label in _MAP_KEYS.items():
        if low in lowered:
            file, options = parse_map(body[lowered[low]])
            texture = _texture(mtl_path, file, options, label, name, say, images)
            if texture is not None:
                maps[label] = (texture, options)
    if "map_Kd" in maps:
        material.base_color_texture = maps["map_Kd"][0]
    bump = next((maps[k] for k in ("norm", "map_Bump", "bump") if k in maps), None)
    kind = None
    if bump is not None:
        texture, options = bump
        kind = "normal" if "norm" in maps else classify_bump_map(texture.image)
        scale = _bump_multiplier(options)
        if kind == "normal":
            material.normal_texture, material.normal_scale = texture, scale
        else:
            material.height_texture, material.height_scale = texture, scale
    if "disp" in maps and material.height_texture is None:
        material.height_texture = maps["disp"][0]
        material.height_scale = _bump_multiplier(maps["disp"][1])
    material.extras["mtl_bump"] = kind
    return material


def _bump_multiplier(options: dict[str, list[str]]) -> float:
    """A map statement's ``-bm`` value (1 when absent or not a number)."""
    return _floats(" ".join(options.get("-bm", [])) or None, 1, (1.0,))[0]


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
    grey = (np.abs(flat[:, 0] - flat[:, 1]) <= 3 / 255) & (
        np.abs(flat[:, 1] - flat[:, 2]) <= 3 / 255)
    if grey.mean() >= 0.99:
        return "height"
    n = flat * 2.0 - 1.0
    length = np.linalg.norm(n, axis=1)
    if n[:, 2].mean() > 0.4 and 0.75 <= length.mean() <= 1.25:
        return "normal"
    return "height"


def _texture(mtl_path: Path, file: str, options: dict, label: str, material: str, say: Notice,
             images: dict[Path, Texture]) -> Texture | None:
    if not file:
        say(f"{mtl_path.name}: material '{material}': {label} names no file; ignored")
        return None
    target = _inside(mtl_path.parent, file, mtl_path, say, label)
    if not target.is_file():
        say(f"{mtl_path.name}: material '{material}': {label} file '{file}' not found; "
            "the material has no such texture")
        return None
    if target not in images:
        images[target] = read_texture_file(target)
    image = images[target]
    texture = Texture(image=image.image, data=image.data, mime_type=image.mime_type)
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
