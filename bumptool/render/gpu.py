"""GPU resources of one renderer: mesh buffers and vertex arrays, welded corner buffers, textures and default textures, each made once and cached.

Meshes and texture images come from an :class:`~bumptool.render.assets.AssetCache` (CPU side);
here they become moderngl buffers and textures on one context, kept until :meth:`GpuResources.release`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bumptool.preprocess.mesh import MeshData
from bumptool.render import mipmaps
from bumptool.render.assets import (
    AssetCache,
    TextureSource,
    WeldedAttributes,
    load_colour,
    load_height,
    load_normal,
    welded_attributes,
)
from bumptool.render.scene import SceneObject

SRGB_ROLES = ("diffuse", "emissive")  # colour maps, sRGB-encoded; every other map is linear data
GL_SRGB8, GL_SRGB8_ALPHA8 = 0x8C41, 0x8C43  # diffuse maps: sRGB-encoded, sampled as linear
ATTRIBUTE_FORMATS = {"a_position": "3f", "a_normal": "3f", "a_uv": "2f", "a_tangent": "4f",
                     "a_weld_uv": "2f", "a_weld_normal": "3f", "a_edge_uv": "4f"}


@dataclass
class GpuMesh:
    """One mesh on the GPU: its indexed attribute buffers, the vertex arrays made for programs,
    and (made on first need) the unindexed welded corner buffers."""

    buffers: dict[str, Any]  # attribute name -> moderngl.Buffer
    index: Any  # moderngl.Buffer: the faces' corner indices, u4
    face_count: int
    mesh: MeshData
    key: Any  # AssetCache.mesh_key
    weld: WeldedAttributes  # the mesh's welded attributes (assets.welded_attributes), computed once
    closed: bool = False  # a closed surface wound outwards (WeldedAttributes.closed)
    vaos: dict[tuple[int, bool], Any] = field(default_factory=dict)  # (program glo, welded) -> VertexArray
    welded: dict[str, Any] | None = None  # the welded corner buffers (GpuResources.welded)

    def release(self) -> None:
        for buffer in (self.welded or {}).values():
            buffer.release()
        for vao in self.vaos.values():
            vao.release()
        for buffer in self.buffers.values():
            buffer.release()
        self.index.release()


class GpuResources:
    """The buffers, vertex arrays and textures a renderer made on ``ctx``, cached by their source."""

    def __init__(self, ctx, assets: AssetCache, anisotropy: float | None = None, cpu_mipmaps: bool = False):
        self.ctx = ctx
        self.assets = assets
        # mip chains built on the CPU (bumptool.render.mipmaps): the renderer asks for them on
        # software GL, where glGenerateMipmap costs more; without the GL entry points, GL's own
        self._mip_gl = mipmaps.gl_functions(ctx) if cpu_mipmaps else None
        self._meshes: dict[Any, GpuMesh] = {}
        self._textures: dict[str, Any] = {}
        self._defaults: dict[str, Any] = {}
        available = self._max_anisotropy()
        # Anisotropic filtering level for new textures (0 or 1 = off); default the context's maximum, capped at 16.
        self._anisotropy = min(available, 16.0) if anisotropy is None else min(float(anisotropy), available)

    def _max_anisotropy(self) -> float:
        return float(getattr(self.ctx, "max_anisotropy", 0.0) or 0.0)

    @property
    def anisotropy(self) -> float:
        """Anisotropic filtering for textures created from now on (0/1 = off)."""
        return self._anisotropy

    @anisotropy.setter
    def anisotropy(self, value: float) -> None:
        self._anisotropy = max(0.0, min(float(value), self._max_anisotropy()))

    def mesh(self, obj: SceneObject) -> tuple[GpuMesh, MeshData]:
        """The object's mesh on the GPU (made on first use) and the mesh itself."""
        key = self.assets.mesh_key(obj)
        gpu = self._meshes.get(key)
        mesh = self.assets.mesh(obj)
        if gpu is None:
            ctx = self.ctx
            buffers = {
                "a_position": ctx.buffer(mesh.positions.astype("f4").tobytes()),
                "a_normal": ctx.buffer(mesh.normals.astype("f4").tobytes()),
                "a_uv": ctx.buffer(mesh.uvs.astype("f4").tobytes()),
                "a_tangent": ctx.buffer(mesh.tangents.astype("f4").tobytes()),
            }
            index = ctx.buffer(mesh.faces.astype("u4").tobytes())
            weld = welded_attributes(mesh)
            gpu = GpuMesh(buffers, index, mesh.face_count, mesh, key=key, weld=weld, closed=weld.closed)
            self._meshes[key] = gpu
        return gpu, mesh

    def welded(self, gpu: GpuMesh) -> None:
        """Unindexed corner buffers with the welded attributes (for techniques needing "welded"):
        every face's three corners carry ``a_weld_uv``, ``a_weld_normal`` and ``a_edge_uv``
        (vec4: the owner UVs of the edge opposite that corner), so per-face data needs neither
        gl_PrimitiveID nor a lookup texture."""
        if gpu.welded is not None:
            return
        mesh = gpu.mesh
        welded = gpu.weld
        corners = mesh.faces.reshape(-1)
        arrays = {
            "a_position": mesh.positions[corners],
            "a_normal": mesh.normals[corners],
            "a_uv": mesh.uvs[corners],
            "a_tangent": mesh.tangents[corners],
            "a_weld_uv": welded.uv[corners],
            "a_weld_normal": welded.normal[corners],
            "a_edge_uv": welded.edge_uvs.reshape(-1, 4),
        }
        gpu.welded = {name: self.ctx.buffer(np.ascontiguousarray(a, dtype="f4").tobytes()) for name, a in arrays.items()}

    def vao(self, gpu: GpuMesh, program, welded: bool = False):
        """The vertex array of ``gpu`` for ``program`` (the welded corner buffers, unindexed,
        with ``welded``: :meth:`welded` made them), with the attributes the program uses."""
        key = (program.glo, welded)
        vao = gpu.vaos.get(key)
        if vao is None:
            buffers = gpu.welded if welded else gpu.buffers
            assert buffers is not None, "welded() makes the welded buffers before their vertex array"
            content = [(buffers[name], fmt, name) for name, fmt in ATTRIBUTE_FORMATS.items()
                       if name in program and name in buffers]
            if welded:
                vao = self.ctx.vertex_array(program, content)
            else:
                vao = self.ctx.vertex_array(program, content, gpu.index, index_element_size=4)
            gpu.vaos[key] = vao
        return vao

    def forget_program(self, glo: int) -> None:
        """Release the vertex arrays made for the program with GL name ``glo`` (a new program
        may reuse the name)."""
        for gpu in self._meshes.values():
            for key in [key for key in gpu.vaos if key[0] == glo]:
                gpu.vaos.pop(key).release()

    def texture(self, source: TextureSource, role: str):
        """The texture of a map (``role``: diffuse, height, normal, ...), mipmapped, repeating,
        sRGB colour maps sampled as linear, anisotropic as :attr:`anisotropy` was when made."""
        key = f"{role}|{source.key}"
        texture = self._textures.get(key)
        if texture is not None:
            return texture
        import moderngl

        internal: dict[str, int] = {}
        if role == "height":
            data = np.flipud(load_height(source)).astype("f4")
            components, dtype = 1, "f4"
        else:
            data = np.flipud(load_normal(source) if role == "normal" else load_colour(source))
            components = data.shape[2]
            dtype = "f1" if data.dtype == np.uint8 else "f4"
            if role in SRGB_ROLES and dtype == "f1":  # sRGB colour: decoded to linear when sampled
                internal = {"internal_format": GL_SRGB8_ALPHA8 if components == 4 else GL_SRGB8}
            elif role in SRGB_ROLES:
                data = mipmaps.srgb_to_linear(data)
            if dtype == "f4":
                data = data.astype("f4")
        h, w = data.shape[:2]
        data = np.ascontiguousarray(data)
        texture = self.ctx.texture((w, h), components, data.tobytes(), dtype=dtype, alignment=1, **internal)
        texture.repeat_x = texture.repeat_y = True
        if self._mip_gl is not None and mipmaps.suits(data.shape):
            levels = mipmaps.mip_chain(data, srgb=bool(internal))
            mipmaps.upload(self._mip_gl, self.ctx, texture, levels, internal.get("internal_format"))
        else:
            texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        if self._anisotropy > 1.0:
            texture.anisotropy = self._anisotropy
        self._textures[key] = texture
        return texture

    def default_texture(self, role: str):
        """The 1x1 texture a missing map samples (contract.SAMPLERS' fallbacks)."""
        texture = self._defaults.get(role)
        if texture is None:
            if role == "height":
                texture = self.ctx.texture((1, 1), 1, np.zeros(1, "f4").tobytes(), dtype="f4")
            elif role == "normal":
                texture = self.ctx.texture((1, 1), 3, bytes([128, 128, 255]))
            else:  # diffuse, metallic-roughness, occlusion, emissive: white, so the factors alone apply
                texture = self.ctx.texture((1, 1), 3, bytes([255, 255, 255]))
            texture.repeat_x = texture.repeat_y = True
            self._defaults[role] = texture
        return texture

    def release(self) -> None:
        """Free every buffer, vertex array and texture made here."""
        for mesh in self._meshes.values():
            mesh.release()
        for texture in list(self._textures.values()) + list(self._defaults.values()):
            texture.release()
        self._meshes.clear()
        self._textures.clear()
        self._defaults.clear()


__all__ = ["GpuMesh", "GpuResources"]
