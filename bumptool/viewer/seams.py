"""UV seams: the mesh edges where the surface is continuous but its UVs jump, found in numpy and drawn as lines.

A seam edge is an edge shared (by position) by two triangles that give it different UVs; the
viewer draws these in red over the renderer's UV-checker debug view.
"""

from __future__ import annotations

import numpy as np

from bumptool.preprocess.geometry import SEAM_TOLERANCE, edge_keys, weld
from bumptool.render.camera import gl_bytes

_VERTEX = """
#version 410 core
in vec3 a_position;
uniform mat4 u_mvp;
void main() {
    gl_Position = u_mvp * vec4(a_position, 1.0);
    gl_Position.z -= 2e-4 * gl_Position.w;  // pull towards the eye so the line wins the depth test
}
"""
_FRAGMENT = """
#version 410 core
uniform vec3 u_color;
out vec4 f_color;
void main() { f_color = vec4(u_color, 1.0); }
"""


def uv_seam_edges(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray,
                  tolerance: float = SEAM_TOLERANCE) -> np.ndarray:
    """(E, 2, 3) float32 endpoints of the seam edges.

    ``positions`` (N, 3), ``faces`` (M, 3) and ``uvs`` (N, 2). Vertices that
    :func:`~bumptool.preprocess.geometry.weld` joins at ``tolerance`` (the one displacement's
    ``welded_attributes`` uses) are one surface point; an edge between two surface points used
    by exactly two triangles is a seam when the two triangles' UVs at its ends differ.
    """
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    uvs = np.asarray(uvs, dtype=np.float64)
    if len(faces) == 0:
        return np.zeros((0, 2, 3), np.float32)
    point = weld(positions, tolerance)
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)
    pa, pb = point[a], point[b]
    swap = pa > pb
    lo_v, hi_v = np.where(swap, b, a), np.where(swap, a, b)  # vertex indices, ordered by point id
    keys = edge_keys(point[faces]).reshape(-1)
    keep = pa != pb  # degenerate (pole) edges
    keys, lo_v, hi_v = keys[keep], lo_v[keep], hi_v[keep]
    _, edge, counts = np.unique(keys, return_inverse=True, return_counts=True)
    edge = edge.reshape(-1)
    pairs = counts[edge] == 2
    order = np.argsort(edge[pairs], kind="stable")
    first = np.flatnonzero(pairs)[order][0::2]
    second = np.flatnonzero(pairs)[order][1::2]
    uv_first = np.concatenate([uvs[lo_v[first]], uvs[hi_v[first]]], axis=1)
    uv_second = np.concatenate([uvs[lo_v[second]], uvs[hi_v[second]]], axis=1)
    seam = np.abs(uv_first - uv_second).max(axis=1) > 1e-5
    chosen = first[seam]
    return np.stack([positions[lo_v[chosen]], positions[hi_v[chosen]]], axis=1).astype(np.float32)


class SeamOverlay:
    """Draws each mesh's seam edges (computed once per mesh key) as lines with depth test."""

    def __init__(self, ctx, colour=(1.0, 0.15, 0.1)):
        self.ctx = ctx
        self.colour = colour
        self.program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self._meshes: dict = {}

    def _vao(self, key, mesh):
        entry = self._meshes.get(key)
        if entry is None:
            edges = uv_seam_edges(mesh.positions, mesh.faces, mesh.uvs)
            if len(edges) == 0:
                entry = (None, None, 0)
            else:
                vbo = self.ctx.buffer(edges.reshape(-1, 3).tobytes())
                vao = self.ctx.vertex_array(self.program, [(vbo, "3f", "a_position")])
                entry = (vao, vbo, len(edges) * 2)
            self._meshes[key] = entry
        return entry

    def draw(self, key, mesh, model, view, projection, rect) -> int:
        """Draw one object's seams into ``rect`` of the current framebuffer; returns the edge count."""
        import moderngl

        vao, _, count = self._vao(key, mesh)
        if vao is None:
            return 0
        self.ctx.viewport = tuple(int(v) for v in rect)
        self.ctx.enable_only(moderngl.DEPTH_TEST)
        mvp = projection.astype(np.float64) @ view.astype(np.float64) @ np.asarray(model, np.float64)
        self.program["u_mvp"].write(gl_bytes(mvp))
        self.program["u_color"].value = tuple(self.colour)
        vao.render(moderngl.LINES, vertices=count)
        return count // 2

    def release(self) -> None:
        for vao, vbo, _ in self._meshes.values():
            if vao is not None:
                vao.release()
                vbo.release()
        self._meshes.clear()
        self.program.release()
